"""The crisp edges a point can face: an index of the crisp graph by grid cell and surface.

A free point lies in the Voronoi cell of its nearest surface, whose border is made of the
crisp graph's branches with that surface on one side (eq. 11); Rule III (eq. 15) reads only
those. :class:`BranchIndex` lists them per (cell, surface) key, with the crisp graph's cost
to the goal at each segment's ends (for the guide, :mod:`fuzzy_gym.fuzzy.guide`);
:func:`fuzzy_gym.fuzzy.tables.field_tables` packs it for the compiled field.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numba import njit

from fuzzy_gym.fuzzy.crisp_graph import CrispGraph, first_equal, mix64
from fuzzy_gym.fuzzy.reach import cell_reach, local_pairs, reach_of_points
from fuzzy_gym.fuzzy.surfaces import point_segments

__all__ = ["BranchIndex", "merged_lines", "path_match", "piece_ends"]


def _cost_at(rounded: np.ndarray, cost: np.ndarray, query: np.ndarray) -> np.ndarray:
    """``(m,)``: at each ``query`` point, the lowest ``cost`` of the points ``rounded`` (to
    1e-7 m) equal to it (rounded too), inf where none is."""
    ids = first_equal(np.concatenate([rounded, np.round(query, 7)]))
    low = np.full(len(ids), np.inf)
    np.minimum.at(low, ids[: len(rounded)], cost)
    return low[ids[len(rounded):]]


@njit(cache=True, inline="always")  # inlined: no compile of its own
def _point_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """The distance from ``p`` to the segment ``a -> b``, as GEOS's ``pointToSegment`` reckons
    it (the same operations in the same order: the same bits)."""
    if ax == bx and ay == by:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    len2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay)
    r = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2
    if r <= 0.0:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    if r >= 1.0:
        return math.sqrt((px - bx) * (px - bx) + (py - by) * (py - by))
    s = ((ay - py) * (bx - ax) - (ax - px) * (by - ay)) / len2
    return abs(s) * math.sqrt(len2)


@njit(cache=True, inline="always")  # inlined: no compile of its own
def _douglas_peucker(coords: np.ndarray, lo: int, hi: int, tolerance: float, keep: np.ndarray,
                     stack: np.ndarray) -> None:
    """Marks in ``keep`` the points of ``coords[lo:hi + 1]`` that Douglas-Peucker within
    ``tolerance`` keeps, as GEOS's ``DouglasPeuckerLineSimplifier`` does (``shapely.simplify``
    without topology): a section's farthest point (the first of equal distances) splits it
    while farther than ``tolerance``, else the section's inner points go. ``stack``: room for
    ``hi - lo + 1`` sections (the sections are independent: their order does not matter)."""
    keep[lo:hi + 1] = True
    stack[0, 0], stack[0, 1] = lo, hi
    top = 1
    while top > 0:
        top -= 1
        i, j = stack[top, 0], stack[top, 1]
        if i + 1 >= j:
            continue
        ax, ay, bx, by = coords[i, 0], coords[i, 1], coords[j, 0], coords[j, 1]
        far, at = -1.0, i
        for k in range(i + 1, j):
            d = _point_segment(coords[k, 0], coords[k, 1], ax, ay, bx, by)
            if d > far:
                far, at = d, k
        if far <= tolerance:
            keep[i + 1:j] = False
        else:
            stack[top, 0], stack[top, 1] = i, at
            stack[top + 1, 0], stack[top + 1, 1] = at, j
            top += 2


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _chains(pieces: np.ndarray, branch: np.ndarray, n_branch: int, node: np.ndarray,
            tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                       np.ndarray]:
    """``(coords, start, chain, piece_at, segs)``: each branch whose directed pieces (``pieces``
    ``(P, 4)``, of branches ``branch``; ``node`` ``(2 P,)`` numbers their starts, then their
    ends, by exact coordinates) make one path, each piece leaving where another arrives, as that
    path's points ``coords[start[b]:start[b + 1]]`` from its first start to its last end
    (``chain[b]``), and the piece that leaves each point (``piece_at``; -1 at a path's last);
    the other branches (a fork, a loop, a piece of zero length) have no points. Such a path is
    what GEOS's line merge makes of the branch: one line, in the direction of most of its
    pieces. ``segs`` ``(3, S)``: the segments of the paths simplified within ``tolerance``
    (:func:`_douglas_peucker`), by branch, in order: the rows of their two ends in ``coords``
    and their branch."""
    P = len(pieces)
    count = np.zeros(n_branch + 1, np.int64)
    for k in range(P):
        count[branch[k] + 1] += 1
    for b in range(n_branch):
        count[b + 1] += count[b]
    fill = count[:n_branch].copy()
    by_branch = np.empty(P, np.int64)
    for k in range(P):
        by_branch[fill[branch[k]]] = k
        fill[branch[k]] += 1
    leaving = np.full(2 * P, -1, np.int64)  # at a node, the piece that starts there
    arriving = np.zeros(2 * P, np.int64)  # how many pieces end there
    chain = np.zeros(n_branch, np.bool_)
    coords = np.empty((P + n_branch, 2))
    piece_at = np.full(P + n_branch, -1, np.int64)
    start = np.zeros(n_branch + 1, np.int64)
    keep = np.zeros(P + n_branch, np.bool_)
    stack = np.empty((P + n_branch, 2), np.int64)
    segs = np.empty((3, P), np.int64)
    m = s_count = 0
    for b in range(n_branch):
        simple = True
        for q in range(count[b], count[b + 1]):
            k = by_branch[q]
            s, e = node[k], node[P + k]
            if s == e or leaving[s] >= 0 or arriving[e] > 0:
                simple = False
            leaving[s] = k
            arriving[e] += 1
        first = -1
        for q in range(count[b], count[b + 1]):
            k = by_branch[q]
            if arriving[node[k]] == 0:
                if first >= 0:
                    simple = False
                first = k
        if simple and first >= 0:
            coords[m, 0], coords[m, 1] = pieces[first, 0], pieces[first, 1]
            n, k = 1, first
            while k >= 0 and n <= count[b + 1] - count[b]:
                coords[m + n, 0], coords[m + n, 1] = pieces[k, 2], pieces[k, 3]
                piece_at[m + n - 1] = k
                n += 1
                k = leaving[node[P + k]]
            if n - 1 == count[b + 1] - count[b]:
                chain[b] = True
                piece_at[m + n - 1] = -1
                _douglas_peucker(coords, m, m + n - 1, tolerance, keep, stack)
                last = m
                for r in range(m + 1, m + n):
                    if keep[r]:
                        segs[0, s_count], segs[1, s_count], segs[2, s_count] = last, r, b
                        s_count += 1
                        last = r
                m += n
        for q in range(count[b], count[b + 1]):  # clear the branch's marks
            k = by_branch[q]
            leaving[node[k]] = -1
            arriving[node[P + k]] = 0
        start[b + 1] = m
    return coords[:m].copy(), start, chain, piece_at[:m].copy(), segs[:, :s_count].copy()


# the keys (cells x surfaces) up to which the branch index sorts its entries in one counting
# sort by key (a table of that many counts), beyond which in two (by surface, then by cell)
_RUN_KEYS = 1 << 20


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _sorted_runs(cells: np.ndarray, segs: np.ndarray, seg_branch: np.ndarray,
                 left: np.ndarray, right: np.ndarray, n_cells: int,
                 n_surfaces: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(keys, starts, counts, segs)``: each ``(cells[i], segs[i])`` pair listed under the keys
    ``cell * n_surfaces + surface`` of its segment's branch's two surfaces (left first), by key,
    pairs of one key in their order (what a stable sort of the keys gives, here one stable
    counting sort by key), and the runs of equal keys: each run's key, first place and length
    (``np.unique(keys, return_index=True, return_counts=True)`` of the sorted keys)."""
    n = len(cells)
    n_keys = n_cells * n_surfaces
    key = np.empty(2 * n, np.int64)
    for i in range(n):
        br = seg_branch[segs[i]]
        key[2 * i] = cells[i] * n_surfaces + left[br]
        key[2 * i + 1] = cells[i] * n_surfaces + right[br]
    count = np.zeros(n_keys + 1, np.int64)
    for q in range(2 * n):
        count[key[q] + 1] += 1
    n_runs = 0
    for k in range(n_keys):
        if count[k + 1] > 0:
            n_runs += 1
    run_keys = np.empty(n_runs, np.int64)
    run_starts = np.empty(n_runs, np.int64)
    run_counts = np.empty(n_runs, np.int64)
    m = 0
    for k in range(n_keys):
        c = count[k + 1]
        if c > 0:
            run_keys[m], run_starts[m], run_counts[m] = k, count[k], c
            m += 1
        count[k + 1] += count[k]
    out = np.empty(2 * n, np.int64)
    for q in range(2 * n):
        out[count[key[q]]] = segs[q // 2]
        count[key[q]] += 1
    return run_keys, run_starts, run_counts, out


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _sorted_entries(cells: np.ndarray, segs: np.ndarray, seg_branch: np.ndarray,
                    left: np.ndarray, right: np.ndarray, n_cells: int,
                    n_surfaces: int) -> tuple[np.ndarray, np.ndarray]:
    """``(keys, segs)``: each ``(cells[i], segs[i])`` pair listed under the keys
    ``cell * n_surfaces + surface`` of its segment's branch's two surfaces (left first), by key,
    pairs of one key in their order: what a stable sort of the keys gives, as two stable
    counting sorts (by surface, then by cell)."""
    n = len(cells)
    surf = np.empty(2 * n, np.int64)
    for i in range(n):
        br = seg_branch[segs[i]]
        surf[2 * i], surf[2 * i + 1] = left[br], right[br]
    count = np.zeros(n_surfaces + 1, np.int64)
    for i in range(2 * n):
        count[surf[i] + 1] += 1
    for k in range(n_surfaces):
        count[k + 1] += count[k]
    by_surface = np.empty(2 * n, np.int64)
    for i in range(2 * n):
        by_surface[count[surf[i]]] = i
        count[surf[i]] += 1
    count = np.zeros(n_cells + 1, np.int64)
    for i in range(2 * n):
        count[cells[i // 2] + 1] += 1
    for c in range(n_cells):
        count[c + 1] += count[c]
    keys = np.empty(2 * n, np.int64)
    out = np.empty(2 * n, np.int64)
    for q in range(2 * n):
        i = by_surface[q]
        c = cells[i // 2]
        keys[count[c]] = c * n_surfaces + surf[i]
        out[count[c]] = segs[i // 2]
        count[c] += 1
    return keys, out


def _runs(keys: np.ndarray,
          segs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_sorted_runs` of :func:`_sorted_entries`' ``(keys, segs)``: the runs of equal
    sorted keys (``np.unique(keys, return_index=True, return_counts=True)``) and ``segs``."""
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if len(keys) else (
        np.zeros(0, np.int64))
    return keys[starts], starts, np.diff(np.r_[starts, len(keys)]), segs


def piece_ends(crisp: CrispGraph) -> tuple[np.ndarray, np.ndarray]:
    """``(node, rounded)``: the crisp pieces' starts, then their ends: ``(2 P,)`` numbered by
    exact coordinates (:func:`~fuzzy_gym.fuzzy.crisp_graph.first_equal`: the first of the
    equal points), and ``(2 P, 2)`` rounded to 1e-7 m."""
    P = np.ascontiguousarray(crisp.pieces, dtype=float)
    return first_equal(np.concatenate([P[:, :2], P[:, 2:]])), crisp.rounded_ends()[0]


def merged_lines(crisp: CrispGraph, node: np.ndarray | None = None) -> np.ndarray:
    """``(B,)``: each branch's pieces merged into lines, as ``shapely.line_merge`` of its
    geometry makes them: the pieces of a branch that make one path (all of them in practice)
    joined here (:func:`_chains`), the others merged by shapely. ``node``: the pieces' ends
    numbered (:func:`piece_ends`), where already known."""
    if len(crisp.left) == 0:
        return np.empty(0, dtype=object)
    return _lines_of(crisp, _paths(crisp, node), np.ones(len(crisp.left), bool))


def _paths(crisp: CrispGraph, node: np.ndarray | None = None, tolerance: float = 0.0) -> tuple:
    """:func:`_chains` of the crisp graph's pieces (``node``: :func:`piece_ends`' numbers; the
    paths simplified within ``tolerance``)."""
    P = np.ascontiguousarray(crisp.pieces, dtype=float)
    if node is None:
        node = first_equal(np.concatenate([P[:, :2], P[:, 2:]]))
    return _chains(P, np.ascontiguousarray(crisp.piece_branch, dtype=np.int64), len(crisp.left),
                   node, float(tolerance))


def _lines_of(crisp: CrispGraph, paths: tuple, which: np.ndarray) -> np.ndarray:
    """``(w,)``: the merged lines (:func:`merged_lines`) of the branches ``which`` (a mask), in
    their order, from the branches' :func:`_paths`."""
    coords, start, chain = paths[:3]
    lines = np.empty(len(chain), dtype=object)
    joined = chain & which
    if joined.any():
        length = np.diff(start)
        rows = np.repeat(joined[chain], length[chain])  # the points of the paths asked for
        lines[joined] = shapely.linestrings(coords[rows], indices=np.repeat(
            np.arange(int(joined.sum())), length[joined]))
    rest = ~chain & which
    if rest.any():
        lines[rest] = shapely.line_merge(crisp.branch_geoms[rest])
    return lines[which]


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _match_paths(coords: np.ndarray, start: np.ndarray, chain: np.ndarray, piece_at: np.ndarray,
                 o_coords: np.ndarray, o_start: np.ndarray, o_chain: np.ndarray,
                 o_piece_at: np.ndarray, n_pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """``(same, same_piece)``: for each branch that is one path (:func:`_chains`' ``coords,
    start, chain, piece_at``), the first branch of the old paths (``o_...``) whose path has the
    same points, bit for bit and in the same order (-1: none), and for each of the
    ``n_pieces`` pieces on such a path, the old piece in its place (-1: none). The old paths
    are found by a hash table of their first points' bits."""
    same = np.full(len(chain), -1, np.int64)
    same_piece = np.full(n_pieces, -1, np.int64)
    bits, o_bits = coords.view(np.uint64), o_coords.view(np.uint64)
    size = 1
    while size < 2 * len(o_chain):
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, np.int64)
    for ob in range(len(o_chain)):
        if o_chain[ob]:
            r = o_start[ob]
            h = mix64(o_bits[r, 0] ^ mix64(o_bits[r, 1])) & mask
            while table[h] >= 0:
                h = (h + np.uint64(1)) & mask
            table[h] = ob
    for b in range(len(chain)):
        if not chain[b]:
            continue
        r, n = start[b], start[b + 1] - start[b]
        h = mix64(bits[r, 0] ^ mix64(bits[r, 1])) & mask
        while table[h] >= 0:  # the old paths in the probe run: the first equal one
            ob = table[h]
            q = o_start[ob]
            equal = o_start[ob + 1] - q == n
            t = 0
            while equal and t < n:
                equal = bits[r + t, 0] == o_bits[q + t, 0] and bits[r + t, 1] == o_bits[q + t, 1]
                t += 1
            if equal:
                same[b] = ob
                for t in range(n - 1):
                    same_piece[piece_at[r + t]] = o_piece_at[q + t]
                break
            h = (h + np.uint64(1)) & mask
    return same, same_piece


def path_match(crisp: CrispGraph, node: np.ndarray | None, previous: BranchIndex | None,
               tolerance: float) -> tuple:
    """``(paths, same, same_piece)``: the branches' :func:`_paths` (``node``:
    :func:`piece_ends`' numbers; simplified within ``tolerance``) and, with ``previous`` (the
    index of the map before, lines simplified within the same ``tolerance``),
    :func:`_match_paths` against the paths of the graph it was built on (``None`` without)."""
    paths = _paths(crisp, node, tolerance)
    old = getattr(previous, "_lines", None)
    if old is None or old[0] != float(tolerance) or not len(crisp.left):
        return paths, None, None
    return (paths, *_match_paths(*paths[:4], *old[1][:4], len(crisp.pieces)))


def _segments(crisp: CrispGraph, paths: tuple, tolerance: float,
              rounded: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(a, b, branch, cost_a, cost_b)``: the segments of the branches' lines simplified within
    ``tolerance`` (``shapely.simplify`` of the :func:`merged_lines`, topology not preserved),
    by branch, in order, and the lowest cost to the goal of the pieces ending or starting at
    each end (``rounded``: the pieces' ends rounded, :func:`piece_ends`). The paths
    (:func:`_paths`) come simplified (:func:`_douglas_peucker`), and their ends are the ends of
    pieces, whose cost is read by their number among the rounded ends; the branches that are no
    path (none in practice) are merged and simplified by shapely."""
    coords, _, chain, piece_at, rows = paths
    low_of = crisp.rounded_ends()[1]  # each rounded end's first equal
    cost = crisp.piece_cost_to_go.T.ravel()
    low = np.full(len(cost), np.inf)
    np.minimum.at(low, low_of, cost)
    a, b, branch = coords[rows[0]], coords[rows[1]], rows[2]
    # the piece leaving a, the end of the one arriving at b
    cost_a = low[low_of[piece_at[rows[0]]]]
    cost_b = low[low_of[piece_at[rows[1] - 1] + len(crisp.pieces)]]
    if chain.all():
        return a, b, branch, cost_a, cost_b
    rest = ~chain
    lines = shapely.simplify(_lines_of(crisp, paths, rest), tolerance, preserve_topology=False)
    parts, part_branch = shapely.get_parts(lines, return_index=True)
    xy, xy_part = shapely.get_coordinates(parts, return_index=True)
    seg = np.flatnonzero(xy_part[1:] == xy_part[:-1])  # consecutive vertices of one part
    r_a, r_b = xy[seg], xy[seg + 1]
    r_cost = _cost_at(rounded, cost, np.concatenate([r_a, r_b])).reshape(2, -1)
    r_branch = np.flatnonzero(rest)[part_branch[xy_part[seg]]]
    order = np.argsort(np.concatenate([branch, r_branch]), kind="stable")
    return tuple(np.concatenate(pair)[order] for pair in (
        (a, r_a), (b, r_b), (branch, r_branch), (cost_a, r_cost[0]), (cost_b, r_cost[1])))


class BranchIndex:
    """The crisp edges a point can face, found by its cell and its nearest surface.

    A free point lies in the Voronoi cell of its nearest surface ``k``, whose
    border is made of the branches that have ``k`` on one side, so Rule III
    (eq. 15) only needs those. Per grid cell and surface, this index lists the
    segments of such branches within the cell's reach (compressed rows, so a
    query costs what the point actually faces): the largest of the local reach
    at the cell's corners (:mod:`fuzzy_gym.fuzzy.reach`), at least the reach
    at every point of the cell. Branches are simplified by ``tolerance``
    (Douglas-Peucker on the merged ridge lines) first: the sampled medial axis
    has a vertex every few centimetres.

    ``reach`` is the map-wide reach (a float: the reach everywhere) and ``node_reach`` the
    local reach at the nodes of the reach grid, cells of ``reach_cell`` (default ``cell``) from
    the same corner, ``(nx + 1) * (ny + 1)`` for its shape (:func:`shape_for`), none above
    ``reach``; without it the reach is ``reach`` everywhere. The reach grid is the field's (a
    point's reach); the index's own cell only bounds its memory: a larger one lists more
    segments that lie beyond reach, the same field. ``previous``: the index of the map before
    an obstacle was added, whose cell lists are reused where they cannot differ
    (:meth:`_pairs`). ``ends``: the crisp graph's :func:`piece_ends`, where already known;
    ``match``: :func:`path_match` of ``previous`` (the same tolerance), where already known.
    """

    def __init__(self, crisp: CrispGraph, n_surfaces: int, bounds, reach: float, cell: float,
                 tolerance: float, node_reach: np.ndarray | None = None,
                 reach_cell: float | None = None, previous: BranchIndex | None = None,
                 ends: tuple[np.ndarray, np.ndarray] | None = None, match: tuple | None = None):
        xmin, ymin, xmax, ymax = bounds
        self.origin = np.array([xmin, ymin], dtype=float)
        self.cell = float(cell)
        self.shape = self.shape_for(bounds, cell)
        self.reach_cell = float(cell if reach_cell is None else reach_cell)
        self.reach_shape = self.shape_for(bounds, self.reach_cell)
        n_nodes = (self.reach_shape[0] + 1) * (self.reach_shape[1] + 1)
        self.node_reach = np.ascontiguousarray(
            np.full(n_nodes, float(reach)) if node_reach is None else node_reach, dtype=float)
        if self.node_reach.shape != (n_nodes,):
            raise ValueError(f"node_reach: expected {n_nodes} node values, "
                             f"got shape {self.node_reach.shape}")
        self.n_surfaces = int(n_surfaces)
        node, rounded = piece_ends(crisp) if ends is None else ends
        tolerance = float(tolerance)
        paths, same = path_match(crisp, node, previous, tolerance)[:2] if match is None else (
            match[:2])
        # the segments and the cost to the goal at their ends (the lowest of the pieces ending
        # or starting there): simplification keeps vertices of the pieces
        self.a, self.b, self.branch, self.cost_a, self.cost_b = _segments(crisp, paths,
                                                                          tolerance, rounded)
        self._lines = (tolerance, paths)  # for the next index (path_match)
        cell_idx, seg_idx = self._pairs(float(reach), previous, same, len(crisp.left))
        # each (cell, segment) pair is listed under both surfaces of the segment's branch, by
        # key, then branch: runs per branch (segments are numbered in branch order, and a
        # segment is listed once per key: its branch's two surfaces differ); the pairs come by
        # segment, so a stable sort by key alone orders them by (key, segment)
        args = (np.ascontiguousarray(cell_idx, dtype=np.int64),
                np.ascontiguousarray(seg_idx, dtype=np.int64),
                np.ascontiguousarray(self.branch, dtype=np.int64),
                np.ascontiguousarray(crisp.left, dtype=np.int64),
                np.ascontiguousarray(crisp.right, dtype=np.int64),
                self.shape[0] * self.shape[1], self.n_surfaces)
        if self.shape[0] * self.shape[1] * self.n_surfaces <= _RUN_KEYS:
            self.keys, self.starts, self.counts, self.segs = _sorted_runs(*args)
        else:
            self.keys, self.starts, self.counts, self.segs = _runs(*_sorted_entries(*args))

    def _pairs(self, cap: float, previous: BranchIndex | None, same_path: np.ndarray | None,
               n_branch: int) -> tuple[np.ndarray, np.ndarray]:
        """:func:`~fuzzy_gym.fuzzy.reach.local_pairs` of the segments: with ``previous`` (an
        index on the same grids with the same map-wide reach ``cap``), the cells of its
        segments that come back unchanged, away from the cells whose reach changed, are taken
        from it: the segments of the branches whose path it had (``same_path``, of
        :func:`path_match`; ``n_branch`` branches), which simplify to the same segments. Keeps
        what the next index needs for that (``_reuse``)."""
        reach = cell_reach(self.shape, self.cell, self.node_reach, self.reach_cell,
                           self.reach_shape)
        nx, ny = self.shape
        same = np.full(len(self.a), -1, np.int64)
        changed = np.zeros((nx + 1, ny + 1), np.int64)
        old_cells, old_start = np.zeros(0, np.int64), np.zeros(1, np.int64)
        old = getattr(previous, "_reuse", None)
        if (old is not None and same_path is not None
                and old[0] == (cap, self.cell, self.shape, tuple(self.origin))):
            _, old_branches, old_reach, old_cells, old_segs = old
            # each branch's first segment, now and before, and where each old segment's cells
            # start (made here, for an index that is built again: not at every build)
            first = np.searchsorted(self.branch, np.arange(n_branch + 1))
            old_first = np.searchsorted(previous.branch, np.arange(old_branches + 1))
            old_start = np.searchsorted(old_segs, np.arange(len(previous.a) + 1))
            # the segment in the same place of the same path before (a branch's segments follow
            # one another)
            was = same_path[self.branch]
            same = np.where(was >= 0, old_first[was] + np.arange(len(self.a))
                            - first[self.branch], -1)
            changed[1:, 1:] = np.cumsum(np.cumsum(
                (reach != old_reach).reshape(nx, ny), axis=0), axis=1)
        if len(self.a):
            cells, segs = local_pairs(self.shape, self.origin, self.cell,
                                      np.ascontiguousarray(self.a[:, None]),
                                      np.ascontiguousarray(self.b[:, None]), reach, cap, same,
                                      old_cells, old_start, changed)
        else:
            cells = segs = np.zeros(0, np.int64)
        self._reuse = ((cap, self.cell, self.shape, tuple(self.origin)), n_branch, reach, cells,
                       segs)
        return cells, segs

    def __getstate__(self) -> dict:
        # what the next index reuses is not kept in a copy or a pickle (it builds anew)
        return {k: v for k, v in self.__dict__.items() if k not in ("_reuse", "_lines")}

    @staticmethod
    def shape_for(bounds, cell: float) -> tuple[int, int]:
        """``(nx, ny)``: the cells of side ``cell`` that cover ``bounds`` from its lower corner."""
        xmin, ymin, xmax, ymax = bounds
        return (max(1, int(np.ceil((xmax - xmin) / cell))),
                max(1, int(np.ceil((ymax - ymin) / cell))))

    def reach(self, points: np.ndarray) -> np.ndarray:
        """``(n,)``: the local reach at ``(n, 2)`` points (what the compiled field reads)."""
        return reach_of_points(self.node_reach, self.origin, self.reach_cell, self.reach_shape,
                               points)

    def query(self, points: np.ndarray,
              surface: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(point_index, branch, distance)``: each branch bounding ``surface[i]``'s cell within
        reach of ``points[i]`` once, with the distance from the point to it."""
        n = len(points)
        ij = np.floor((points - self.origin) / self.cell).astype(np.int64)
        cell = (np.minimum(np.maximum(ij[:, 0], 0), self.shape[0] - 1) * self.shape[1]
                + np.minimum(np.maximum(ij[:, 1], 0), self.shape[1] - 1))
        key = cell * self.n_surfaces + surface
        pos = np.minimum(np.searchsorted(self.keys, key), max(len(self.keys) - 1, 0))
        found = (surface >= 0) & (len(self.keys) > 0)
        if len(self.keys):
            found &= self.keys[pos] == key
        counts = np.where(found, self.counts[pos] if len(self.keys) else 0, 0)
        total = int(counts.sum())
        if total == 0:
            e = np.zeros(0, np.int64)
            return e, e, np.zeros(0)
        pt = np.repeat(np.arange(n), counts)
        run0 = np.cumsum(counts) - counts  # where each point's run starts in the expanded list
        k = self.segs[np.repeat(self.starts[pos], counts) + np.arange(total)
                      - np.repeat(run0, counts)]
        dist = point_segments(points[pt], self.a[k][:, None], self.b[k][:, None])
        br = self.branch[k]
        new = np.concatenate(([True], (pt[1:] != pt[:-1]) | (br[1:] != br[:-1])))
        first = np.flatnonzero(new)
        return pt[first], br[first], np.minimum.reduceat(dist, first)
