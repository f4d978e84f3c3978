"""Polygon geometry shared by the environment and the planner.

Convex decomposition of simple polygons (shapely's constrained Delaunay
triangulation merged Hertel-Mehlhorn style), boundary segments, vectorised
point-segment distances and ray casting. Segments are ``(m, 4)`` arrays of
``x1, y1, x2, y2``; points ``(n, 2)``.
"""

from __future__ import annotations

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
