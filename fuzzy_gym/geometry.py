"""Polygon geometry shared by the environment and the planner.

Convex decomposition of simple polygons (shapely's constrained Delaunay
triangulation merged Hertel-Mehlhorn style), boundary segments, vectorised
point-segment distances and ray casting. Segments are ``(m, 4)`` arrays of
``x1, y1, x2, y2``; points ``(n, 2)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from numba import njit
from shapely.geometry import Polygon

from fuzzy_gym.hull import convex_hull_ring, hull_ring

__all__ = [
    "convex_parts",
    "convex_parts_of",
    "is_convex",
    "polygon_segments",
    "arena_segments",
    "point_segment_distance",
    "ray_cast",
    "ccw",
    "SegmentScene",
    "scan_segments",
]


def _next(a: np.ndarray) -> np.ndarray:
    """The rows of ``a`` shifted up by one, the first last: ``np.roll(a, -1, axis=0)``."""
    return np.concatenate((a[1:], a[:1]))


def _prev(a: np.ndarray) -> np.ndarray:
    """The rows of ``a`` shifted down by one, the last first: ``np.roll(a, 1, axis=0)``."""
    return np.concatenate((a[-1:], a[:-1]))


def _writable_c(v: np.ndarray) -> np.ndarray:
    """``v`` as a writable float64 array in C order (a copy only where it is not one): the
    compiled tests then see one array type, and compile once (numba types a read-only array,
    such as a cached scenario's, as a type of its own)."""
    if v.flags.c_contiguous and v.flags.writeable and v.dtype == np.float64:
        return v
    return np.array(v, dtype=np.float64, order="C")


def ccw(vertices: np.ndarray) -> np.ndarray:
    """Vertices in counter-clockwise order (positive signed area)."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim == 2 and v.shape[1] == 2:
        turn = _winding(_writable_c(v))
        if turn != 0:
            return v if turn > 0 else v[::-1].copy()
    x, y = v[:, 0], v[:, 1]
    area2 = np.dot(x, _next(y)) - np.dot(_next(x), y)
    return v if area2 > 0 else v[::-1].copy()


@njit(cache=True)
def _winding(v: np.ndarray) -> int:
    """The sign of :func:`ccw`'s signed area of ``v (n, 2)`` (1: counter-clockwise, -1: not),
    or 0 where it is too near zero to be sure whatever the order of the sums."""
    n = len(v)
    s1 = s2 = bound = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        a, b = v[i, 0] * v[j, 1], v[j, 0] * v[i, 1]
        s1 += a
        s2 += b
        bound += abs(a) + abs(b)
    area2 = s1 - s2
    if abs(area2) <= 8.0 * (n + 2) * 2.220446049250313e-16 * bound:
        return 0
    return 1 if area2 > 0 else -1


def _turns_left(v: np.ndarray, tol: float) -> bool:
    """Whether the CCW polygon ``v`` turns left (or goes straight, within ``tol``) at every
    vertex: it is convex."""
    d1 = _next(v) - v
    d2 = _next(d1)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return bool(np.all(cross >= -tol))


def is_convex(vertices: np.ndarray, tol: float = 1e-9) -> bool:
    return _turns_left(ccw(vertices), tol)


def _drop_collinear(v: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    prev, nxt = _prev(v), _next(v)
    cross = ((v[:, 0] - prev[:, 0]) * (nxt[:, 1] - v[:, 1])
             - (v[:, 1] - prev[:, 1]) * (nxt[:, 0] - v[:, 0]))
    keep = np.abs(cross) > tol
    return v[keep] if keep.sum() >= 3 else v


_APART, _SHARED, _UNSURE = 0, 1, 2  # two convex pieces' boundaries (_shared_boundary)
_CONVEX, _CONCAVE, _ORIENTATION_UNSURE = 0, 1, 2  # a polygon (_ccw_convex)


def convex_parts(vertices: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """Split a simple polygon into convex pieces whose union is the polygon.

    A convex polygon comes back whole. A concave one is triangulated
    (constrained Delaunay, so no triangle leaves the polygon) and adjacent
    pieces are merged while their union stays convex (Hertel-Mehlhorn: at
    most four times the optimal number of parts). Each part is a CCW
    ``(k, 2)`` array. ``pymunk.Poly`` would silently take the convex hull of a
    concave list, so the environment and the planner both use these parts.
    """
    return convex_parts_of([vertices])[0]


def convex_parts_of(polygons: Sequence[Sequence[Sequence[float]]]) -> list[list[np.ndarray]]:
    """:func:`convex_parts` of each of ``polygons``: the orientation and convexity tests
    compiled, the concave ones triangulated in one shapely call."""
    out: list[list[np.ndarray]] = []
    concave: list[int] = []
    rings: list[np.ndarray] = []
    for k, verts in enumerate(polygons):
        v = _writable_c(np.asarray(verts, dtype=float))
        status, v, dropped = _ccw_convex(v)
        if status == _ORIENTATION_UNSURE:  # a signed area at float noise: numpy's sums decide
            v = ccw(v)
            status = _CONVEX if _turns_left(v, 1e-9) else _CONCAVE
            dropped = _drop_collinear(v) if status == _CONVEX else v
        if status == _CONVEX:
            out.append([dropped])
        else:
            out.append([])
            concave.append(k)
            rings.append(v)
    if concave:
        ring_of = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
        polys = shapely.polygons(shapely.linearrings(np.concatenate(rings), indices=ring_of))
        tris, owner = shapely.get_parts(shapely.constrained_delaunay_triangles(polys),
                                        return_index=True)
        areas = shapely.area(tris)
        keep = areas > 1e-12
        tris, owner, areas = tris[keep], owner[keep], areas[keep]
        coords, which = shapely.get_coordinates(tris, return_index=True)
        bounds = np.zeros(len(tris) + 1, dtype=np.int64)
        np.cumsum(np.bincount(which, minlength=len(tris)), out=bounds[1:])
        first = np.searchsorted(owner, np.arange(len(concave) + 1)).tolist()
        for c, k in enumerate(concave):
            out[k] = _parts_of_triangles(tris, coords, bounds, areas, first[c], first[c + 1])
    return out


def _parts_of_triangles(tris: np.ndarray, coords: np.ndarray, bounds: np.ndarray,
                        areas: np.ndarray, lo: int, hi: int) -> list[np.ndarray]:
    """:func:`_merged_parts` of the triangles ``tris[lo:hi]`` of one polygon (their closed
    rings ``coords[bounds[t]:bounds[t + 1]]``, their ``areas``): the compiled merges on the
    rings as they lie in ``coords`` where they decide every step, else the loop."""
    if hi - lo > 1:
        pool, at, lens, alive, done = _merged_compiled(coords[bounds[lo]:bounds[hi]],
                                                       np.diff(bounds[lo:hi + 1]), areas[lo:hi])
        if done:
            return _convex_rings([pool[at[s]:at[s] + lens[s]] for s in np.flatnonzero(alive)])
    return _merged_parts(list(tris[lo:hi]), [coords[bounds[t]:bounds[t + 1]] for t in
                                             range(lo, hi)], areas[lo:hi].tolist(),
                         compiled=False)


def _merged_parts(parts: list, rings: list[np.ndarray], areas: list[float],
                  compiled: bool = True) -> list[np.ndarray]:
    """The triangles ``parts`` of one polygon (their closed rings, their areas) merged while the
    union of two stays convex, first pair first and again from the first after each merge, as
    CCW parts. A pair turned down is not tried again until one of its two changes (the same
    merges as trying every pair again).

    The compiled tests (:func:`_merge_tests`) skip the pairs shapely would turn down (no shared
    edge, or a union clearly not convex) and leave it the rest. They are computed once, and
    after a merge again only for the merged part's pairs (a pair's test reads only its two
    parts): the same tests, and so the same merges in the same order, as computing all of
    them after each merge, in time that grows with the square of the triangles, not the cube.
    ``compiled=False``: the loop alone (the compiled merges have been tried).
    """
    n = len(parts)
    if n > 1 and compiled:  # the merges compiled, where they decide every step as below
        pool, at, lens, alive, done = _merged_compiled(np.concatenate(rings),
                                                       np.array([len(r) for r in rings]),
                                                       np.array(areas))
        if done:
            return _convex_rings([pool[at[s]:at[s] + lens[s]]
                                  for s in np.flatnonzero(alive)])
    tests = _merge_tests(np.concatenate(rings), np.array([len(r) for r in rings]),
                         np.array(areas)) if n > 1 else np.zeros((n, n), np.int64)
    # the pieces keep their slots (a merged one the first's, the second's left empty): the
    # slots of the pieces left are in the order of the list the merges are defined on
    tried = tests == _APART  # pairs that need no try: apart, or turned down since they changed
    tried[np.tril_indices(n)] = True
    alive = np.ones(n, dtype=bool)
    sizes = np.array([len(r) for r in rings])
    at = 0  # every pair before this one in row-major order has been tried
    while True:
        at = _first_untried(tried, at)
        if at < 0:
            break
        i, j = divmod(at, n)
        union = _convex_union(parts, rings, areas, i, j, tests[i, j])
        if union is None:
            tried[i, j] = True
            continue
        parts[i], rings[i], areas[i] = union
        sizes[i] = len(rings[i])
        alive[j] = False
        tried[j, :] = tried[:, j] = True
        left = np.flatnonzero(alive)
        k = int(np.searchsorted(left, i))
        row = _merge_tests_of(np.concatenate([rings[s] for s in left]), sizes[left],
                              np.array([areas[s] for s in left]), k)
        tests[i, left[k + 1:]], tests[left[:k], i] = row[k + 1:], row[:k]
        tried[i, left[k + 1:]], tried[left[:k], i] = row[k + 1:] == _APART, row[:k] == _APART
        # the pairs before (i, j) were all tried, and only those of piece i changed
        col = np.flatnonzero(~tried[:i, i])
        at = min(at, int(col[0]) * n + i) if col.size else min(at, i * n)
    return _convex_rings([rings[s] for s in np.flatnonzero(alive)])


def _convex_rings(rings: list[np.ndarray]) -> list[np.ndarray]:
    """The merged pieces' closed rings as CCW parts, collinear vertices dropped."""
    out = []
    for ring in rings:
        status, v, dropped = _ccw_convex(np.ascontiguousarray(ring[:-1]))
        if status == _ORIENTATION_UNSURE:
            dropped = _drop_collinear(ccw(ring[:-1]))
        elif status == _CONCAVE:
            dropped = _drop_collinear(v)
        out.append(dropped)
    return out


