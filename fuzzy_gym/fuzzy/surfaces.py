"""The surfaces of the planner: convex sub-obstacles and walls, evaluated in batches.

The paper treats a concave obstacle as several convex sub-obstacles, each
with its own surface (note after eq. 3). :class:`SurfaceSet` holds every
convex part of every obstacle plus the four arena walls as padded numpy
arrays, so the distance ``r`` to the *inflated* surface (eq. 2) and the
outward normal ``alpha`` (Fig. 1) are computed for many ``(point, surface)``
pairs in one pass. A uniform grid lists, per cell, the surfaces that can
matter there, so a query costs the same with 10 or 1,000 obstacles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numba import njit
from numba.experimental import structref

from fuzzy_gym.fuzzy.primitives import segment_offset, segment_offset_len2
from fuzzy_gym.fuzzy.structs import StructType
from fuzzy_gym.geometry import arena_segments, convex_parts, convex_parts_of

__all__ = ["SurfaceSet", "SurfaceArrays", "CandidateGrid", "grid_pairs", "surface_distance",
           "surface_distance_at", "surface_distances", "surface_beyond"]



@structref.register
class SurfaceArraysType(StructType):
    pass


class SurfaceArrays(structref.StructRefProxy):
    """A :class:`SurfaceSet` as flat arrays for compiled code: surface ``k``'s edges are
    ``edge_start[k]:edge_start[k + 1]`` (its real edges only, no padding). Fields::

        edge_start  (K + 1,) int64
        ax, ay      (E,) edge starts (m)
        ex, ey      (E,) edge vectors
        inv_len2    (E,) 1 / |edge|^2
        is_polygon  (K,) bool; walls are single segments
        centroid_x, centroid_y  (K,)
        extent      (K,) the largest distance from the centroid to the surface's edges (m)
        owner       (K,) int64 obstacle index, -1 for walls
        radius      robot radius added to every surface (m)
    """


structref.define_proxy(SurfaceArrays, SurfaceArraysType,
                       ["edge_start", "ax", "ay", "ex", "ey", "inv_len2", "is_polygon",
                        "centroid_x", "centroid_y", "extent", "owner", "radius"])


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _new_surface_arrays(edge_start, ax, ay, ex, ey, inv_len2, is_polygon, centroid_x, centroid_y,
                        extent, owner, radius):
    return SurfaceArrays(edge_start, ax, ay, ex, ey, inv_len2, is_polygon, centroid_x, centroid_y,
                         extent, owner, radius)


@njit(cache=True, inline="always")
def surface_distance(surf: SurfaceArrays, k: int, x: float, y: float) -> tuple[float, float, float]:
    """Distance ``r`` from ``(x, y)`` to surface ``k`` inflated by the robot radius (eq. 2) and the
    outward unit normal ``alpha`` (Fig. 1): ``(r, alpha_x, alpha_y)``.

    ``r`` is negative inside the inflation and ``-radius`` or less inside a polygon; there
    ``alpha`` points away from the polygon's centroid, so a point that got inside is still
    pushed outward. Among edges at the same distance the first one counts.
    """
    best, bx, by = math.inf, 0.0, 0.0
    inside = surf.is_polygon[k]
    # once, not per edge
    ax, ay, edge_x, edge_y, inv_len2 = surf.ax, surf.ay, surf.ex, surf.ey, surf.inv_len2
    for e in range(surf.edge_start[k], surf.edge_start[k + 1]):
        apx, apy = x - ax[e], y - ay[e]
        ex, ey = edge_x[e], edge_y[e]
        dx, dy = segment_offset(apx, apy, ex, ey, inv_len2[e])  # from the edge's nearest point
        d2 = dx * dx + dy * dy
        if d2 < best:
            best, bx, by = d2, dx, dy
        if ex * apy - ey * apx < 0.0:  # right of a CCW edge: outside
            inside = False
    dist = math.sqrt(best)
    if inside:
        bx, by = x - surf.centroid_x[k], y - surf.centroid_y[k]
    norm = math.sqrt(bx * bx + by * by)
    scale = 1.0 / max(norm, 1e-12) if norm > 1e-12 else 0.0
    r = -surf.radius - dist if inside else dist - surf.radius
    return r, bx * scale, by * scale


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def surface_distance_at(surf: SurfaceArrays, k: int, x: float,
                        y: float) -> tuple[float, float, float]:
    """:func:`surface_distance` as a compiled call of its own, for the callers outside the
    per-candidate loops (numba copies an inlined function into each caller: the fewer copies,
    the sooner the kernels compile)."""
    return surface_distance(surf, k, x, y)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def surface_distances(surf: SurfaceArrays, points: np.ndarray,
                      idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`surface_distance` for every pair ``(points[i], idx[i])``: ``r (P,)``,
    ``alpha (P, 2)``."""
    n = len(idx)
    r = np.empty(n)
    alpha = np.empty((n, 2))
    for i in range(n):
        r[i], alpha[i, 0], alpha[i, 1] = surface_distance(surf, idx[i], points[i, 0], points[i, 1])
    return r, alpha


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _part_centroids(coords: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(centroid, extent)`` of the polygons whose vertices are ``coords``, ``sizes[k]`` each in
    turn: the area centroid as GEOS computes it (the triangles of each edge with the first
    vertex, summed in ring order: shapely's ``centroid``, the same numbers), NaN where the
    area sums to 0 (the caller asks shapely there), and the largest distance from it to a
    vertex."""
    centroid = np.empty((len(sizes), 2))
    extent = np.empty(len(sizes))
    at = 0
    for k in range(len(sizes)):
        n = sizes[k]
        x0, y0 = coords[at, 0], coords[at, 1]
        sx = sy = area = 0.0
        for i in range(n):  # the closed ring's edges, the last back to the first vertex
            j, q = at + i, at + (i + 1) % n
            x1, y1, x2, y2 = coords[j, 0], coords[j, 1], coords[q, 0], coords[q, 1]
            a2 = -1.0 * ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))  # a CCW ring's sign
            sx += a2 * (x0 + x1 + x2)
            sy += a2 * (y0 + y1 + y2)
            area += a2
        cx, cy = (sx / 3.0 / area, sy / 3.0 / area) if area != 0.0 else (np.nan, np.nan)
        far = 0.0
        for j in range(at, at + n):
            dx, dy = coords[j, 0] - cx, coords[j, 1] - cy
            far = max(far, math.sqrt(dx * dx + dy * dy))
        centroid[k, 0], centroid[k, 1], extent[k] = cx, cy, far
        at += n
    return centroid, extent


def _padded_parts(parts: list[np.ndarray], n_edges: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
    """``(seg_a, seg_b, centroid, flat)`` of CCW convex ``parts``: ``(K, n_edges, 2)`` edge
    starts and ends, each part's padded with copies of its first edge, ``(K, 2)`` the
    centroids (shapely's numbers, :func:`_part_centroids`), and ``flat = (coords, ab, n,
    extent)``: the real edges alone, flat (their starts, the parts' vertices in order, and
    their vectors ``b - a``), each part's number of vertices and its extent (the farthest
    vertex from the centroid)."""
    if not parts:
        return (np.zeros((0, n_edges, 2)), np.zeros((0, n_edges, 2)), np.zeros((0, 2)),
                (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0)))
    # edge e of part k starts at its vertex e and ends at its vertex e + 1 (the last at vertex
    # 0); the padding repeats edge 0 (vertex 0 to vertex 1 % n): one gather for all parts
    coords = np.concatenate(parts).astype(float, copy=False)
    sizes = np.array([len(p) for p in parts])
    first = (np.cumsum(sizes) - sizes)[:, None]
    e, n = np.arange(n_edges)[None, :], sizes[:, None]
    real = e < n
    at_b = first + (e + 1) % n
    seg_a = coords[np.where(real, first + e, first)]
    seg_b = coords[np.where(real, at_b, first + 1 % n)]
    centroid, extent = _part_centroids(np.ascontiguousarray(coords), sizes)
    flat = np.isnan(centroid[:, 0])
    if flat.any():  # an area that sums to 0: shapely's centroid of the ring
        rings = shapely.linearrings(coords, indices=np.repeat(np.arange(len(parts)), sizes))
        centroid[flat] = shapely.get_coordinates(shapely.centroid(shapely.polygons(rings[flat])))
        off = coords - np.repeat(centroid, sizes, axis=0)
        off *= off
        extent = np.maximum.reduceat(np.sqrt(off[:, 0] + off[:, 1]), first[:, 0])
    # the real edges' ends: vertex by vertex, as the padded rows list them first
    return seg_a, seg_b, centroid, (coords, coords[at_b[real]] - coords, sizes, extent)


@dataclass
class SurfaceSet:
    """Convex parts and walls. Surface ``k`` belongs to obstacle ``owner[k]`` (-1 for walls)."""

    seg_a: np.ndarray  # (K, E, 2) edge starts, padded with copies of edge 0
    seg_b: np.ndarray  # (K, E, 2) edge ends
    is_polygon: np.ndarray  # (K,) bool; walls are single segments
    centroid: np.ndarray  # (K, 2)
    owner: np.ndarray  # (K,) int
    radius: float  # robot radius added to every surface

    @classmethod
    def build(cls, obstacles, arena, radius: float, parts: list | None = None) -> SurfaceSet:
        """The surfaces of ``obstacles`` in ``arena``; ``parts``: per obstacle, its convex parts
        (:func:`~fuzzy_gym.geometry.convex_parts_of` of ``obstacles``) where already known.
        The flat arrays (:meth:`__post_init__`'s) come from the parts as they are, not from
        the padded rows: the same numbers."""
        polys: list[np.ndarray] = []
        owner: list[int] = []
        for i, pieces in enumerate(convex_parts_of(obstacles) if parts is None else parts):
            polys += pieces
            owner += [i] * len(pieces)
        walls = arena_segments(arena)
        n_edges = max([len(p) for p in polys] + [1])
        poly_a, poly_b, poly_centroid, (coords, ab, sizes, part_extent) = _padded_parts(
            polys, n_edges)
        out = cls.__new__(cls)
        out.seg_a = np.concatenate([poly_a, walls[:, None, :2].repeat(n_edges, axis=1)])
        out.seg_b = np.concatenate([poly_b, walls[:, None, 2:].repeat(n_edges, axis=1)])
        out.centroid = np.concatenate([poly_centroid, 0.5 * (walls[:, :2] + walls[:, 2:])])
        out.is_polygon = np.zeros(len(polys) + len(walls), bool)
        out.is_polygon[: len(polys)] = True
        # the owners as np.r_ made them: float where there are no parts
        out.owner = np.concatenate([np.array(owner, dtype=np.int64) if owner else np.zeros(0),
                                    np.full(len(walls), -1)])
        out.radius = radius
        # the farthest vertex from each centroid (a part's vertices, a wall's two ends)
        wall_c = out.centroid[len(polys):]
        off = np.concatenate([walls[:, :2] - wall_c, walls[:, 2:] - wall_c])
        off *= off
        dist = np.sqrt(off[:, 0] + off[:, 1])
        extent = np.concatenate([part_extent, np.maximum(dist[: len(walls)],
                                                         dist[len(walls):])])
        out._pack(np.concatenate([sizes, np.ones(len(walls), np.int64)]),
                  np.concatenate([coords, walls[:, :2]]),
                  np.concatenate([ab, walls[:, 2:] - walls[:, :2]]), extent)
        return out

    def __post_init__(self) -> None:
        # the real edges of each surface (the padding repeats edge 0), flat, with the
        # per-edge constants of the distance computation
        K, E = self.seg_a.shape[:2]
        same = (self.seg_a == self.seg_a[:, :1]) & (self.seg_b == self.seg_b[:, :1])
        repeat = same[:, :, 0] & same[:, :, 1]
        repeat[:, 0] = False
        n_edges = repeat.argmax(axis=1)  # the first repeat; 0 where there is none
        n_edges[n_edges == 0] = E
        real = np.arange(E)[None, :] < n_edges[:, None]
        a = self.seg_a[real]
        self._pack(n_edges, a, self.seg_b[real] - a,
                   np.linalg.norm(np.concatenate([self.seg_a, self.seg_b], axis=1)
                                  - self.centroid[:, None], axis=2).max(axis=1))

    def _pack(self, n_edges: np.ndarray, a: np.ndarray, ab: np.ndarray,
              extent: np.ndarray) -> None:
        """:class:`SurfaceArrays` of the surfaces' ``n_edges`` real edges: their starts ``a``
        and vectors ``ab`` (flat, surface by surface) and each surface's ``extent``."""
        edge_start = np.zeros(len(n_edges) + 1, np.int64)
        np.cumsum(n_edges, out=edge_start[1:])
        self._flat = (n_edges, a, ab, extent)  # for extend: the arrays of one more obstacle
        self.arrays = _new_surface_arrays(
            edge_start, a[:, 0].copy(), a[:, 1].copy(), ab[:, 0].copy(), ab[:, 1].copy(),
            1.0 / np.maximum(ab[:, 0] ** 2 + ab[:, 1] ** 2, 1e-300),
            np.ascontiguousarray(self.is_polygon, dtype=np.bool_),
            self.centroid[:, 0].copy(), self.centroid[:, 1].copy(), extent,
            np.asarray(self.owner, dtype=np.int64), float(self.radius),
        )

    def __getstate__(self) -> dict:
        # the compiled arrays are a numba reference: rebuilt from the padded arrays
        return {k: v for k, v in self.__dict__.items() if k not in ("arrays", "_flat")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__post_init__()

    def extend(self, vertices, owner: int, parts: list | None = None) -> SurfaceSet:
        """A new set with the convex parts of one more obstacle (walls stay last); ``parts``:
        those parts (:func:`~fuzzy_gym.geometry.convex_parts` of ``vertices``) where known."""
        parts = convex_parts(vertices) if parts is None else parts
        n_poly = int(self.is_polygon.sum())
        n_edges = max(self.seg_a.shape[1], *(len(p) for p in parts))

        def pad(arr: np.ndarray) -> np.ndarray:
            out = np.repeat(arr[:, :1], n_edges, axis=1)
            out[:, : arr.shape[1]] = arr
            return out

        old_a, old_b = pad(self.seg_a), pad(self.seg_b)
        new_a, new_b, cents, (coords, ab, sizes, extent) = _padded_parts(parts, n_edges)
        order = lambda old, new: np.concatenate([old[:n_poly], new, old[n_poly:]])  # noqa: E731
        out = SurfaceSet.__new__(SurfaceSet)
        out.seg_a, out.seg_b = order(old_a, new_a), order(old_b, new_b)
        out.is_polygon = order(self.is_polygon, np.ones(len(parts), bool))
        out.centroid = order(self.centroid, cents)
        out.owner = order(np.asarray(self.owner), np.full(len(parts), owner))
        out.radius = self.radius
        # the flat arrays (every set is packed: built, constructed or unpickled): the new
        # parts' real edges before the walls' (the numbers __post_init__ reads from the rows)
        n_old, a_old, ab_old, extent_old = self._flat
        at = int(n_old[:n_poly].sum())
        out._pack(order(n_old, sizes), np.concatenate([a_old[:at], coords, a_old[at:]]),
                  np.concatenate([ab_old[:at], ab, ab_old[at:]]), order(extent_old, extent))
        return out

    def __len__(self) -> int:
        return len(self.owner)

    def geometries(self) -> np.ndarray:
        """Each surface as a shapely geometry (polygon or wall segment): a polygon's ring is its
        padded edge starts (closed), a wall the segment of its first edge; made in one shapely
        call for each kind."""
        out = np.empty(len(self), dtype=object)
        poly = np.asarray(self.is_polygon, dtype=bool)
        if poly.any():
            out[poly] = shapely.polygons(self.seg_a[poly])
        if (~poly).any():
            out[~poly] = shapely.linestrings(np.stack([self.seg_a[~poly, 0],
                                                       self.seg_b[~poly, 0]], axis=1))
        return out

    def evaluate(self, points: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the inflated surface and outward normal for pairs ``(points[i], idx[i])``.

        Returns ``r (P,)`` (``dist - radius``; negative inside the inflation,
        ``-radius`` or less inside the polygon) and ``alpha (P, 2)``: the unit
        vector from the nearest boundary point to the point; inside a polygon,
        the unit vector from its centroid (so a point that got inside is still
        pushed outward).
        """
        p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        return surface_distances(self.arrays, p, np.ascontiguousarray(idx, dtype=np.int64))


def point_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p (P, 2)`` to the nearest of their segments ``a, b (P, E, 2)``."""
    ax, ay = a[..., 0], a[..., 1]
    ex, ey = b[..., 0] - ax, b[..., 1] - ay
    apx, apy = p[:, 0:1] - ax, p[:, 1:2] - ay
    t = np.minimum(np.maximum((apx * ex + apy * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0),
                   1.0)
    dx, dy = apx - t * ex, apy - t * ey
    return np.sqrt((dx * dx + dy * dy).min(axis=1))


@njit(cache=True, inline="always")
def _item_edges(a: np.ndarray, b: np.ndarray, g: int, n_edges: int, edge: np.ndarray) -> None:
    """Into ``edge[:n_edges]``, per segment ``a[g, e] -> b[g, e]`` of item ``g``: its start
    and end, ``b - a`` and ``max(|b - a|^2, 1e-300)`` (computed once per item, not per cell)."""
    for e in range(n_edges):
        ex, ey = b[g, e, 0] - a[g, e, 0], b[g, e, 1] - a[g, e, 1]
        edge[e, 0], edge[e, 1] = a[g, e, 0], a[g, e, 1]
        edge[e, 2], edge[e, 3] = b[g, e, 0], b[g, e, 1]
        edge[e, 4], edge[e, 5], edge[e, 6] = ex, ey, max(ex * ex + ey * ey, 1e-300)


@njit(cache=True, inline="always")
def _distance_to_item(x: float, y: float, edge: np.ndarray, n_edges: int) -> float:
    """Distance from ``(x, y)`` to the nearest of an item's segments ``edge[:n_edges]``
    (:func:`_item_edges`; as :func:`point_segments`)."""
    best = math.inf
    for e in range(n_edges):
        apx, apy = x - edge[e, 0], y - edge[e, 1]
        dx, dy = segment_offset_len2(apx, apy, edge[e, 4], edge[e, 5], edge[e, 6])
        best = min(best, dx * dx + dy * dy)
    return math.sqrt(best)


@njit(cache=True, inline="always")
def cell_near_item(cx: float, cy: float, half: float, edge: np.ndarray, n_edges: int,
                   closed: bool, reach: float) -> bool:
    """Whether the cell of centre ``(cx, cy)`` and half side ``half`` lies within ``reach`` of
    the item of segments ``edge[:n_edges]`` (:func:`_item_edges`; the item's other segments
    repeat the first)."""
    d = _distance_to_item(cx, cy, edge, n_edges)
    h = (2.0 * half) * math.sqrt(0.5)  # the half diagonal
    if d <= reach - h:
        return True
    if closed:  # a centre inside the polygon: at distance 0, within every test below
        inside = True
        for e in range(n_edges):
            if not edge[e, 4] * (cy - edge[e, 1]) - edge[e, 5] * (cx - edge[e, 0]) >= 0.0:
                inside = False
                break
        if inside:
            return True
    if d > reach + h:
        return False
    if d <= h:  # the cell might overlap the item, where the vertex-edge formula does not hold
        return True
    # disjoint: the distance is attained at a vertex of one and an edge of the other, and it is
    # below the centre's by at least ``half``: a centre within reach is the cell within reach
    if d <= reach:
        return True
    for e in range(n_edges):  # item vertices to the cell box
        for vx, vy in ((edge[e, 0], edge[e, 1]), (edge[e, 2], edge[e, 3])):
            gx, gy = max(abs(vx - cx) - half, 0.0), max(abs(vy - cy) - half, 0.0)
            if math.sqrt(gx * gx + gy * gy) <= reach:
                return True
    for sx, sy in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):  # cell corners to the item
        if _distance_to_item(cx + half * sx, cy + half * sy, edge, n_edges) <= reach:
            return True
    return False


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def grid_pairs(shape, origin, cell: float, seg_a: np.ndarray, seg_b: np.ndarray, closed: np.ndarray,
               reach: float) -> tuple[np.ndarray, np.ndarray]:
    """``(cell_index, item_index)`` of every grid cell within ``reach`` of an item.

    Item ``g`` is the segments ``seg_a[g], seg_b[g] (E, 2)`` (padded with repeats); a
    ``closed`` item is a convex polygon (counter-clockwise), the others are polylines.
    Cells are indexed ``ix * ny + iy``; pairs come by item, then cell. The cells are those
    overlapping each item's bounding box grown by ``reach``; a cell whose centre lies within
    ``reach - h`` of the item (``h`` the half diagonal) is in, one beyond ``reach + h`` is
    out, and in between the exact distance between the cell and the item decides. A cell whose
    centre lies within ``reach - h`` of the item's first vertex, by more than the rounding of
    either distance, is in without the item's distance (it is at most that vertex's).
    """
    nx_, ny_ = shape
    ox, oy = origin[0], origin[1]
    n = 0
    box = np.empty((len(seg_a), 4), np.int64)
    for g in range(len(seg_a)):
        lo_x, lo_y, hi_x, hi_y = math.inf, math.inf, -math.inf, -math.inf
        for e in range(seg_a.shape[1]):  # the item's bounding box
            lo_x = min(lo_x, seg_a[g, e, 0], seg_b[g, e, 0])
            lo_y = min(lo_y, seg_a[g, e, 1], seg_b[g, e, 1])
            hi_x = max(hi_x, seg_a[g, e, 0], seg_b[g, e, 0])
            hi_y = max(hi_y, seg_a[g, e, 1], seg_b[g, e, 1])
        lo_x, lo_y, hi_x, hi_y = lo_x - reach, lo_y - reach, hi_x + reach, hi_y + reach
        box[g, 0] = min(max(int(math.floor((lo_x - ox) / cell)), 0), nx_ - 1)
        box[g, 1] = min(max(int(math.floor((hi_x - ox) / cell)), 0), nx_ - 1)
        box[g, 2] = min(max(int(math.floor((lo_y - oy) / cell)), 0), ny_ - 1)
        box[g, 3] = min(max(int(math.floor((hi_y - oy) / cell)), 0), ny_ - 1)
        n += (box[g, 1] - box[g, 0] + 1) * (box[g, 3] - box[g, 2] + 1)
    cells = np.empty(n, np.int64)
    items = np.empty(n, np.int64)
    edge = np.empty((seg_a.shape[1], 7))
    half = 0.5 * cell
    # the margin: far above the rounding of a distance at the grid's coordinates
    sure = reach - (2.0 * half) * math.sqrt(0.5) - 1e-7 * (
        1.0 + reach + abs(ox) + abs(oy) + (nx_ + ny_) * cell)
    sure2 = sure * sure if sure > 0.0 else -1.0
    k = 0
    for g in range(len(seg_a)):
        # the padding: the trailing copies of the first segment (the same distances)
        n_edges = seg_a.shape[1]
        while n_edges > 1 and (seg_a[g, n_edges - 1, 0] == seg_a[g, 0, 0]
                               and seg_a[g, n_edges - 1, 1] == seg_a[g, 0, 1]
                               and seg_b[g, n_edges - 1, 0] == seg_b[g, 0, 0]
                               and seg_b[g, n_edges - 1, 1] == seg_b[g, 0, 1]):
            n_edges -= 1
        _item_edges(seg_a, seg_b, g, n_edges, edge)
        vx, vy = edge[0, 0], edge[0, 1]
        for ix in range(box[g, 0], box[g, 1] + 1):
            cx = ox + (ix + 0.5) * cell
            for iy in range(box[g, 2], box[g, 3] + 1):
                cy = oy + (iy + 0.5) * cell
                if ((cx - vx) * (cx - vx) + (cy - vy) * (cy - vy) <= sure2
                        or cell_near_item(cx, cy, half, edge, n_edges, closed[g], reach)):
                    cells[k], items[k] = ix * ny_ + iy, g
                    k += 1
    return cells[:k], items[:k]


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _cell_table(cells: np.ndarray, items: np.ndarray,
                n_cells: int) -> tuple[np.ndarray, np.ndarray]:
    """``(table, counts)``: per cell of ``n_cells``, the items of the ``(cells[i], items[i])``
    pairs (by item, then cell, as :func:`grid_pairs` gives them), ascending, padded with -1 to
    the longest list (at least 1), and how many: a counting sort by cell, in one pass."""
    counts = np.zeros(n_cells, np.int64)
    for q in range(len(cells)):
        counts[cells[q]] += 1
    width = 1
    for c in range(n_cells):
        width = max(width, counts[c])
    table = np.full((n_cells, width), -1, np.int64)
    fill = np.zeros(n_cells, np.int64)
    for q in range(len(cells)):
        c = cells[q]
        table[c, fill[c]] = items[q]
        fill[c] += 1
    return table, counts


# surface_beyond's slack (m): far above a distance's float noise, far below the spacing
_BEYOND_SLACK = 1e-6


@njit(cache=True, inline="always")
def surface_beyond(surf: SurfaceArrays, k: int, x: float, y: float, r: float) -> bool:
    """Whether surface ``k``'s ``r`` at ``(x, y)`` (eq. 2) is surely above ``r`` (by more than
    float noise and a rounding to 1e-9 m): the distance to a convex part (a wall) is at least
    the distance to its centroid less its ``extent``, the farthest of its points from there."""
    dx, dy = x - surf.centroid_x[k], y - surf.centroid_y[k]
    return math.sqrt(dx * dx + dy * dy) - surf.extent[k] - surf.radius - _BEYOND_SLACK > r


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def nearest_listed(surf: SurfaceArrays, table: np.ndarray, counts: np.ndarray, x0: float,
                   y0: float, cell: float, nx: int, ny: int,
                   points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(index, r, key)`` per point: among the surfaces its grid cell lists (``table``,
    ``counts`` as in :class:`CandidateGrid`), the nearest one (eq. 2's ``r`` rounded to 1e-9 m,
    as ``np.round(r, 9)``, then the lowest index: a vertex shared by two parts), its ``r`` and
    that rounded ``r`` (inf, index -1, where the cell lists none)."""
    n = len(points)
    index = np.full(n, -1, np.int64)
    r_out = np.full(n, np.inf)
    key_out = np.full(n, np.inf)
    for i in range(n):
        x, y = points[i, 0], points[i, 1]
        ix = min(max(int(np.floor((x - x0) / cell)), 0), nx - 1)
        iy = min(max(int(np.floor((y - y0) / cell)), 0), ny - 1)
        c = ix * ny + iy
        # ranked by the rounded r times 1e9, an integer (distinct ones stay distinct and in
        # order divided by 1e9 at any r below 1e6 m): one division a point, not a pair
        best, low, at = -1, np.inf, np.inf
        for m in range(counts[c]):
            k = table[c, m]
            r = surface_distance(surf, k, x, y)[0]
            key = np.rint(r * 1e9)
            if key < low or (key == low and k < best):
                best, low, at = k, key, r
        index[i], r_out[i], key_out[i] = best, at, low / 1e9
    return index, r_out, key_out


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def nearest_of_all(surf: SurfaceArrays, points: np.ndarray,
                   tie: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(index, r, sure)`` per point: the nearest of all the surfaces (eq. 2's ``r``), its
    ``r``, and whether it is the only one within ``tie`` of the nearest distance and the point
    lies more than ``tie`` outside every polygon (where it is not, ``index`` is the lowest of
    the nearest found: a caller that must break exact ties as another method does asks that
    method there)."""
    n = len(points)
    K = len(surf.owner)
    index = np.full(n, -1, np.int64)
    r_out = np.full(n, np.inf)
    sure = np.zeros(n, np.bool_)
    for i in range(n):
        x, y = points[i, 0], points[i, 1]
        for k in range(K):
            if surface_beyond(surf, k, x, y, r_out[i]):
                continue
            r = surface_distance(surf, k, x, y)[0]
            if r < r_out[i]:
                index[i], r_out[i] = k, r
        if r_out[i] + surf.radius <= tie:  # inside or on a polygon, or touching a wall
            continue
        near = 0
        for k in range(K):
            if (not surface_beyond(surf, k, x, y, r_out[i] + tie)
                    and surface_distance(surf, k, x, y)[0] <= r_out[i] + tie):
                near += 1
        sure[i] = near == 1
    return index, r_out, sure


_LAST = np.iinfo(np.int64).max  # a padding entry while a row of the table is sorted


class CandidateGrid:
    """Per grid cell, the indices of items within ``reach`` of the cell (padded with -1).

    Items are padded segment arrays as in :func:`grid_pairs` (a :class:`SurfaceSet`'s
    convex parts and walls, via :meth:`for_surfaces`).
    """

    def __init__(self, seg_a: np.ndarray, seg_b: np.ndarray, closed: np.ndarray, bounds,
                 reach: float, cell: float):
        xmin, ymin, xmax, ymax = bounds
        self.origin = np.array([xmin, ymin], dtype=float)
        self.cell = float(cell)
        self.reach = float(reach)
        self.bounds = tuple(float(v) for v in bounds)
        self.shape = (max(1, int(np.ceil((xmax - xmin) / cell))),
                      max(1, int(np.ceil((ymax - ymin) / cell))))
        self._fill(*self._pairs(seg_a, seg_b, closed))

    def _pairs(self, seg_a: np.ndarray, seg_b: np.ndarray,
               closed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`grid_pairs` of the items on this grid (none without items)."""
        if not len(seg_a):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return grid_pairs(self.shape, self.origin, self.cell, np.ascontiguousarray(seg_a, float),
                          np.ascontiguousarray(seg_b, float), np.ascontiguousarray(closed, bool),
                          self.reach)

    def extended(self, seg_a: np.ndarray, seg_b: np.ndarray, closed: np.ndarray, first: int,
                 added: int) -> CandidateGrid:
        """This grid after ``added`` items were inserted at index ``first`` of the items (those
        from ``first`` on numbered ``added`` higher; ``seg_a, seg_b, closed`` are all the items
        now): only the new items' cells are computed, and only the rows of the cells they are
        listed in are sorted again; the same grid as one built anew (an item's cells depend on
        its own segments only). ``grown`` says which: ``(first, added, touched cells)``."""
        out = object.__new__(CandidateGrid)
        out.origin, out.cell, out.reach, out.bounds, out.shape = (
            self.origin, self.cell, self.reach, self.bounds, self.shape)
        sl = slice(first, first + added)
        cells, items = out._pairs(seg_a[sl], seg_b[sl], closed[sl])
        new_counts = np.bincount(cells, minlength=len(self.counts))
        counts = self.counts + new_counts
        old = self.table
        width = max(int(counts.max(initial=0)), 1)
        renumbered = np.where(old >= first, old + added, old)  # -1 stays -1
        if width == old.shape[1]:
            table = renumbered
        else:
            table = np.full((len(counts), width), -1, dtype=np.int64)
            table[:, : old.shape[1]] = renumbered
        touched = np.flatnonzero(new_counts)
        if len(cells):
            # the new items after each touched cell's old ones (pairs come by item, then cell:
            # a stable sort by cell keeps them by item), then each touched row sorted again
            order = np.argsort(cells, kind="stable")
            cell_sorted = cells[order]
            starts = np.cumsum(new_counts) - new_counts
            col = self.counts[cell_sorted] + np.arange(len(cell_sorted)) - starts[cell_sorted]
            table[cell_sorted, col] = items[order] + first
            rows = table[touched]
            rows[rows < 0] = _LAST  # the padding sorts last
            rows.sort(axis=1)
            rows[rows == _LAST] = -1
            table[touched] = rows
        out.table, out.counts = table, counts
        # what tables.candidate_lists reuses: the new items and the cells that list them
        out.grown = (first, added, touched)
        return out

    def _fill(self, cell_idx: np.ndarray, geom_idx: np.ndarray) -> None:
        """The table of the ``(cell, item)`` pairs as :func:`grid_pairs` gives them (by item,
        then cell): :func:`_cell_table`."""
        nx, ny = self.shape
        self.table, self.counts = _cell_table(cell_idx, geom_idx, nx * ny)

    def nearest(self, surfaces: SurfaceSet, points: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`nearest_listed` at ``(n, 2)`` points for the grid of ``surfaces``."""
        return nearest_listed(surfaces.arrays, self.table, self.counts, float(self.origin[0]),
                              float(self.origin[1]), self.cell, int(self.shape[0]),
                              int(self.shape[1]), np.ascontiguousarray(points, dtype=float))

    @classmethod
    def for_surfaces(cls, surfaces: SurfaceSet, bounds, reach: float, cell: float,
                     previous: CandidateGrid | None = None,
                     added: tuple[int, int] | None = None) -> CandidateGrid:
        """The grid of ``surfaces``; with ``previous`` (the grid before the surfaces ``added
        = (first, count)`` were inserted) and the same bounds, reach and cell, that grid
        extended (:meth:`extended`)."""
        if (previous is not None and added is not None and previous.reach == float(reach)
                and previous.cell == float(cell)
                and previous.bounds == tuple(float(v) for v in bounds)):
            return previous.extended(surfaces.seg_a, surfaces.seg_b, surfaces.is_polygon, *added)
        return cls(surfaces.seg_a, surfaces.seg_b, surfaces.is_polygon, bounds, reach, cell)

    def candidates(self, points: np.ndarray) -> np.ndarray:
        """``(n, width)`` candidate indices for each point (-1 = none); ``width`` is the longest
        list among the points' cells, so a query does not pay for the most crowded cell of the
        map."""
        ij = np.floor((points - self.origin) / self.cell).astype(np.int64)
        i = np.minimum(np.maximum(ij[:, 0], 0), self.shape[0] - 1)
        j = np.minimum(np.maximum(ij[:, 1], 0), self.shape[1] - 1)
        cells = i * self.shape[1] + j
        width = max(int(self.counts[cells].max(initial=0)), 1)
        return self.table[cells, :width]
