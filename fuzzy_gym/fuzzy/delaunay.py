"""The Delaunay triangulation behind the crisp graph's Voronoi diagram, compiled.

:func:`delaunay_triangles` is the incremental triangulation of Guibas and Stolfi (1985) on a
quad-edge structure, step for step as GEOS runs it for ``shapely.delaunay_triangles`` (the sites
in lexicographic order inside a frame triangle ten times the sites' extent away; each site
located by a walk from the frame's first edge, joined to the corners of its triangle, and the
suspect edges flipped while the site lies inside their circumcircle, or where the triangulation's
boundary would turn concave; the triangles listed by a depth-first visit from the frame's first
edge). The same predicates on the same numbers give the same triangles, each from the same
corner, in the same order, as GEOS: the Voronoi edges of eq. 11 are their dual
(:func:`fuzzy_gym.fuzzy.crisp_graph.voronoi_edges`); where an orientation is too close to
call in doubles, the double-double arithmetic GEOS falls back on decides it. Where a walk does
not end (GEOS's error), the sites are not sorted and distinct, or shapely's GEOS is not the
release whose steps these are (:data:`GEOS_VERSION`), GEOS itself answers.
"""

from __future__ import annotations

import numpy as np
import shapely
from numba import njit

__all__ = ["delaunay_triangles", "triangulate", "GEOS_VERSION"]

#: the GEOS release (major, minor) whose triangulation the kernel repeats: its in-circle test
#: with a round-off bound, its convex boundary forced, its walk from the frame's first edge
GEOS_VERSION = (3, 14)

