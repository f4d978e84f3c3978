"""Convex hulls of a few points, compiled, vertex for vertex as shapely's ``convex_hull``.

The generator draws its convex obstacles as convex hulls and :func:`~fuzzy_gym.geometry.
convex_parts` merges pieces into them; both keep shapely's vertices and their order (maps and
trajectories depend on them), so :func:`hull_ring` follows GEOS's algorithm step for step:
the distinct points, the lowest one (least ``y``, then least ``x``) first, the others sorted
radially around it (clockwise, the nearer of two collinear ones first), a Graham scan, and
the ring cleaned of repeated and collinear points. Each orientation is GEOS's floating-point
filter; where the filter cannot decide (GEOS then computes in double-double precision), or
the input is beyond what this follows (more than 50 points, a hull that is not a polygon),
:func:`hull_ring` says so and the caller asks shapely.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["convex_hull_ring", "hull_ring"]

_UNDECIDED = 2
_SAFE_EPSILON = 1e-15  # GEOS's DP_SAFE_EPSILON: the filter's relative error bound
MAX_POINTS = 50  # GEOS reduces larger inputs first (not followed here)


@njit(cache=True)
def _orientation(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    """GEOS's orientation filter of ``c`` against the line ``a -> b``: 1 counter-clockwise,
    -1 clockwise, 0 collinear, or ``_UNDECIDED`` within the floating-point error bound."""
    left = (ax - cx) * (by - cy)
    right = (ay - cy) * (bx - cx)
    det = left - right
    if left > 0.0:
        if right <= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = left + right
    elif left < 0.0:
        if right >= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = -left - right
    else:
        return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
    bound = _SAFE_EPSILON * detsum
    if det >= bound or -det >= bound:
        return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
    return _UNDECIDED


@njit(cache=True)
def _before(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> int:
    """GEOS's radial order around ``o``: 1 where ``p`` comes before ``q`` (``o, p, q`` turn
    clockwise, or collinear with ``p`` nearer), 0 where it does not, ``_UNDECIDED``."""
    turn = _orientation(o[0], o[1], p[0], p[1], q[0], q[1])
    if turn == _UNDECIDED:
        return _UNDECIDED
    if turn != 0:
        return 1 if turn == -1 else 0
    if p[1] != q[1]:
        return 1 if p[1] < q[1] else 0
    return 1 if p[0] < q[0] else 0


@njit(cache=True)
def _between(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> int:
    """GEOS's ``isBetween``: 1 where ``b`` lies on the segment ``a c`` (collinear, between),
    0 where not, ``_UNDECIDED``."""
    turn = _orientation(a[0], a[1], b[0], b[1], c[0], c[1])
    if turn == _UNDECIDED:
        return _UNDECIDED
    if turn != 0:
        return 0
    if a[0] != c[0]:
        if (a[0] <= b[0] <= c[0]) or (c[0] <= b[0] <= a[0]):
            return 1
    if a[1] != c[1]:
        if (a[1] <= b[1] <= c[1]) or (c[1] <= b[1] <= a[1]):
            return 1
    return 0


@njit(cache=True)
def convex_hull_ring(points: np.ndarray) -> tuple[np.ndarray, bool]:
    n_in = len(points)
    pts = np.empty((n_in, 2))
    n = 0
    for i in range(n_in):  # the distinct points
        seen = False
        for j in range(n):
            if pts[j, 0] == points[i, 0] and pts[j, 1] == points[i, 1]:
                seen = True
                break
        if not seen:
            pts[n, 0], pts[n, 1] = points[i, 0], points[i, 1]
            n += 1
    empty = np.empty((0, 2))
    if n < 3 or n > MAX_POINTS:
        return empty, False
    low = 0
    for i in range(1, n):
        if pts[i, 1] < pts[low, 1] or (pts[i, 1] == pts[low, 1] and pts[i, 0] < pts[low, 0]):
            low = i
    o = pts[low].copy()
    pts[low, 0], pts[low, 1] = pts[0, 0], pts[0, 1]
    pts[0, 0], pts[0, 1] = o[0], o[1]
    for i in range(2, n):  # insertion sort of pts[1:] in the radial order (a total order)
        x, y = pts[i, 0], pts[i, 1]
        cur = np.array((x, y))
        m = i - 1
        while m >= 1:
            first = _before(o, cur, pts[m])
            if first == _UNDECIDED:
                return empty, False
            if first == 0:
                break
            pts[m + 1] = pts[m]
            m -= 1
        pts[m + 1, 0], pts[m + 1, 1] = x, y
    stack = np.empty(n + 1, np.int64)
    stack[0], stack[1], stack[2] = 0, 1, 2
    top = 3
    for i in range(3, n):  # Graham scan: pop while the turn is counter-clockwise
        p = stack[top - 1]
        top -= 1
        while top > 0:
            turn = _orientation(pts[stack[top - 1], 0], pts[stack[top - 1], 1], pts[p, 0],
                                pts[p, 1], pts[i, 0], pts[i, 1])
            if turn == _UNDECIDED:
                return empty, False
            if turn <= 0:
                break
            p = stack[top - 1]
            top -= 1
        stack[top] = p
        stack[top + 1] = i
        top += 2
    stack[top] = 0
    top += 1
    ring = np.empty((top, 2))
    k = 0
    prev = -1
    for i in range(top - 1):  # cleaned of repeated and collinear points
        cur, nxt = stack[i], stack[i + 1]
        if pts[cur, 0] == pts[nxt, 0] and pts[cur, 1] == pts[nxt, 1]:
            continue
        if prev >= 0:
            between = _between(pts[prev], pts[cur], pts[nxt])
            if between == _UNDECIDED:
                return empty, False
            if between == 1:
                continue
        ring[k] = pts[cur]
        k += 1
        prev = cur
    ring[k] = pts[stack[top - 1]]
    k += 1
    if k <= 3:  # GEOS: a line string
        return empty, False
    return ring[:k].copy(), True


def hull_ring(points: np.ndarray) -> np.ndarray | None:
    """The closed exterior ring ``(m + 1, 2)`` (clockwise, the first vertex repeated last) of
    ``shapely.convex_hull`` of the points ``(n, 2)`` (float64), or ``None`` where that is not
    followed here (see the module doc) or is not a polygon: then ask shapely."""
    ring, ok = convex_hull_ring(np.ascontiguousarray(points, dtype=np.float64))
    return ring if ok else None
