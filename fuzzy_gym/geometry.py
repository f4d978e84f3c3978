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
]


def ccw(vertices: np.ndarray) -> np.ndarray:
    """Vertices in counter-clockwise order (positive signed area)."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    area2 = np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)
    return v if area2 > 0 else v[::-1].copy()


def is_convex(vertices: np.ndarray, tol: float = 1e-9) -> bool:
    v = ccw(vertices)
    d1 = np.roll(v, -1, axis=0) - v
    d2 = np.roll(d1, -1, axis=0)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return bool(np.all(cross >= -tol))


def _drop_collinear(v: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
    cross = (v[:, 0] - prev[:, 0]) * (nxt[:, 1] - v[:, 1]) - (v[:, 1] - prev[:, 1]) * (nxt[:, 0] - v[:, 0])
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
    if is_convex(v):
        return [_drop_collinear(v)]
    poly = Polygon(v)
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    parts: list[Polygon] = [t for t in tris if t.area > 1e-12]
    merged = True
    while merged:
        merged = False
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                shared = parts[i].boundary.intersection(parts[j].boundary)
                if shared.length <= 1e-9:
                    continue
                union = parts[i].union(parts[j])
                if union.geom_type != "Polygon":
                    continue
                if abs(union.convex_hull.area - union.area) <= 1e-9 * max(union.area, 1.0):
                    parts[i] = union.convex_hull
                    del parts[j]
                    merged = True
                    break
            if merged:
                break
    out = []
    for p in parts:
        coords = np.asarray(p.exterior.coords[:-1])
        out.append(_drop_collinear(ccw(coords)))
    return out


def polygon_segments(polygons: Sequence[np.ndarray]) -> np.ndarray:
    """Boundary edges of closed polygons as an ``(m, 4)`` array."""
    segs = [np.c_[p, np.roll(p, -1, axis=0)] for p in (np.asarray(q, dtype=float) for q in polygons)]
    return np.concatenate(segs) if segs else np.zeros((0, 4))


def arena_segments(arena: Sequence[float]) -> np.ndarray:
    """The four walls of ``[xmin, ymin, xmax, ymax]`` as segments (CCW)."""
    x0, y0, x1, y1 = arena
    return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]], dtype=float)


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


def _boundary_edges(parts: Sequence[np.ndarray]) -> np.ndarray:
    """Edges of CCW convex parts, without the diagonals two parts of one polygon share.

    A shared diagonal lies inside the polygon: no ray from outside reaches it
    before the outer boundary, and it is never the nearest segment to an
    outside point, so dropping it changes neither ranges nor distances.
    """
    edges = polygon_segments(parts)
    if len(edges) == 0:
        return edges
    key = np.round(edges, 9)
    fwd = {tuple(k) for k in key}
    keep = [(k[2], k[3], k[0], k[1]) not in fwd for k in key]
    return edges[np.asarray(keep, dtype=bool)]


class SegmentScene:
    """Lidar and clearance queries against a fixed set of segments, precomputed.

    The environment's hot path: one call of :meth:`scan` gives the range of
    every beam and the distance from the sensor to the nearest segment, with
    two small matrix products and a handful of numpy ufuncs (no Python loop
    over beams or segments). Everything that does not depend on the pose is
    folded into one ``(10, 8m)`` matrix at construction.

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
    """

    _CULL_ABOVE = 48  # segments; above this, beams are cast only at segments within range

    def __init__(
        self,
        parts: Sequence[np.ndarray],
        arena: Sequence[float],
        beam_angles: np.ndarray,
        max_range: float,
    ):
        walls = arena_segments(arena)[::-1][:, [2, 3, 0, 1]]  # CW: free space on the right
        obst = _boundary_edges([ccw(np.asarray(p, dtype=float)) for p in parts])
        self.segments = np.ascontiguousarray(np.concatenate([obst, walls]))
        self.segments.flags.writeable = False
        self.max_range = float(max_range)
        self.beam_angles = np.asarray(beam_angles, dtype=float)
        self._dirs = np.ascontiguousarray(np.stack([np.cos(self.beam_angles), np.sin(self.beam_angles)]))
        # Work in coordinates centred on the arena to keep |o - A|^2 well conditioned.
        self._centre = (0.5 * (arena[0] + arena[2]), 0.5 * (arena[1] + arena[3]))
        seg = self.segments - np.array(self._centre * 2)
        m = len(seg)
        self._m = m
        ax, ay = seg[:, 0], seg[:, 1]
        ex, ey = seg[:, 2] - ax, seg[:, 3] - ay
        e2 = ex * ex + ey * ey
        self._e2 = e2
        # features f = [c, s, c*ox, c*oy, s*ox, s*oy, ox, oy, ox^2 + oy^2, 1]
        w = np.zeros((10, 8 * m))
        lq = w[:, : 2 * m].reshape(10, m, 2)  # Q_ij = Lq_i . d0_j (sensor-frame cross(e, d))
        lq[0, :, 0], lq[1, :, 0] = -ey, ex
        lq[0, :, 1], lq[1, :, 1] = ex, ey
        lu = w[:, 2 * m : 4 * m].reshape(10, m, 2)  # U_ij = Lu_i . d0_j (cross(d, A - o))
        lu[0, :, 0], lu[1, :, 0], lu[4, :, 0], lu[3, :, 0] = ay, -ax, 1.0, -1.0
        lu[0, :, 1], lu[1, :, 1], lu[2, :, 1], lu[5, :, 1] = -ax, -ay, 1.0, 1.0
        p = w[:, 4 * m : 5 * m]  # P_i = cross(e, A - o): > 0 when o is on the right (front face)
        p[9], p[7], p[6] = ex * ay - ey * ax, -ex, ey
        s = w[:, 5 * m : 6 * m]  # projection parameter of o on the segment
        s[6], s[7], s[9] = ex / e2, ey / e2, -(ax * ex + ay * ey) / e2
        p2 = w[:, 6 * m : 7 * m]  # 2 (o - A) . e
        p2[6], p2[7], p2[9] = 2 * ex, 2 * ey, -2 * (ax * ex + ay * ey)
        q = w[:, 7 * m : 8 * m]  # |o - A|^2
        q[8], q[6], q[7], q[9] = 1.0, -2 * ax, -2 * ay, ax * ax + ay * ay
        lu -= 0.5 * lq  # store Lv = 2 Lu - Lq: then 0 <= U <= Q  <=>  |V| <= Q
        lu *= 2.0
        self._w = w
        self._out = np.empty(8 * m)
        self._make_views()
        self._big = 4.0 * self.max_range * float(np.sqrt(e2.max())) + 1.0
        self._inv_range = 1.0 / self.max_range
        self._cull = m > self._CULL_ABOVE

    def _make_views(self) -> None:
        o, m = self._out, self._m  # persistent views into the product, by block
        self._lines, self._pq = o[: 4 * m].reshape(2 * m, 2), o[4 * m : 5 * m]
        self._s, self._p2, self._q = o[5 * m : 6 * m], o[6 * m : 7 * m], o[7 * m :]

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in ("_lines", "_pq", "_s", "_p2", "_q")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)  # views do not survive pickling: rebuild them on the copy
        self._make_views()

    def scan(self, x: float, y: float, heading: float) -> tuple[np.ndarray, float]:
        """Beam ranges ``(n,)`` in metres (capped at ``max_range``) and the distance (m) to the nearest segment."""
        ox, oy = x - self._centre[0], y - self._centre[1]
        c, s = math.cos(heading), math.sin(heading)
        f = np.array([c, s, c * ox, c * oy, s * ox, s * oy, ox, oy, ox * ox + oy * oy, 1.0])
        np.matmul(f, self._w, out=self._out)
        # nearest-segment distance: |o - A - clip(s) e|^2 = q - s (p2 - s e2)
        sc = np.minimum(np.maximum(self._s, 0.0), 1.0)
        d2 = self._q - sc * (self._p2 - sc * self._e2)
        nearest = math.sqrt(max(float(d2.min()), 0.0))
        pq, lines = self._pq, self._lines.reshape(2, self._m, 2)
        if self._cull:  # only front faces within range can be hit first
            idx = np.flatnonzero((d2 <= self.max_range * self.max_range) & (pq > 0.0))
            if len(idx) == 0:
                return np.full(self._dirs.shape[1], self.max_range), nearest
            lines, pq = lines[:, idx], pq[idx]
        k = len(pq)
        # Scale segment i by 1/P_i (P > 0 in front; back faces get a huge P and so
        # never win): Q'_ij = Q_ij / P_i is the inverse range of a hit, no division
        # by a ray-dependent number anywhere.
        inv_p = 1.0 / np.where(pq > 0.0, pq, self._big)
        qv = (lines * inv_p[None, :, None]).reshape(2 * k, 2) @ self._dirs  # rows: Q' (k), V' (k)
        q = qv[:k]
        hit = np.abs(qv[k:]) <= q  # 0 <= U <= Q: the ray crosses the segment, right to left
        inv_r = np.maximum.reduce(np.multiply(q, hit), axis=0, initial=self._inv_range)
        return np.divide(1.0, inv_r, out=inv_r), nearest