# the kernel's answers besides the triangles (_UNSURE: a walk that did not end)
_DONE, _UNSURE = 0, 1
_SPLIT = 134217729.0  # 2**27 + 1: Dekker's split of a double


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _dd_add(ahi: float, alo: float, bhi: float, blo: float) -> tuple[float, float]:
    """The double-double sum ``a + b`` (GEOS's ``DD::selfAdd``)."""
    S = ahi + bhi
    T = alo + blo
    e = S - ahi
    f = T - alo
    s = S - e
    t = T - f
    s = (bhi - e) + (ahi - s)
    t = (blo - f) + (alo - t)
    e = s + T
    H = S + e
    h = e + (S - H)
    e = t + h
    hi = H + e
    return hi, e + (H - hi)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _dd_mul(ahi: float, alo: float, bhi: float, blo: float) -> tuple[float, float]:
    """The double-double product ``a b`` (GEOS's ``DD::selfMultiply``, Dekker's split)."""
    C = _SPLIT * ahi
    hx = C - ahi
    c = _SPLIT * bhi
    hx = C - hx
    tx = ahi - hx
    hy = c - bhi
    C = ahi * bhi
    hy = c - hy
    ty = bhi - hy
    c = ((((hx * hy - C) + hx * ty) + tx * hy) + tx * ty) + (ahi * blo + alo * bhi)
    hi = C + c
    return hi, c + (C - hi)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _counter_clockwise(ax: float, ay: float, bx: float, by: float, px: float,
                       py: float) -> bool:
    """Whether ``a, b, p`` turn counter-clockwise, as GEOS's ``Orientation::index`` says: a
    filtered double determinant, else one in double-double arithmetic."""
    left = (ax - px) * (by - py)
    right = (ay - py) * (bx - px)
    det = left - right
    if abs(det) >= abs(left + right) * 3.3306690621773724e-16:
        return det > 0
    dx1 = _dd_add(bx, 0.0, -ax, 0.0)
    dy1 = _dd_add(by, 0.0, -ay, 0.0)
    dx2 = _dd_add(px, 0.0, -bx, 0.0)
    dy2 = _dd_add(py, 0.0, -by, 0.0)
    m1 = _dd_mul(dx1[0], dx1[1], dy2[0], dy2[1])
    m2 = _dd_mul(dy1[0], dy1[1], dx2[0], dx2[1])
    d = _dd_add(m1[0], m1[1], -m2[0], -m2[1])
    return d[0] > 0 or (d[0] == 0 and d[1] > 0)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _in_circle(xy: np.ndarray, q: int, p: int, r: int, t: int) -> bool:
    """Whether ``t`` lies inside the circle through ``q, p, r`` beyond the round-off bound
    (GEOS's ``TrianglePredicate::isInCircleRobust`` answering ``INTERIOR``)."""
    qpx, qpy = xy[q, 0] - xy[p, 0], xy[q, 1] - xy[p, 1]
    rpx, rpy = xy[r, 0] - xy[p, 0], xy[r, 1] - xy[p, 1]
    tpx, tpy = xy[t, 0] - xy[p, 0], xy[t, 1] - xy[p, 1]
    tqx, tqy = xy[t, 0] - xy[q, 0], xy[t, 1] - xy[q, 1]
    rqx, rqy = xy[r, 0] - xy[q, 0], xy[r, 1] - xy[q, 1]
    qpxtpy, qpytpx = qpx * tpy, qpy * tpx
    tpxtqx, tpytqy = tpx * tqx, tpy * tqy
    qpxrpy, qpyrpx = qpx * rpy, qpy * rpx
    rpxrqx, rpyrqy = rpx * rqx, rpy * rqy
    det = (qpxtpy - qpytpx) * (rpxrqx + rpyrqy) - (qpxrpy - qpyrpx) * (tpxtqx + tpytqy)
    error = ((abs(qpxtpy) + abs(qpytpx)) * (abs(rpxrqx) + abs(rpyrqy))
             + (abs(qpxrpy) + abs(qpyrpx)) * (abs(tpxtqx) + abs(tpytqy))) * 9.99200719823023e-16
    return det < -error


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _right_of(xy: np.ndarray, v: int, o: int, d: int) -> bool:
    """Whether site ``v`` lies right of the edge ``o -> d`` (GEOS's ``Vertex::rightOf``)."""
    return ((xy[d, 0] - xy[v, 0]) * (xy[o, 1] - xy[v, 1])
            > (xy[d, 1] - xy[v, 1]) * (xy[o, 0] - xy[v, 0]))


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _o_prev(nxt: np.ndarray, e: int) -> int:
    """The previous edge around the origin of quad edge ``e`` (``rot . oNext . rot``; an edge's
    rotation is the next of its quartet of four, its reverse ``e ^ 2``)."""
    r = nxt[(e & -4) | ((e + 1) & 3)]
    return (r & -4) | ((r + 1) & 3)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _l_next(nxt: np.ndarray, e: int) -> int:
    """The next edge around the left face of quad edge ``e`` (``rot . oNext . invRot``)."""
    r = nxt[(e & -4) | ((e + 3) & 3)]
    return (r & -4) | ((r + 1) & 3)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _splice(nxt: np.ndarray, a: int, b: int, pos: np.ndarray,
            fan_length: np.ndarray) -> None:
    """Guibas and Stolfi's splice of the quad edges ``a`` and ``b`` (primal edges: the only ones
    whose next edge changes, with the duals ``alpha``, ``beta``); the fan's cached run
    (:func:`_locate`) ends before either where it holds them."""
    for e in (a, b):
        if 0 <= pos[e] < fan_length[0]:
            fan_length[0] = pos[e]
    alpha = (nxt[a] & -4) | ((nxt[a] + 1) & 3)  # rot . oNext
    beta = (nxt[b] & -4) | ((nxt[b] + 1) & 3)
    t1, t2, t3, t4 = nxt[b], nxt[a], nxt[beta], nxt[alpha]
    nxt[a], nxt[b], nxt[alpha], nxt[beta] = t1, t2, t3, t4


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _new_edge(nxt: np.ndarray, org: np.ndarray, q: int, o: int, d: int) -> int:
    """Quartet ``q`` as the lone edge ``o -> d`` (quad edge ``4 q``)."""
    e = 4 * q
    nxt[e], nxt[e + 1], nxt[e + 2], nxt[e + 3] = e, e + 3, e + 2, e + 1
    org[e], org[e + 2] = o, d
    return e


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _locate(nxt: np.ndarray, org: np.ndarray, xy: np.ndarray, v: int, n_quartets: int,
            pos: np.ndarray, fan: np.ndarray, fan_length: np.ndarray) -> int:
    """An edge of the triangle holding site ``v``, walked to from the frame's first edge
    (GEOS's ``locateFromEdge``; -1: the walk did not end). GEOS's first test, an end of the edge
    equal to ``v``, never holds: the sites are distinct and ``v`` is not in the triangulation.

    The walk starts around the frame's first corner, one edge of its fan a step (about a hundred
    steps a site, along the boundary's samples). ``fan`` caches that run of edges (row 0: edge
    ``j + 1`` the origin's next of edge ``j``, edge 0 first; rows 1-3: its segments,
    :func:`_fan_start`), as far as it holds (``fan_length``; a splice cuts it): the walk skips
    the steps along it that :func:`_fan_start` proves it would take, and extends it."""
    if fan_length[0] == 0:
        fan[0, 0], fan[1, 0], fan[2, 0], fan[3, 0] = 0, 0, 1, 0
        pos[0] = 0
        fan_length[0] = 1
    length = fan_length[0]
    k = _fan_start(org, xy, v, fan, length)
    e = fan[0, k]
    for _ in range(k, n_quartets):
        if _right_of(xy, v, org[e], org[e ^ 2]):
            e ^= 2
            continue
        f = nxt[e]
        if not _right_of(xy, v, org[f], org[f ^ 2]):
            if e == fan[0, length - 1] and length < fan.shape[1]:
                _fan_append(org, xy, pos, fan, length, f)
                length += 1
            e = f
            continue
        r = nxt[(e & -4) | ((e + 3) & 3)]  # dPrev: invRot . oNext . invRot
        f = (r & -4) | ((r + 3) & 3)
        if not _right_of(xy, v, org[f], org[f ^ 2]):
            e = f
            continue
        fan_length[0] = length
        return e
    fan_length[0] = length
    return -1


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _fan_append(org: np.ndarray, xy: np.ndarray, pos: np.ndarray, fan: np.ndarray, j: int,
                f: int) -> None:
    """Edge ``f`` as the fan's ``j``-th, in the segment of edge ``j - 1`` where the link from it
    is of that segment's kind (1, 2: their far ends on one horizontal line, ``x`` rising or
    falling; 3, 4: on one vertical line, ``y`` rising or falling), else in one of its own."""
    p, q = org[fan[0, j - 1] ^ 2], org[f ^ 2]
    kind = 0
    if xy[q, 1] == xy[p, 1]:
        kind = 1 if xy[q, 0] > xy[p, 0] else 2 if xy[q, 0] < xy[p, 0] else 0
    elif xy[q, 0] == xy[p, 0]:
        kind = 3 if xy[q, 1] > xy[p, 1] else 4
    s = fan[1, j - 1]
    fan[0, j] = f
    pos[f] = j
    if kind and (fan[3, s] == kind or (fan[3, s] == 0 and s == j - 1)):
        fan[1, j], fan[2, s], fan[3, s] = s, j + 1, kind
    else:  # (the segment of edge j - 1 ends there, whatever it held before a cut)
        fan[2, s] = j
        fan[1, j], fan[2, j], fan[3, j] = j, j + 1, 0


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _fan_start(org: np.ndarray, xy: np.ndarray, v: int, fan: np.ndarray, length: int) -> int:
    """The fan edge the walk to ``v`` is at after as many steps as its index: the one before
    the first fan edge ``j`` with ``v`` right of it (GEOS's ``rightOf``), that edge where
    ``j`` is 0, the last where there is none. Along a segment whose far ends lie on one line
    the test is monotone in them, in floating point too (``(x_j - v_x) K > C`` with ``K``, ``C``
    fixed, a difference and a product rounded monotonically; ``y`` alike): the first that
    passes is found by bisection, from its ends."""
    o = org[fan[0, 0]]
    k_y = xy[o, 1] - xy[v, 1]  # the segment's rise with x (kinds 1, 2) or fall with y (3, 4)
    m_x = xy[o, 0] - xy[v, 0]
    j = 0
    while j < length:
        end = min(fan[2, j], length)
        kind = fan[3, j]
        if _right_of(xy, v, o, org[fan[0, j] ^ 2]):
            return max(j - 1, 0)
        rising = ((kind == 1 and k_y > 0) or (kind == 2 and k_y < 0)
                  or (kind == 3 and m_x < 0) or (kind == 4 and m_x > 0))
        if end - j > 1 and rising and _right_of(xy, v, o, org[fan[0, end - 1] ^ 2]):
            lo, hi = j, end - 1  # the test fails at lo, passes at hi
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if _right_of(xy, v, o, org[fan[0, mid] ^ 2]):
                    hi = mid
                else:
                    lo = mid
            return lo
        j = end  # the test fails along the rest (constant, or falling from a failure)
    return length - 1


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _flips(nxt: np.ndarray, org: np.ndarray, xy: np.ndarray, n: int, v: int, e: int, start: int,
           pos: np.ndarray, fan_length: np.ndarray) -> None:
    """The suspect edges around the new site ``v`` (from ``e`` until the origin's next of one
    is ``start``) flipped while ``v`` lies inside the circle of the triangle beyond them, or
    where the triangulation's boundary would turn concave, not where the edge lies between
    ``v`` and a frame corner (GEOS's ``insertSite``, its convex boundary forced)."""
    while True:
        t = _o_prev(nxt, e)
        o, d, td = org[e], org[e ^ 2], org[t ^ 2]
        flip = _right_of(xy, td, o, d) and _in_circle(xy, o, td, d, v)
        concave = False
        if d >= n or o >= n:  # an edge to the frame: the origin's neighbours at its site's end
            s = e if d >= n else e ^ 2
            p, a, b = org[s], org[_o_prev(nxt, s) ^ 2], org[nxt[s] ^ 2]
            concave = _counter_clockwise(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[p, 0], xy[p, 1])
        if concave:
            flip = True
        else:
            v1, v2 = org[nxt[e] ^ 2], org[t ^ 2]
            if (v1 == v and v2 >= n) or (v2 == v and v1 >= n):
                flip = False
        if flip:  # Guibas and Stolfi's swap
            a, b = _o_prev(nxt, e), _o_prev(nxt, e ^ 2)
            _splice(nxt, e, a, pos, fan_length)
            _splice(nxt, e ^ 2, b, pos, fan_length)
            _splice(nxt, e, _l_next(nxt, a), pos, fan_length)
            _splice(nxt, e ^ 2, _l_next(nxt, b), pos, fan_length)
            org[e], org[e ^ 2] = org[a ^ 2], org[b ^ 2]
            e = _o_prev(nxt, e)
        elif nxt[e] == start:
            return
        else:
            e = nxt[nxt[e]] ^ 2  # the left face's previous of the origin's next


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def triangulate(xy: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """``(corners (T, 3), status)``: the triangles of the ``n`` sites ``x, y`` (sorted, distinct;
    the frame's three corners follow them), each counter-clockwise from the edge GEOS starts it
    at, in GEOS's order (``status`` ``_UNSURE``: a walk that did not end, GEOS's error)."""
    cap = 3 * n + 3  # the frame, then each site joined to its triangle's three corners
    nxt = np.empty(4 * cap, np.int64)
    org = np.full(4 * cap, -1, np.int64)
    pos = np.full(4 * cap, -1, np.int64)  # each edge's place in the cached fan (_locate)
    fan = np.zeros((4, cap), np.int64)
    fan_length = np.zeros(1, np.int64)
    # the frame: edges 0, 4, 8 from corner n to n + 1, n + 1 to n + 2, n + 2 to n, each spliced
    # to the next (every index an int64: each inner function compiles once, for int64)
    zero = np.int64(0)
    for q in range(3):
        _new_edge(nxt, org, zero + q, zero + n + q, zero + n + (q + 1) % 3)
    for q in range(3):
        _splice(nxt, zero + 4 * q + 2, zero + 4 * ((q + 1) % 3), pos, fan_length)
    q = zero + 3
    for v in range(n):
        e = _locate(nxt, org, xy, v, q, pos, fan, fan_length)
        if e < 0:
            return np.zeros((0, 3), np.int64), _UNSURE
        base = _new_edge(nxt, org, q, org[e], v)
        q += 1
        _splice(nxt, base, e, pos, fan_length)
        start = base
        while True:  # connect(e, base.sym)
            c = _new_edge(nxt, org, q, org[e ^ 2], org[base ^ 2])
            q += 1
            _splice(nxt, c, _l_next(nxt, e), pos, fan_length)
            _splice(nxt, c ^ 2, base ^ 2, pos, fan_length)
            base = c
            e = _o_prev(nxt, base)
            if _l_next(nxt, e) == start:
                break
        _flips(nxt, org, xy, n, v, e, start, pos, fan_length)
    return _visit(nxt, org, n, q), _DONE


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _visit(nxt: np.ndarray, org: np.ndarray, n: int, n_quartets: int) -> np.ndarray:
    """The triangles without a frame corner, by GEOS's depth-first visit of the faces from the
    frame's first edge (a stack of the edges across each face's sides)."""
    visited = np.zeros(4 * n_quartets, np.bool_)
    stack = np.empty(2 * n_quartets + 1, np.int64)
    tri = np.empty((2 * n_quartets, 3), np.int64)
    stack[0] = 0
    size, m = 1, 0
    while size:
        size -= 1
        edge = stack[size]
        if visited[edge]:
            continue
        frame = False
        cur = edge
        for k in range(3):
            tri[m, k] = org[cur]
            frame |= org[cur] >= n or org[cur ^ 2] >= n
            if not visited[cur ^ 2]:
                stack[size] = cur ^ 2
                size += 1
            visited[cur] = True
            cur = _l_next(nxt, cur)
        m += 0 if frame else 1
    return tri[:m].copy()


def delaunay_triangles(samples: np.ndarray) -> np.ndarray | None:
    """``(T, 3)`` indices into ``samples`` (``(n, 2)``, distinct rows in lexicographic order, as
    :func:`~fuzzy_gym.fuzzy.crisp_graph.unique_points` gives them): the Delaunay triangles
    ``shapely.delaunay_triangles`` gives for these points, corner for corner and in its order;
    ``None`` where GEOS itself must answer (fewer than three rows, rows out of order or
    repeated, a non-finite one, a walk that does not end: GEOS's error, or another GEOS
    release than :data:`GEOS_VERSION`)."""
    xy = np.asarray(samples, dtype=np.float64)
    n = len(xy)
    if n < 3 or tuple(shapely.geos_version[:2]) != GEOS_VERSION or not np.all(np.isfinite(xy)):
        return None
    x, y = xy[:, 0], xy[:, 1]
    if not np.all((x[1:] > x[:-1]) | ((x[1:] == x[:-1]) & (y[1:] > y[:-1]))):
        return None
    # GEOS's frame: a triangle ten times the sites' extent beyond their bounds
    lo_x, hi_x, lo_y, hi_y = x[0], x[-1], float(y.min()), float(y.max())
    offset = max(hi_x - lo_x, hi_y - lo_y) * 10.0
    frame = np.array([[(hi_x + lo_x) / 2.0, hi_y + offset], [lo_x - offset, lo_y - offset],
                      [hi_x + offset, lo_y - offset]])
    tri, status = triangulate(np.concatenate([xy, frame]), n)
    return tri if status == _DONE else None