def _convex_union(parts: list, rings: list[np.ndarray], areas: list[float], i: int, j: int,
                  test: int) -> tuple | None:
    """``(polygon or None, closed ring, area)`` of the convex hull of the convex pieces ``i``
    and ``j`` where it is their union (they share a stretch of boundary and the union is
    convex), else ``None``; ``test`` is :func:`_merge_tests`' for the pair. Two pieces with a
    common edge are one polygon whose hull is that of their vertices: the compiled hull gives
    shapely's ring (:func:`fuzzy_gym.hull.hull_ring`), and the polygon is made only where
    shapely needs it later (``parts[k]`` is then ``None``)."""
    if test == _APART:
        return None
    total = areas[i] + areas[j]
    if test == _SHARED:
        ring = hull_ring(np.concatenate((rings[i], rings[j])))
        if ring is not None:
            area = _ring_area(ring)
            if abs(area - total) > 1e-9 * max(total, 1.0):
                return None
            return None, ring, area
    a, b = (parts[k] if parts[k] is not None else Polygon(rings[k]) for k in (i, j))
    if test == _UNSURE:
        shared = a.boundary.intersection(b.boundary)
        if shared.length <= 1e-9:
            return None
    union = a.union(b)
    if union.geom_type != "Polygon":
        return None
    hull = union.convex_hull
    if abs(hull.area - union.area) <= 1e-9 * max(union.area, 1.0):
        return hull, np.asarray(hull.exterior.coords), hull.area
    return None


