"""Dijkstra's algorithm on a graph in compressed rows, compiled, with networkx's tie-breaking.

:func:`dijkstra` settles nodes in the order of ``(distance, push count)``, as
``networkx.dijkstra_predecessor_and_distance`` does with its heap of ``(distance, count, node)``,
relaxes a node's neighbours in the order of its row, and keeps as each node's parent the first
settled neighbour that gave it its final distance (networkx's ``pred[node][0]``). Given each
node's neighbours in the order networkx's adjacency holds them, the distances and the parents
are those networkx gives, bit for bit (the same sums, in the same order). The crisp graph of
eq. 11 is directed along these parents (:mod:`fuzzy_gym.fuzzy.crisp_graph`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["dijkstra", "csr_rows"]


def csr_rows(n_nodes: int, src: np.ndarray, dst: np.ndarray, weight: np.ndarray,
             rank: np.ndarray, distinct: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(start, neighbour, weight)``: the directed entries ``src[i] -> dst[i]`` as compressed
    rows over ``n_nodes`` nodes, each row in the order of ``rank`` (ties in the given order).
    ``distinct``: no two entries share both ``src`` and ``rank`` (there are no ties), so an
    unstable sort gives the same rows, several times faster."""
    src, rank = np.asarray(src), np.asarray(rank)
    span = int(rank.max()) + 1 if len(rank) else 1
    if (rank.dtype.kind in "iu" and len(rank) and int(rank.min()) >= 0
            and n_nodes * span < 2 ** 62):
        # by (src, rank), ties in the given order: one stable sort of a combined key
        o = np.argsort(src.astype(np.int64) * span + rank.astype(np.int64),
                       kind="quicksort" if distinct else "stable")
    else:
        o = np.lexsort((np.arange(len(src)), rank, src))
    start = np.zeros(n_nodes + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=n_nodes), out=start[1:])
    return (start, np.ascontiguousarray(dst[o], dtype=np.int64),
            np.ascontiguousarray(weight[o], dtype=np.float64))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def dijkstra(start: np.ndarray, neighbour: np.ndarray, weight: np.ndarray,
             source: int) -> tuple[np.ndarray, np.ndarray]:
    """``(dist, parent)`` per node from ``source`` over non-negative ``weight``: the distance
    (inf: not reached) and the neighbour the shortest path comes from (-1: the source, or not
    reached). Node ``v``'s neighbours are ``neighbour[start[v]:start[v + 1]]``."""
    n = len(start) - 1
    dist = np.full(n, np.inf)
    seen = np.full(n, np.inf)  # the best distance found so far (networkx's ``seen``)
    done = np.zeros(n, np.bool_)
    parent = np.full(n, -1, np.int64)
    cap = len(neighbour) + 1  # a push per strict improvement: at most one per entry, and the source
    hd = np.empty(cap)  # a binary heap of (distance, count, node)
    hc = np.empty(cap, np.int64)
    hn = np.empty(cap, np.int64)
    size = 0
    count = 0
    seen[source] = 0.0
    hd[0], hc[0], hn[0] = 0.0, 0, source
    size, count = 1, 1
    while size:
        d, v = hd[0], hn[0]
        size -= 1
        if size:  # the last entry into the root's place, sifted down (children move up)
            xd, xc, xn = hd[size], hc[size], hn[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and (hd[c + 1] < hd[c]
                                     or (hd[c + 1] == hd[c] and hc[c + 1] < hc[c])):
                    c += 1
                if not (hd[c] < xd or (hd[c] == xd and hc[c] < xc)):
                    break
                hd[i], hc[i], hn[i] = hd[c], hc[c], hn[c]
                i = c
            hd[i], hc[i], hn[i] = xd, xc, xn
        if done[v]:
            continue
        done[v] = True
        dist[v] = d
        for k in range(start[v], start[v + 1]):
            u = neighbour[k]
            if done[u]:
                continue
            vu = d + weight[k]
            if vu < seen[u]:
                seen[u] = vu
                parent[u] = v
                i = size  # push, sifted up (parents move down)
                size += 1
                while i > 0:
                    p = (i - 1) // 2
                    if not (vu < hd[p] or (vu == hd[p] and count < hc[p])):
                        break
                    hd[i], hc[i], hn[i] = hd[p], hc[p], hn[p]
                    i = p
                hd[i], hc[i], hn[i] = vu, count, u
                count += 1
    return dist, parent
