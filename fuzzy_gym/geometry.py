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

__all__ = [
    "convex_parts",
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


def ccw(vertices: np.ndarray) -> np.ndarray:
    """Vertices in counter-clockwise order (positive signed area)."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    area2 = np.dot(x, _next(y)) - np.dot(_next(x), y)
    return v if area2 > 0 else v[::-1].copy()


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


def convex_parts(vertices: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """Split a simple polygon into convex pieces whose union is the polygon.

    A convex polygon comes back whole. A concave one is triangulated
    (constrained Delaunay, so no triangle leaves the polygon) and adjacent
    pieces are merged while their union stays convex (Hertel-Mehlhorn: at
    most four times the optimal number of parts). Each part is a CCW
    ``(k, 2)`` array. ``pymunk.Poly`` would silently take the convex hull of a
    concave list, so the environment and the planner both use these parts.
    """
    v = ccw(np.asarray(vertices, dtype=float))
    if _turns_left(v, 1e-9):
        return [_drop_collinear(v)]
    poly = Polygon(v)
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    parts: list[Polygon] = list(tris[shapely.area(tris) > 1e-12])
    rings = [np.asarray(p.exterior.coords) for p in parts]  # closed: the first vertex repeated
    areas = [p.area for p in parts]
    merged = True
    while merged:
        merged = False
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                # the compiled tests skip the pairs shapely would turn down (no shared edge,
                # or a union clearly not convex) and leave it the rest
                shares = _shared_boundary(rings[i], rings[j])
                if shares == _APART:
                    continue
                if shares == _UNSURE:
                    shared = parts[i].boundary.intersection(parts[j].boundary)
                    if shared.length <= 1e-9:
                        continue
                if _hull_area(np.concatenate((rings[i], rings[j]))) - (areas[i] + areas[j]) > (
                        1e-6 * max(areas[i] + areas[j], 1.0)):
                    continue
                union = parts[i].union(parts[j])
                if union.geom_type != "Polygon":
                    continue
                if abs(union.convex_hull.area - union.area) <= 1e-9 * max(union.area, 1.0):
                    parts[i] = union.convex_hull
                    rings[i], areas[i] = np.asarray(parts[i].exterior.coords), parts[i].area
                    del parts[j], rings[j], areas[j]
                    merged = True
                    break
            if merged:
                break
    out = []
    for p in parts:
        coords = np.asarray(p.exterior.coords[:-1])
        out.append(_drop_collinear(ccw(coords)))
    return out


_APART, _SHARED, _UNSURE = 0, 1, 2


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
    """Boundary edges of closed polygons as an ``(m, 4)`` array."""
    segs = [np.concatenate((p, _next(p)), axis=1)
            for p in (np.asarray(q, dtype=float) for q in polygons)]
    return np.concatenate(segs) if segs else np.zeros((0, 4))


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
    """Edges of CCW convex parts, without the diagonals two parts of one polygon share, and
    the part each edge belongs to.

    A shared diagonal lies inside the polygon: no ray from outside reaches it
    before the outer boundary, and it is never the nearest segment to an
    outside point, so dropping it changes neither ranges nor distances.
    """
    edges = polygon_segments(parts)
    part = np.repeat(np.arange(len(parts)), [len(p) for p in parts]).astype(np.int64)
    if len(edges) == 0:
        return edges, part
    key = np.round(edges, 9)
    fwd = {tuple(k) for k in key}
    keep = np.asarray([(k[2], k[3], k[0], k[1]) not in fwd for k in key], dtype=bool)
    return edges[keep], part[keep]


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
        walls = arena_segments(arena)[::-1][:, [2, 3, 0, 1]]  # CW: free space on the right
        obst, part = _boundary_edges([ccw(np.asarray(p, dtype=float)) for p in parts])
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