#: half-width of the band around a threshold of the compiled merges in which an area test
#: counts as undecided (the areas of merged pieces are summed in another order than numpy's
#: ``np.dot``, about 1e-13 of a piece's coordinates squared apart)
_AREA_BAND = 1e-11


@njit(cache=True)
def _merged_compiled(coords: np.ndarray, sizes: np.ndarray, areas: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """:func:`_merged_parts`' loop over the convex pieces whose closed rings are ``coords``
    one after the other (``sizes`` points each, areas ``areas``), compiled: ``(pool, at,
    lens, alive, done)``, the rings in a pool ``(m, 2)`` (piece ``k``'s from ``at[k]``,
    ``lens[k]`` points) and which pieces are left. ``done`` is False where a step is one this
    does not decide as the loop does (a union shapely computes there: an unsure shared
    boundary whose collinear edges may overlap, a hull :func:`fuzzy_gym.hull.hull_ring` does
    not follow; an area test within :data:`_AREA_BAND` of its threshold): the loop runs then."""
    n = len(sizes)
    tests = _merge_tests(coords, sizes, areas)
    start, boxes = _starts_and_boxes(coords, sizes)
    pool = np.empty((2 * len(coords), 2))  # the rings, a merged one appended
    pool[:len(coords)] = coords
    used = len(coords)
    at_ = start[:n].copy()  # where each piece's ring starts in the pool
    lens = sizes.copy()
    area = areas.copy()
    tried = tests == _APART
    for i in range(n):
        tried[i, :i + 1] = True
    alive = np.ones(n, np.bool_)
    at = 0
    while True:
        at = _first_untried(tried, at)
        if at < 0:
            return pool, at_, lens, alive, True
        i, j = at // n, at % n
        a, b = pool[at_[i]:at_[i] + lens[i]], pool[at_[j]:at_[j] + lens[j]]
        if tests[i, j] != _SHARED:  # unsure: shapely's union, unless surely no shared length
            if not _surely_apart(a, b):
                return pool, at_, lens, alive, False
            tried[i, j] = True
            continue
        ring, ok = convex_hull_ring(np.concatenate((a, b)))
        if not ok:
            return pool, at_, lens, alive, False
        total = area[i] + area[j]
        scale = max(total, 1.0)
        dev = abs(_shoelace(ring) - total)
        if abs(dev - 1e-9 * scale) <= _AREA_BAND * scale:
            return pool, at_, lens, alive, False
        if dev > 1e-9 * scale:
            tried[i, j] = True
            continue
        if used + len(ring) > len(pool):
            grown = np.empty((2 * (used + len(ring)), 2))
            grown[:used] = pool[:used]
            pool = grown
        pool[used:used + len(ring)] = ring
        at_[i], lens[i] = used, len(ring)
        used += len(ring)
        area[i] = _shoelace(ring)
        _box_of(ring, boxes, i)
        alive[j] = False
        tried[j, :] = True
        tried[:, j] = True
        for s in range(n):  # the merged piece's pairs again
            if s == i or not alive[s]:
                continue
            lo, hi = min(i, s), max(i, s)
            test = _APART
            if _boxes_meet(boxes, i, s):
                test = _banded_pair_test(pool[at_[lo]:at_[lo] + lens[lo]],
                                         pool[at_[hi]:at_[hi] + lens[hi]], area[lo] + area[hi])
                if test < 0:
                    return pool, at_, lens, alive, False
            tests[lo, hi] = test
            tried[lo, hi] = test == _APART
        first = i * n
        for r in range(i):
            if not tried[r, i]:
                first = r * n + i
                break
        at = min(at, first)


@njit(cache=True)
def _shoelace(ring: np.ndarray) -> float:
    """The area enclosed by the closed ring ``(m + 1, 2)``, as :func:`_ring_area`."""
    s1 = s2 = 0.0
    for k in range(len(ring) - 1):
        s1 += ring[k, 0] * ring[k + 1, 1]
        s2 += ring[k + 1, 0] * ring[k, 1]
    return 0.5 * abs(s1 - s2)


@njit(cache=True)
def _box_of(ring: np.ndarray, boxes: np.ndarray, k: int) -> None:
    """Row ``k`` of ``boxes``: the bounding box of ``ring``."""
    boxes[k, 0], boxes[k, 1] = ring[:, 0].min(), ring[:, 1].min()
    boxes[k, 2], boxes[k, 3] = ring[:, 0].max(), ring[:, 1].max()


@njit(cache=True)
def _banded_pair_test(a: np.ndarray, b: np.ndarray, total: float) -> int:
    """:func:`_pair_test`, or -1 where its hull test lies within :data:`_AREA_BAND` of its
    threshold (``total`` summed from areas of :func:`_shoelace`)."""
    shares = _shared_boundary(a, b)
    if shares == _APART:
        return _APART
    both = np.concatenate((a, b))
    scale = max(total, 1.0)
    excess = _hull_area(both) - total
    if abs(excess - 1e-6 * scale) <= _AREA_BAND * scale:
        return -1
    return _APART if excess > 1e-6 * scale else shares


@njit(cache=True)
def _surely_apart(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the boundaries of the closed rings ``a`` and ``b`` surely share no length: every
    pair of their edges that :func:`_shared_boundary` finds collinear within 1e-7 m lies more
    than 1e-6 m apart along the line (no edge of length zero, no edge in common)."""
    for i in range(len(a) - 1):
        dx, dy = a[i + 1, 0] - a[i, 0], a[i + 1, 1] - a[i, 1]
        length = math.sqrt(dx * dx + dy * dy)
        if length <= 1e-6:
            return False
        for j in range(len(b) - 1):
            c0 = (dx * (b[j, 1] - a[i, 1]) - dy * (b[j, 0] - a[i, 0])) / length
            c1 = (dx * (b[j + 1, 1] - a[i, 1]) - dy * (b[j + 1, 0] - a[i, 0])) / length
            if abs(c0) <= 1e-7 and abs(c1) <= 1e-7:
                u0 = (dx * (b[j, 0] - a[i, 0]) + dy * (b[j, 1] - a[i, 1])) / length
                u1 = (dx * (b[j + 1, 0] - a[i, 0]) + dy * (b[j + 1, 1] - a[i, 1])) / length
                if not (max(u0, u1) < -1e-6 or min(u0, u1) > length + 1e-6):
                    return False
    return True


@njit(cache=True)
def _merge_tests(coords: np.ndarray, sizes: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """``(n, n)``: for each pair ``i < j`` of the convex pieces whose closed rings are
    ``coords`` one after the other (``sizes`` points each; areas ``areas``),
    :func:`_pair_test` of the two (``_APART`` elsewhere)."""
    n = len(sizes)
    start, boxes = _starts_and_boxes(coords, sizes)
    out = np.full((n, n), _APART, np.int64)
    for i in range(n):
        a = coords[start[i]:start[i + 1]]
        for j in range(i + 1, n):
            if _boxes_meet(boxes, i, j):
                out[i, j] = _pair_test(a, coords[start[j]:start[j + 1]], areas[i] + areas[j])
    return out


@njit(cache=True)
def _first_untried(tried: np.ndarray, at: int) -> int:
    """The first pair from flat position ``at`` on (row-major) not yet ``tried``, or -1."""
    flat = tried.ravel()
    for k in range(at, flat.size):
        if not flat[k]:
            return k
    return -1


@njit(cache=True)
def _merge_tests_of(coords: np.ndarray, sizes: np.ndarray, areas: np.ndarray,
                    i: int) -> np.ndarray:
    """``(n,)``: the tests of :func:`_merge_tests` of piece ``i`` with each other piece ``k``
    (the pair taken in the order ``min(i, k), max(i, k)``, as there)."""
    n = len(sizes)
    start, boxes = _starts_and_boxes(coords, sizes)
    out = np.full(n, _APART, np.int64)
    for k in range(n):
        if k != i and _boxes_meet(boxes, i, k):
            lo, hi = min(i, k), max(i, k)
            out[k] = _pair_test(coords[start[lo]:start[lo + 1]], coords[start[hi]:start[hi + 1]],
                                areas[lo] + areas[hi])
    return out


@njit(cache=True)
def _starts_and_boxes(coords: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each ring starts in ``coords`` ``(n + 1,)`` and its bounding box ``(n, 4)``."""
    n = len(sizes)
    start = np.zeros(n + 1, np.int64)
    boxes = np.empty((n, 4))
    for k in range(n):
        start[k + 1] = start[k] + sizes[k]
        boxes[k, 0] = boxes[k, 2] = coords[start[k], 0]
        boxes[k, 1] = boxes[k, 3] = coords[start[k], 1]
        for m in range(start[k], start[k + 1]):
            boxes[k, 0] = min(boxes[k, 0], coords[m, 0])
            boxes[k, 1] = min(boxes[k, 1], coords[m, 1])
            boxes[k, 2] = max(boxes[k, 2], coords[m, 0])
            boxes[k, 3] = max(boxes[k, 3], coords[m, 1])
    return start, boxes


@njit(cache=True)
def _boxes_meet(boxes: np.ndarray, i: int, j: int) -> bool:
    """Whether the bounding boxes of pieces ``i`` and ``j`` touch or overlap. Pieces whose
    boxes are apart have no point in common: :func:`_convex_union` turns them down whatever
    their test, so ``_APART`` for them gives the same merges and spares the test."""
    return (boxes[i, 0] <= boxes[j, 2] and boxes[j, 0] <= boxes[i, 2]
            and boxes[i, 1] <= boxes[j, 3] and boxes[j, 1] <= boxes[i, 3])


@njit(cache=True)
def _pair_test(a: np.ndarray, b: np.ndarray, total: float) -> int:
    """:func:`_shared_boundary` of the closed rings ``a`` and ``b``, or ``_APART`` where the
    convex hull of the two is larger than their areas (``total``) by more than 1e-6 of them
    (their union is not convex)."""
    shares = _shared_boundary(a, b)
    if shares == _APART:
        return _APART
    both = np.empty((len(a) + len(b), 2))
    for k in range(len(a) + len(b)):
        both[k, 0] = a[k, 0] if k < len(a) else b[k - len(a), 0]
        both[k, 1] = a[k, 1] if k < len(a) else b[k - len(a), 1]
    if _hull_area(both) - total > 1e-6 * max(total, 1.0):
        return _APART
    return shares


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _ccw_convex(v: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """``(status, ccw, dropped)`` of a polygon ``v`` ``(n, 2)``: :func:`ccw` of it (the same
    vertices, the same order) and whether that turns left within 1e-9 at every vertex
    (``_CONVEX``, as :func:`_turns_left`; ``dropped`` is then :func:`_drop_collinear` of it)
    or not (``_CONCAVE``); ``_ORIENTATION_UNSURE`` where the signed area is too near zero for
    a sum in another order (numpy's) to be sure to give its sign."""
    n = len(v)
    s1 = s2 = mag = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        t1, t2 = v[i, 0] * v[j, 1], v[j, 0] * v[i, 1]
        s1 += t1
        s2 += t2
        mag += abs(t1) + abs(t2)
    if not abs(s1 - s2) > 1e-9 * mag:
        return _ORIENTATION_UNSURE, v, v
    w = v.copy() if s1 - s2 > 0 else v[::-1].copy()
    # the cross product at each vertex, as _drop_collinear's (and _turns_left's, one later)
    cross = np.empty(n)
    convex = True
    kept = 0
    for i in range(n):
        p = i - 1 if i > 0 else n - 1
        q = i + 1 if i + 1 < n else 0
        cross[i] = ((w[i, 0] - w[p, 0]) * (w[q, 1] - w[i, 1])
                    - (w[i, 1] - w[p, 1]) * (w[q, 0] - w[i, 0]))
        convex &= cross[i] >= -1e-9
        kept += abs(cross[i]) > 1e-9
    if not convex:
        return _CONCAVE, w, w
    if kept < 3:
        return _CONVEX, w, w
    dropped = np.empty((kept, 2))
    m = 0
    for i in range(n):
        if abs(cross[i]) > 1e-9:
            dropped[m, 0], dropped[m, 1] = w[i, 0], w[i, 1]
            m += 1
    return _CONVEX, w, dropped



def _ring_area(ring: np.ndarray) -> float:
    """The area enclosed by the closed ring ``(m + 1, 2)`` (the shoelace formula)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _shared_boundary(a: np.ndarray, b: np.ndarray) -> int:
    """Whether the closed rings ``a`` and ``b`` (``(n, 2)``, the first vertex repeated last) of
    two convex pieces with disjoint interiors share a stretch of boundary: ``_SHARED`` where
    they have an edge longer than 1e-6 m with the same two ends, ``_APART`` where no two of
    their edges are within 1e-7 m of collinear (the boundaries then meet in points at most:
    no length), else ``_UNSURE``."""
    out = _APART
    for i in range(len(a) - 1):
        dx, dy = a[i + 1, 0] - a[i, 0], a[i + 1, 1] - a[i, 1]
        length = math.sqrt(dx * dx + dy * dy)
        if length == 0.0:
            out = _UNSURE
            continue
        for j in range(len(b) - 1):
            same = ((b[j, 0] == a[i, 0] and b[j, 1] == a[i, 1]
                     and b[j + 1, 0] == a[i + 1, 0] and b[j + 1, 1] == a[i + 1, 1])
                    or (b[j, 0] == a[i + 1, 0] and b[j, 1] == a[i + 1, 1]
                        and b[j + 1, 0] == a[i, 0] and b[j + 1, 1] == a[i, 1]))
            if same and length > 1e-6:
                return _SHARED
            # the distances of b's edge ends from the line of a's edge
            c0 = (dx * (b[j, 1] - a[i, 1]) - dy * (b[j, 0] - a[i, 0])) / length
            c1 = (dx * (b[j + 1, 1] - a[i, 1]) - dy * (b[j + 1, 0] - a[i, 0])) / length
            if abs(c0) <= 1e-7 and abs(c1) <= 1e-7:
                out = _UNSURE
    return out


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _hull_area(p: np.ndarray) -> float:
    """The area of the convex hull of the points ``p`` (``(n, 2)``; Andrew's monotone chain)."""
    q = p.copy()
    n = len(q)
    for i in range(1, n):  # by x, then y (insertion: a few points)
        x, y = q[i, 0], q[i, 1]
        m = i - 1
        while m >= 0 and (q[m, 0] > x or (q[m, 0] == x and q[m, 1] > y)):
            q[m + 1] = q[m]
            m -= 1
        q[m + 1, 0], q[m + 1, 1] = x, y
    hull = np.empty((2 * n, 2))
    k = 0
    for rnd in range(2):  # the lower chain left to right, then the upper one back
        start = k
        for m in range(n):
            i = m if rnd == 0 else n - 1 - m
            while k >= start + 2 and ((hull[k - 1, 0] - hull[k - 2, 0]) * (q[i, 1] - hull[k - 2, 1])
                                      - (hull[k - 1, 1] - hull[k - 2, 1])
                                      * (q[i, 0] - hull[k - 2, 0])) <= 0.0:
                k -= 1
            hull[k] = q[i]
            k += 1
        k -= 1  # the last point of each chain starts the other
    area2 = 0.0
    for i in range(k):
        j = (i + 1) % k
        area2 += hull[i, 0] * hull[j, 1] - hull[j, 0] * hull[i, 1]
    return 0.5 * abs(area2)


def polygon_segments(polygons: Sequence[np.ndarray]) -> np.ndarray:
    """Boundary edges of closed polygons as an ``(m, 4)`` array: each vertex and the next
    (the first after the last), polygon after polygon, in one numpy pass over them all."""
    arrays = [np.asarray(q, dtype=float) for q in polygons]
    if not arrays:
        return np.zeros((0, 4))
    coords = np.concatenate(arrays)
    sizes = np.array([len(a) for a in arrays])
    ends = np.cumsum(sizes)
    nxt = np.arange(1, len(coords) + 1)
    some = sizes > 0
    nxt[ends[some] - 1] = (ends - sizes)[some]  # a polygon's last vertex: its first next
    return np.concatenate((coords, coords[nxt]), axis=1)


def arena_segments(arena: Sequence[float]) -> np.ndarray:
    """The four walls of ``[xmin, ymin, xmax, ymax]`` as segments (CCW)."""
    x0, y0, x1, y1 = arena
    return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]],
                    dtype=float)


def point_segment_distance(points: np.ndarray,
                           segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to each segment and the nearest points.

    Returns ``dist (n, m)`` and ``nearest (n, m, 2)``.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    a = segments[:, :2]
    ab = segments[:, 2:] - a
    ap = p[:, None, :] - a[None]
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("nmk,mk->nm", ap, ab) / denom, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    diff = p[:, None, :] - nearest
    return np.sqrt(np.einsum("nmk,nmk->nm", diff, diff)), nearest


def ray_cast(
    origin: np.ndarray, angles: np.ndarray, segments: np.ndarray, max_range: float
) -> np.ndarray:
    """Range along each ray from ``origin`` to the first segment hit, capped at ``max_range``.

    One numpy pass over all rays and segments (no Python loop over beams).
    """
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (n, 2)
    a = segments[:, :2] - origin  # (m, 2)
    e = segments[:, 2:] - segments[:, :2]  # (m, 2)
    denom = d[:, 0, None] * e[None, :, 1] - d[:, 1, None] * e[None, :, 0]  # (n, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (a[None, :, 0] * e[None, :, 1] - a[None, :, 1] * e[None, :, 0]) / denom
        u = (a[None, :, 0] * d[:, 1, None] - a[None, :, 1] * d[:, 0, None]) / denom
    hit = (t >= 0) & (u >= 0) & (u <= 1) & np.isfinite(t)
    t = np.where(hit, t, max_range)
    return np.minimum(t.min(axis=1), max_range)


def _boundary_edges(parts: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Edges of CCW convex parts, without the diagonals two parts of one polygon share, and the
    part each edge belongs to: an edge is dropped where another runs the other way between the
    same two ends, rounded to 1e-9 m (:func:`_unpaired`).

    A shared diagonal lies inside the polygon: no ray from outside reaches it
    before the outer boundary, and it is never the nearest segment to an
    outside point, so dropping it changes neither ranges nor distances.
    """
    edges = polygon_segments(parts)
    part = np.repeat(np.arange(len(parts)), [len(p) for p in parts]).astype(np.int64)
    if len(edges) == 0:
        return edges, part
    keep = _unpaired(edges)
    return edges[keep], part[keep]


_ROW = np.dtype((np.void, 32))  # an edge's four float64 numbers as one value


def _unpaired(edges: np.ndarray) -> np.ndarray:
    """Whether each of the edges ``(m, 4)`` has no edge the other way between its two ends,
    the ends rounded to 1e-9 m: whether ``(x2, y2, x1, y1)`` of its rounded numbers is not among
    the rounded edges (as tuples of floats in a set: equal numbers, -0.0 equal to 0.0, a NaN
    equal to nothing), by their bytes after adding 0.0 (which turns -0.0 into 0.0 alone); an
    edge with a NaN end pairs with none."""
    r = np.round(edges, 9)
    r += 0.0
    fwd = r.view(_ROW).ravel()
    rev = np.ascontiguousarray(r[:, [2, 3, 0, 1]]).view(_ROW).ravel()
    rows = np.sort(fwd)
    at = np.searchsorted(rows, rev)
    at[at == len(rows)] = 0
    return (rows[at] != rev) | np.isnan(r).any(axis=1)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def scan_segments(segments: np.ndarray, x: float, y: float, heading: float, beam_cos: np.ndarray,
                  beam_sin: np.ndarray, max_range: float, ranges: np.ndarray,
                  hits: np.ndarray) -> float:
    """Lidar ranges from ``(x, y)`` into ``ranges (n,)`` and the distance to the nearest segment;
    ``hits (n,)`` gets the segment each beam hit first (-1: none within ``max_range``).

    ``segments (m, 4)`` are oriented with free space on their right. A beam can hit a
    segment first only when it crosses it from its right to its left, so a segment is
    tested only when the sensor is on its right (its front face) and within ``max_range``
    of it. Beam ``b`` points along ``heading`` plus the angle whose cosine and sine are
    ``beam_cos[b]``, ``beam_sin[b]``; ranges are capped at ``max_range`` (m).
    """
    c, s = math.cos(heading), math.sin(heading)
    n = len(beam_cos)
    for b in range(n):
        ranges[b] = max_range
        hits[b] = -1
    nearest2 = math.inf
    for k in range(len(segments)):
        ax, ay = segments[k, 0] - x, segments[k, 1] - y  # A - o
        ex, ey = segments[k, 2] - segments[k, 0], segments[k, 3] - segments[k, 1]
        t = min(max(-(ax * ex + ay * ey) / max(ex * ex + ey * ey, 1e-300), 0.0), 1.0)
        dx, dy = ax + t * ex, ay + t * ey  # from the sensor to the segment's nearest point
        d2 = dx * dx + dy * dy
        nearest2 = min(nearest2, d2)
        front = ex * ay - ey * ax  # cross(e, A - o) > 0: the sensor is on the segment's right
        if front <= 0.0 or d2 > max_range * max_range:
            continue
        for b in range(n):
            ux, uy = c * beam_cos[b] - s * beam_sin[b], s * beam_cos[b] + c * beam_sin[b]
            denom = ux * ey - uy * ex  # cross(d, e) < 0: the beam crosses from right to left
            cross_u = ax * uy - ay * ux  # u = cross(A - o, d) / denom in [0, 1]
            if denom < 0.0 and denom <= cross_u <= 0.0:
                r = -front / denom  # t = cross(A - o, e) / denom
                if r < ranges[b]:
                    ranges[b], hits[b] = r, k
    return math.sqrt(nearest2)


class SegmentScene:
    """Lidar and clearance queries against a fixed set of segments.

    The environment's hot path: :meth:`scan` gives the range of every beam and the
    distance from the sensor to the nearest segment in one compiled pass
    (:func:`scan_segments`) over the segments, each tested against the beams only where
    it can be hit first.

    Segments are oriented with free space on their right: obstacle parts are
    CCW (interior on the left), the arena walls CW. A ray can then hit a
    segment first only when it crosses from its right to its left, which
    lets :meth:`scan` skip back faces and never divide by zero. Results agree
    with :func:`ray_cast` for any sensor position in free space.

    Parameters
    ----------
    parts : convex CCW parts of every obstacle (``convex_parts`` output), ``(k, 2)`` each.
    arena : ``[xmin, ymin, xmax, ymax]`` in metres (walls on its border).
    beam_angles : ``(n,)`` beam directions in the sensor frame (rad).
    max_range : ranges are capped here (m).
    owners : ``(k,)`` the obstacle each part belongs to (default: its own index); ``owner``
        then gives it per segment (-1: an arena wall), for :meth:`scan`'s ``hits``.
    """

    def __init__(
        self,
        parts: Sequence[np.ndarray],
        arena: Sequence[float],
        beam_angles: np.ndarray,
        max_range: float,
        owners: Sequence[int] | None = None,
    ):
        self._build([ccw(np.asarray(p, dtype=float)) for p in parts], arena, beam_angles,
                    max_range, owners)

    def _build(self, parts: list[np.ndarray], arena: Sequence[float], beam_angles: np.ndarray,
               max_range: float, owners: Sequence[int] | None) -> None:
        """The scene of the CCW ``parts`` (the constructor's arguments)."""
        walls = arena_segments(arena)[::-1][:, [2, 3, 0, 1]]  # CW: free space on the right
        obst, part = _boundary_edges(parts)
        owners = np.arange(len(parts)) if owners is None else np.asarray(owners, dtype=np.int64)
        self.segments = np.ascontiguousarray(np.concatenate([obst, walls]))
        self.segments.flags.writeable = False
        self.owner = np.r_[owners[part] if len(part) else np.zeros(0, np.int64),
                           np.full(len(walls), -1)].astype(np.int64)
        self.owner.flags.writeable = False
        self.max_range = float(max_range)
        self.beam_angles = np.asarray(beam_angles, dtype=float)
        self._cos = np.ascontiguousarray(np.cos(self.beam_angles))
        self._sin = np.ascontiguousarray(np.sin(self.beam_angles))

    def scan(self, x: float, y: float, heading: float, out: np.ndarray | None = None,
             hits: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Beam ranges ``(n,)`` in metres (capped at ``max_range``) and the distance (m) to the
        nearest segment. The ranges are written into ``out`` (float64, ``(n,)``) when given,
        the segment each beam hit into ``hits`` (int64, ``(n,)``, -1: none; ``owner[hits]`` is
        its obstacle)."""
        ranges = np.empty(len(self._cos)) if out is None else out
        hits = np.empty(len(self._cos), np.int64) if hits is None else hits
        nearest = scan_segments(self.segments, float(x), float(y), float(heading), self._cos,
                                self._sin, self.max_range, ranges, hits)
        return ranges, nearest
