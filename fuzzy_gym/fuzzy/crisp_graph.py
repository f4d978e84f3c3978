"""The crisp graph of the paper (Section 3: equation 11), directed towards the goal.

Crisp edges (eq. 11) are the loci where two generalized surfaces are equal
and above all others. With one obstacle width for every obstacle these are
the generalized Voronoi diagram (medial axis) of the free space: the points
equidistant from two inflated sub-obstacles (or walls) and nearer to them
than to any other. :func:`build_crisp_graph` computes it from a Voronoi
diagram of densely sampled boundaries (the dual of the Delaunay triangulation GEOS builds,
compiled once it is in numba's cache: :mod:`fuzzy_gym.fuzzy.delaunay`), keeps the ridges that
are real passages, turns them into a graph weighted by length and a clearance
penalty (arrays, :class:`RidgeGraph`; the networkx graph on demand), and directs
every ridge along its shortest path to the goal (a compiled Dijkstra from the goal,
:mod:`fuzzy_gym.fuzzy.shortest_paths`, with networkx's tie-breaking), so the fuzzy edges (eq. 12,
:mod:`fuzzy_gym.fuzzy.fuzzy_graph`) inherit directions that lead to the goal
from any free point ("Sub-optimal path on fuzzy graph"). Rule III finds the
edges near a point through :class:`~fuzzy_gym.fuzzy.branch_index.BranchIndex`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numba import njit

from fuzzy_gym import compile_ahead
from fuzzy_gym.fuzzy.delaunay import delaunay_triangles
from fuzzy_gym.fuzzy.shortest_paths import csr_rows, dijkstra
from fuzzy_gym.fuzzy.surfaces import (
    CandidateGrid,
    SurfaceSet,
    nearest_of_all,
    surface_beyond,
    surface_distance_at,
)

if TYPE_CHECKING:  # imported where the graph is asked for: import fuzzy_gym needs no networkx
    import networkx as nx

__all__ = [
    "CrispGraph",
    "build_crisp_graph",
    "unique_points",
    "sample_boundaries",
    "voronoi_edges",
    "NearestSurface",
    "RidgeGraph",
    "GOAL_NODE",
]

# NearestSurface: points beyond the grid's reach are ranked against every surface when they
# make at most this many (point, surface) pairs, and two surfaces within _TIE metres of each
# other are a tie that shapely breaks (its distances and ours differ by float noise only)
_ALL_PAIRS = 2_000_000
_TIE = 1e-9
# NearestSurface's near grid: its reach as a fraction of the grid's, and the margin (m) below it
# within which the near grid's nearest is taken (far above the 1e-9 m rounding of its ranking)
_NEAR_FRACTION = 0.45
_NEAR_MARGIN = 1e-6
# ... made where the grid lists more surfaces than this a cell on average (fewer: it saves less
# than it costs)
_NEAR_CROWD = 3.0
# the local update's zone tests: a compiled distance this far (m) from the bound is on the side of
# it that shapely's is (the two differ by float noise, some 1e-14 m on a map's scale)
_SURE = 1e-9
GOAL_NODE = -2  # the goal as a node's next node (``RidgeGraph.cost_to_go``)



@dataclass
class CrispGraph:
    """Directed crisp graph: ridge pieces grouped into branches with a left and a right surface.

    Moving along a branch towards the goal, surface ``left[b]`` lies on the
    left (the ``i`` of eq. 15) and ``right[b]`` on the right.
    """

    ridge_graph: RidgeGraph  # undirected ridge graph: node i at ``nodes[i]``, then the goal
    cost_to_go: np.ndarray  # (N,) Dijkstra cost from node i to the goal (inf: none)
    pieces: np.ndarray  # (P, 4) directed pieces x0, y0, x1, y1 (towards the goal)
    piece_left: np.ndarray  # (P,)
    piece_right: np.ndarray  # (P,)
    piece_branch: np.ndarray  # (P,)
    # (B,) shapely MultiLineStrings (:attr:`branch_geoms`; None: made when first asked for)
    geoms: np.ndarray | None
    left: np.ndarray  # (B,)
    right: np.ndarray  # (B,)
    max_clearance: float
    stats: dict = field(default_factory=dict)
    # kept for :func:`build_crisp_graph`'s local update: boundary samples, Voronoi edges and
    # the passage tests of each edge
    samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    voronoi: tuple[np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.zeros((0, 2)), np.zeros((0, 2))))
    edge_tests: _EdgeTests | None = None
    n_surfaces: int = 0  # the surfaces the graph was built with (the tests' numbering)
    # (P, 2): the cost to the goal at each directed piece's start and end (the Dijkstra cost of
    # its end node, plus the piece's own cost at the start); the guide of the field reads it
    piece_cost_to_go: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) node points
    # the nearest-surface grids the graph was built with (extended by a local update)
    nearest_grid: CandidateGrid | None = None
    near_grid: CandidateGrid | None = None
    # (pieces, rounded, ids): the pieces' starts, then their ends, rounded to 1e-7 m, and each
    # one's first equal among them, for the ``pieces`` array it was made of (rounded_ends)
    _rounded: tuple | None = field(default=None, repr=False, compare=False)

    def rounded_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """``(rounded, ids)``: the pieces' starts, then their ends, ``(2 P, 2)`` rounded to 1e-7 m,
        and ``(2 P,)`` each one's first equal among them
        (:func:`first_equal`), made once (the build makes them for its branches)."""
        if self._rounded is None or self._rounded[0] is not self.pieces:
            P = np.ascontiguousarray(self.pieces, dtype=float)
            rounded = np.round(np.concatenate([P[:, :2], P[:, 2:]]), 7)
            self._rounded = (self.pieces, rounded, first_equal(rounded))
        return self._rounded[1], self._rounded[2]

    @property
    def branch_geoms(self) -> np.ndarray:
        """``(B,)``: each branch's directed pieces as a shapely MultiLineString, in their order."""
        if self.geoms is None:
            self.geoms = _branch_lines(self.pieces, self.piece_branch, len(self.left))
        return self.geoms

    @property
    def graph(self) -> nx.Graph:
        """The ridge graph as a networkx graph: node ``i`` at ``nodes[i]``, node ``"goal"`` the
        goal; edge data ``cost`` and ``piece`` (the ridge; -1 for the goal's edges)."""
        return self.ridge_graph.graph


def unique_points(xy: np.ndarray, decimals: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(points, ids)``: the distinct rows of ``(n, 2)`` ``xy`` (rounded to ``decimals`` first
    where given) in lexicographic order, and each row's index among them: what
    ``np.unique(xy, axis=0, return_inverse=True)`` returns, sorted as one complex key (a
    1-D sort, several times faster), or for rounded rows as one integer key
    (:func:`_unique_rounded`)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if decimals is not None:
        xy = np.round(xy, decimals)
        found = _unique_rounded(xy, decimals)
        if found is not None:
            return found
    key = np.empty(len(xy), dtype=complex)
    key.real, key.imag = xy[:, 0], xy[:, 1]
    uniq, ids = np.unique(key, return_inverse=True)
    return uniq.view(float).reshape(-1, 2), ids.ravel()


def _unique_rounded(xy: np.ndarray, decimals: int) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`unique_points` of rows rounded to ``decimals``, or ``None`` where this way does not
    apply (no rows, a zero, a key beyond 62 bits, a NaN). A rounded coordinate is ``m / 10**d``
    for the integer ``m = rint(v * 10**d)`` (exactly, below 2**50), and distinct ``m`` are
    distinct values in the same order: the distinct rows (found by their bits,
    :func:`first_equal`) sort as one integer key ``(mx, my)``. A zero is left to the complex
    sort (``-0.0`` and ``0.0`` are one value there, whichever it keeps)."""
    mx, my = np.rint(xy[:, 0] * 10.0 ** decimals), np.rint(xy[:, 1] * 10.0 ** decimals)
    if not len(xy):
        return None
    lo_x, hi_x, lo_y, hi_y = mx.min(), mx.max(), my.min(), my.max()
    span = hi_y - lo_y + 1
    if (not (max(-lo_x, hi_x, -lo_y, hi_y) < 2.0 ** 50 and (hi_x - lo_x + 1) * span < 2.0 ** 62)
            or not np.all(xy)):
        return None
    first = first_equal(xy)
    rep = np.flatnonzero(first == np.arange(len(xy)))
    key = (mx[rep] - lo_x).astype(np.int64) * int(span) + (my[rep] - lo_y).astype(np.int64)
    perm = np.argsort(key)  # distinct keys: any sort
    rank = np.empty(len(xy), np.int64)  # each distinct row's place, at its first row
    rank[rep[perm]] = np.arange(len(rep))
    return _rows(xy, rep[perm]), rank[first]


def _rows(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``x[idx]`` for integer ``idx`` along the first axis: ``np.take``, several times faster
    than numpy's fancy indexing of rows (a new C-ordered array either way)."""
    return np.take(x, idx, axis=0)


def sample_boundaries(obstacles, arena, spacing: float, walls: bool = True) -> np.ndarray:
    """Points every ``spacing`` metres along the obstacles' boundaries (and the arena's walls),
    deduplicated: the generators of the Voronoi diagram behind the crisp graph."""
    xmin, ymin, xmax, ymax = arena
    geoms = [shapely.box(xmin, ymin, xmax, ymax).exterior] if walls else []
    rings = [np.asarray(v, dtype=float).reshape(-1, 2) for v in obstacles]
    if rings:  # the obstacles' rings in one call (closed as a polygon's exterior)
        geoms += list(shapely.linearrings(np.concatenate(rings), indices=np.repeat(
            np.arange(len(rings)), [len(r) for r in rings])))
    dense = shapely.segmentize(np.array(geoms, dtype=object), spacing)
    return _distinct_rows(np.round(shapely.get_coordinates(dense), 9))


def _distinct_rows(xy: np.ndarray) -> np.ndarray:
    """``unique_points(xy)[0]`` for ``(n, 2)`` float ``xy``: where every value is finite and none
    is ``-0.0``, equal rows are equal bits, so a sort of the complex keys' values (no indices)
    gives the same rows; else :func:`unique_points` itself."""
    if len(xy) < 2 or not np.isfinite(xy).all() or np.signbit(xy[xy == 0.0]).any():
        return unique_points(xy)[0]
    key = np.empty(len(xy), dtype=complex)
    key.real, key.imag = xy[:, 0], xy[:, 1]
    key.sort()
    keep = np.empty(len(key), bool)
    keep[0] = True
    np.not_equal(key[1:], key[:-1], out=keep[1:])
    return key[keep].view(float).reshape(-1, 2)


def voronoi_edges(samples: np.ndarray, arena) -> tuple[np.ndarray, np.ndarray]:
    """Edges ``(a, b)`` of the Voronoi diagram of ``samples`` with both ends inside the arena
    (the others are far from the samples: inside obstacles or outside).

    Computed as the dual of the Delaunay triangulation GEOS builds its Voronoi diagram on:
    every Delaunay edge shared by two triangles gives the Voronoi edge between their
    circumcentres; a hull edge gives a ray, which leaves the arena. Same edges as
    ``shapely.voronoi_polygons(..., only_edges=True)`` up to float noise, in a fifth of the
    time. The triangles are the compiled kernel's
    (:func:`~fuzzy_gym.fuzzy.delaunay.delaunay_triangles`: GEOS's, corner for corner and in
    order) where it runs without compiling here (:func:`fuzzy_gym.compile_ahead.ready`: in this
    process or in numba's cache, which a compile-ahead child fills), else shapely's: the same
    edges either way.
    """
    if len(samples) < 3:
        return np.zeros((0, 2)), np.zeros((0, 2))
    samples = np.asarray(samples, dtype=float)
    ids = delaunay_triangles(samples) if compile_ahead.ready("delaunay") else None
    if ids is None:  # the corners as shapely gives them, each its own point
        xy, ids = _geos_triangles(samples)
        points = xy.reshape(-1, 2)
        corners = np.arange(len(points)).reshape(-1, 3)
    else:  # the corners are the samples of their ids
        ids = np.ascontiguousarray(ids, dtype=np.int64)
        points, corners = samples, ids
    xmin, ymin, xmax, ymax = (float(v) for v in arena)
    return _dual_edges(len(samples), np.ascontiguousarray(points), corners,
                       np.ascontiguousarray(ids, dtype=np.int64), xmin, ymin, xmax, ymax)


def _geos_triangles(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(xy, ids)``: shapely's Delaunay triangles of ``samples`` (``(T, 3, 2)`` corners) and
    their corners' sample ids ``(T, 3)``."""
    # the samples as one line string (GEOS triangulates a geometry's distinct coordinates,
    # whatever its type: the same triangles as of a multipoint, without a point per sample);
    # the triangles' coordinates straight from the collection (no geometry object per triangle)
    tri = shapely.delaunay_triangles(shapely.linestrings(samples))
    xy = np.ascontiguousarray(shapely.get_coordinates(tri).reshape(-1, 4, 2)[:, :3])
    n = len(samples)
    # triangle corners back to sample ids (GEOS returns the input coordinates exactly): distinct
    # samples are each their own first equal, and a corner's first equal is its sample
    first = first_equal(np.concatenate([samples, xy.reshape(-1, 2)]))
    if np.array_equal(first[:n], np.arange(n)):
        ids = first[n:].reshape(-1, 3)
        found = bool(np.all(ids < n))
    else:  # repeated samples: the one a search of the sorted samples finds
        key = samples[:, 0] + 1j * samples[:, 1]
        order = np.argsort(key)
        corner = xy[..., 0] + 1j * xy[..., 1]
        pos = np.minimum(np.searchsorted(key[order], corner), n - 1)
        found = bool(np.array_equal(key[order][pos], corner))
        ids = order[pos]
    if not found:
        raise RuntimeError("Delaunay corners do not match the boundary samples")
    return xy, ids


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def mix64(z: np.uint64) -> np.uint64:
    """splitmix64's finaliser: every bit of ``z`` moves every bit of the result (round numbers,
    whose float bits end in zeros, spread over a table)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def first_equal(xy: np.ndarray) -> np.ndarray:
    """``(n,)``: for each row of ``xy`` ``(n, 2)`` float64, the index of the first row equal to it
    (``-0.0`` equals ``0.0``; a NaN equals nothing, not even itself), by a hash table of the
    rows' float bits."""
    n = len(xy)
    bits = (xy + 0.0).view(np.uint64)  # + 0.0: -0.0 and 0.0 have one key
    size = 1
    while size < 2 * n:
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, np.int64)
    out = np.empty(n, np.int64)
    for i in range(n):
        h = mix64(bits[i, 0] ^ mix64(bits[i, 1])) & mask
        out[i] = i
        while table[h] >= 0:
            m = table[h]
            if xy[m, 0] == xy[i, 0] and xy[m, 1] == xy[i, 1]:
                out[i] = m
                break
            h = (h + np.uint64(1)) & mask
        if out[i] == i:
            table[h] = i
    return out


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _dual_edges(n: int, points: np.ndarray, corners: np.ndarray, ids: np.ndarray, xmin: float,
                ymin: float, xmax: float, ymax: float) -> tuple[np.ndarray, np.ndarray]:
    """``(a, b)``: the Voronoi edges dual to the interior edges of the Delaunay triangles whose
    corners are ``points[corners]`` (``corners`` ``(T, 3)``; the samples ``ids`` ``(T, 3)`` of
    ``n``), both ends inside the arena, by Delaunay edge (its two sample ids, lower first, then
    its place), each from its first triangle's circumcentre to its second's (the arithmetic of
    the circumcentre as numpy's, term by term)."""
    T = len(corners)
    # circumcentres, relative to the first corner for precision (nan for a flat triangle, whose
    # edges the arena test then drops)
    centre = np.empty((T, 2))
    for t in range(T):
        i0, i1, i2 = corners[t, 0], corners[t, 1], corners[t, 2]
        x0, y0 = points[i0, 0], points[i0, 1]
        e1x, e1y = points[i1, 0] - x0, points[i1, 1] - y0
        e2x, e2y = points[i2, 0] - x0, points[i2, 1] - y0
        det = 2.0 * (e1x * e2y - e1y * e2x)
        n1, n2 = e1x * e1x + e1y * e1y, e2x * e2x + e2y * e2y
        if det == 0.0:
            centre[t, 0] = centre[t, 1] = np.nan
        else:
            centre[t, 0] = x0 + (e2y * n1 - e1y * n2) / det
            centre[t, 1] = y0 + (e1x * n2 - e2x * n1) / det
    # the triangle edges by (lower id, higher id, place): a stable sort of the edge keys,
    # as buckets by the lower id, each sorted by the higher one
    count = np.zeros(n + 1, np.int64)
    low = np.empty(3 * T, np.int64)  # each edge's ids, once
    high_of = np.empty(3 * T, np.int64)
    for t in range(T):
        for c in range(3):
            i, j = ids[t, c], ids[t, (c + 1) % 3]
            low[3 * t + c], high_of[3 * t + c] = min(i, j), max(i, j)
            count[min(i, j) + 1] += 1
    for i in range(n):
        count[i + 1] += count[i]
    fill = count[:n].copy()
    by_edge = np.empty(3 * T, np.int64)
    high = np.empty(3 * T, np.int64)
    for f in range(3 * T):
        by_edge[fill[low[f]]], high[fill[low[f]]] = f, high_of[f]
        fill[low[f]] += 1
    a = np.empty((3 * T, 2))
    b = np.empty((3 * T, 2))
    m = 0
    for lo in range(n):
        start, end = count[lo], count[lo + 1]
        for s in range(start + 1, end):  # insertion sort of the bucket (a few edges), stable
            f, h = by_edge[s], high[s]
            q = s - 1
            while q >= start and high[q] > h:
                by_edge[q + 1], high[q + 1] = by_edge[q], high[q]
                q -= 1
            by_edge[q + 1], high[q + 1] = f, h
        # interior Delaunay edges: two triangles share each one (consecutive in the bucket)
        for s in range(start, end - 1):
            if high[s] != high[s + 1]:
                continue
            f, g = by_edge[s] // 3, by_edge[s + 1] // 3
            ax, ay, bx, by = centre[f, 0], centre[f, 1], centre[g, 0], centre[g, 1]
            if (xmin < ax < xmax and ymin < ay < ymax and xmin < bx < xmax and ymin < by < ymax):
                a[m, 0], a[m, 1], b[m, 0], b[m, 1] = ax, ay, bx, by
                m += 1
    return a[:m].copy(), b[:m].copy()


def segments_within(poly, ring: np.ndarray, a: np.ndarray, b: np.ndarray, d: float) -> np.ndarray:
    """``(n,)`` bool: whether the segment ``a[i] -> b[i]`` (a point where ``a is b``) comes
    within ``d`` of the polygon ``poly`` (``ring``: its closed ring), as shapely's distance
    says: the compiled distance (:func:`_ring_distance`) answers where it lies farther than
    :data:`_SURE` from ``d``, shapely for the rest (their distances differ by float noise)."""
    dist = _ring_distance(np.ascontiguousarray(ring, dtype=float), np.ascontiguousarray(a),
                          np.ascontiguousarray(b), a is b, d + _SURE)
    out = dist < d - _SURE
    near = np.flatnonzero(np.abs(dist - d) <= _SURE)
    if len(near):
        geoms = (shapely.points(a[near]) if a is b
                 else shapely.linestrings(np.stack([a[near], b[near]], 1)))
        out[near] = shapely.distance(poly, geoms) <= d
    return out


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _ring_distance(ring: np.ndarray, a: np.ndarray, b: np.ndarray, points: bool,
                   beyond: float) -> np.ndarray:
    """``(n,)``: the distance from the polygon of the closed ``ring`` (0 inside) to each segment
    ``a[i] -> b[i]`` (the point ``a[i]`` where ``points``), or ``inf`` where their boxes lie
    farther apart than ``beyond``: the least distance between an end and a side, or 0 where the
    segment crosses a side or starts inside (a crossing number)."""
    lo_x, lo_y = ring[:, 0].min(), ring[:, 1].min()
    hi_x, hi_y = ring[:, 0].max(), ring[:, 1].max()
    out = np.full(len(a), np.inf)
    for i in range(len(a)):
        ax, ay = a[i, 0], a[i, 1]
        bx, by = (ax, ay) if points else (b[i, 0], b[i, 1])
        gx = max(min(ax, bx) - hi_x, lo_x - max(ax, bx), 0.0)
        gy = max(min(ay, by) - hi_y, lo_y - max(ay, by), 0.0)
        if gx * gx + gy * gy > beyond * beyond:
            continue
        best = np.inf
        inside = False
        for k in range(len(ring) - 1):
            px, py, qx, qy = ring[k, 0], ring[k, 1], ring[k + 1, 0], ring[k + 1, 1]
            if (py > ay) != (qy > ay) and ax < px + (ay - py) * (qx - px) / (qy - py):
                inside = not inside
            best = min(best, _point_segment(ax, ay, px, py, qx, qy))
            if not points:
                best = min(best, _point_segment(bx, by, px, py, qx, qy),
                           _point_segment(px, py, ax, ay, bx, by),
                           _point_segment(qx, qy, ax, ay, bx, by))
                o1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
                o2 = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
                o3 = (qx - px) * (ay - py) - (qy - py) * (ax - px)
                o4 = (qx - px) * (by - py) - (qy - py) * (bx - px)
                if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
                        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)):
                    best = 0.0
        out[i] = 0.0 if inside else best
    return out


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _point_segment(x: float, y: float, px: float, py: float, qx: float, qy: float) -> float:
    """The distance from ``(x, y)`` to the segment ``p -> q``."""
    dx, dy = qx - px, qy - py
    len2 = dx * dx + dy * dy
    t = 0.0 if len2 == 0.0 else min(max(((x - px) * dx + (y - py) * dy) / len2, 0.0), 1.0)
    return np.hypot(x - (px + t * dx), y - (py + t * dy))


@dataclass
class _LocalUpdate:
    """The Voronoi edges after adding one obstacle, recomputed only near it.

    Sites (boundary samples) of the new obstacle change the diagram only where they are
    nearer than the old sites. A free point's nearest old site is at most
    ``reach = max clearance + radius + 2 spacing`` away (the clearance is measured at ridge
    midpoints and sites lie a spacing apart: a spacing of slack each), so an old edge farther than
    ``cut = reach + spacing`` from the new obstacle is unchanged at its free points (the
    rest of it is filtered out in both diagrams). Edges within ``cut`` come from the
    diagram of the sites within ``exact + reach``, which is exact at free points within
    ``exact = cut + reach + spacing``. :func:`build_crisp_graph` checks both sides and
    builds the whole diagram if either fails: every such edge with a free end has both
    ends in that zone, and every clearance seen on a kept old edge is below ``reach``.
    The old edges come first, in their order, then the new ones.
    """

    samples: np.ndarray
    a: np.ndarray
    b: np.ndarray
    kept: np.ndarray  # (K,) the old edges kept, indices into the previous diagram's
    far_end: np.ndarray  # (E - K,) bool: a new edge with an end beyond the exact zone
    cut: float

    @classmethod
    def compute(cls, previous: CrispGraph, vertices, arena, spacing: float,
                radius: float) -> _LocalUpdate:
        ring = np.asarray(vertices, dtype=float).reshape(-1, 2)
        ring = np.concatenate([ring, ring[:1]])
        poly = shapely.Polygon(ring)
        shapely.prepare(poly)
        reach = previous.max_clearance + radius + 2 * spacing
        cut = reach + spacing
        exact = cut + reach + spacing
        new = sample_boundaries([vertices], arena, spacing, walls=False)
        samples = _merged_samples(previous.samples, new)
        oa, ob = previous.voronoi
        # "< cut" for an edge (kept when farther), "<= exact + reach" for a site
        kept = np.flatnonzero(~segments_within(poly, ring, oa, ob, np.nextafter(cut, -np.inf)))
        window = _rows(samples, np.flatnonzero(segments_within(poly, ring, samples, samples,
                                                               exact + reach)))
        la, lb = voronoi_edges(window, arena)
        take = segments_within(poly, ring, la, lb, np.nextafter(cut, -np.inf))
        take = np.flatnonzero(take)
        la, lb = _rows(la, take), _rows(lb, take)
        ends = np.concatenate([la, lb])  # both ends' tests in one pass
        near = segments_within(poly, ring, ends, ends, exact)
        far = ~(near[: len(la)] & near[len(la):])
        return cls(samples, np.concatenate([_rows(oa, kept), la]),
                   np.concatenate([_rows(ob, kept), lb]), kept,
                   far, cut)


def _merged_samples(old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """``unique_points(np.r_[old, new])[0]`` for ``old`` and ``new`` each distinct and in
    lexicographic order (:func:`unique_points`' results): ``new``'s rows not in ``old``
    inserted at their places, found by a search of the complex keys (the same order). Rows
    with a zero are left to :func:`unique_points` (``-0.0`` and ``0.0`` are one key there)."""
    old, new = np.ascontiguousarray(old, dtype=float), np.ascontiguousarray(new, dtype=float)
    if not len(old) or not np.all(new):
        return unique_points(np.concatenate([old, new]))[0]
    old_key, new_key = old.view(complex).ravel(), new.view(complex).ravel()
    at = np.searchsorted(old_key, new_key)
    there = old_key[np.minimum(at, len(old) - 1)] == new_key
    return np.insert(old, at[~there], new[~there], axis=0)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _reflections(a: np.ndarray, b: np.ndarray, mid: np.ndarray, r_a: np.ndarray,
                 alpha_a: np.ndarray, radius: float, min_clearance: float,
                 min_separation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q_a, q_b, candidate)`` of the Voronoi edges ``a -> b`` with midpoints ``mid``: the
    point ``q_a`` of the nearest surface (clearance ``r_a``, outward normal ``alpha_a``), its
    reflection ``q_b`` across the edge's line, and whether the clearance and the separation of
    the two pass (the arithmetic of numpy's array expressions, term by term)."""
    n = len(a)
    q_a = np.empty((n, 2))
    q_b = np.empty((n, 2))
    candidate = np.empty(n, np.bool_)
    for i in range(n):
        for k in range(2):
            q_a[i, k] = mid[i, k] - (r_a[i] + radius) * alpha_a[i, k]
        ux, uy = b[i, 0] - a[i, 0], b[i, 1] - a[i, 1]
        norm = max(np.sqrt(ux * ux + uy * uy), 1e-12)
        ux, uy = ux / norm, uy / norm
        vx, vy = q_a[i, 0] - mid[i, 0], q_a[i, 1] - mid[i, 1]
        dot2 = 2 * (vx * ux + vy * uy)
        q_b[i, 0] = (mid[i, 0] + dot2 * ux) - vx
        q_b[i, 1] = (mid[i, 1] + dot2 * uy) - vy
        sx, sy = q_a[i, 0] - q_b[i, 0], q_a[i, 1] - q_b[i, 1]
        candidate[i] = r_a[i] > min_clearance and np.sqrt(sx * sx + sy * sy) >= min_separation
    return q_a, q_b, candidate


@dataclass
class _EdgeTests:
    """The passage tests of eq. 11 on Voronoi edges ``(a, b)``, kept per edge so that a local
    update tests only its new edges (far from the new obstacle, an old edge's nearest
    surfaces, clearances and verdict are those it had)."""

    near_a: np.ndarray  # (E,) the surface nearest to the midpoint (lowest index among ties)
    r_a: np.ndarray  # (E,) the clearance at the midpoint
    q_a: np.ndarray  # (E, 2) the point of ``near_a`` nearest to the midpoint
    candidate: np.ndarray  # (E,) bool: clearance and separation pass (the ends then tested)
    end_r: np.ndarray  # (E, 2) the clearance at both ends (nan unless a candidate)
    near_b: np.ndarray  # (E,) the other generator's surface, across the ridge (-1: not tested)
    passage: np.ndarray  # (E,) bool: a crisp edge

    @classmethod
    def run(cls, surfaces: SurfaceSet, nearest: NearestSurface, a: np.ndarray, b: np.ndarray,
            spacing: float, min_clearance: float) -> _EdgeTests:
        radius = surfaces.radius
        mid = 0.5 * (a + b)
        # exact nearest surface and point at each ridge midpoint
        near_a, _ = nearest(mid)
        r_a, alpha_a = surfaces.evaluate(mid, near_a)
        # q_a, and its reflection across the ridge line: the other generator's nearest point
        q_a, q_b, candidate = _reflections(a, b, mid, r_a, alpha_a, radius, min_clearance,
                                           1.5 * spacing)
        cand = np.flatnonzero(candidate)
        # both ends free too (a Voronoi edge of the samples can reach into an obstacle)
        end_r = np.full((len(a), 2), np.nan)
        # a Voronoi vertex ends up to three edges: each distinct end measured once
        ends = np.concatenate([_rows(a, cand), _rows(b, cand)])
        first = first_equal(ends)
        once = np.flatnonzero(first == np.arange(len(ends)))
        r_once = np.empty(len(ends))
        r_once[once] = nearest(_rows(ends, once))[1]
        r_ends = r_once[first]
        end_r[cand, 0], end_r[cand, 1] = r_ends[: len(cand)], r_ends[len(cand):]
        free = cand[(r_ends[: len(cand)] > min_clearance) & (r_ends[len(cand):] > min_clearance)]
        near_b = np.full(len(a), -1, dtype=np.int64)
        near_b[free] = nearest(_rows(q_b, free))[0]
        passage = np.zeros(len(a), dtype=bool)
        passage[free] = near_b[free] != near_a[free]
        return cls(near_a, r_a, q_a, candidate, end_r, near_b, passage)

    def kept_then(self, idx: np.ndarray, first: int, shift: int,
                  new: _EdgeTests) -> _EdgeTests:
        """The tests of the edges ``idx`` (the surfaces from ``first`` on numbered ``shift``
        higher), then ``new``'s: each array filled in place, in one pass."""
        out = {}
        for f in fields(self):
            old, more = getattr(self, f.name), getattr(new, f.name)
            arr = np.empty((len(idx) + len(more), *old.shape[1:]), np.result_type(old, more))
            np.take(old, idx, axis=0, out=arr[: len(idx)], mode="clip")  # (valid indices)
            arr[len(idx):] = more
            out[f.name] = arr
        for name in ("near_a", "near_b"):
            kept = out[name][: len(idx)]
            kept[kept >= first] += shift
        return _EdgeTests(**out)


def build_crisp_graph(
    surfaces: SurfaceSet,
    obstacles,
    arena,
    goal,
    spacing: float,
    min_clearance: float = 0.0,
    clearance_weight: float = 1.0,
    clearance_scale: float = 0.5,
    previous: CrispGraph | None = None,
    added=None,
) -> CrispGraph:
    """The crisp graph of eq. 11, directed towards the goal.

    Parameters
    ----------
    spacing : boundary sampling step (m); ridges are accurate to about this.
    min_clearance : ridge points closer than this to an inflated obstacle are
        not passages (m, default 0: the inflated obstacles just touch).
    clearance_weight, clearance_scale : edge cost is
        ``length * (1 + clearance_weight * exp(-clearance / clearance_scale))``,
        so the path prefers wide passages, by at most a factor ``1 + weight``.
    previous, added : the graph before the obstacle ``added`` (vertices, already in
        ``surfaces`` and ``obstacles``) was added: the Voronoi diagram is then recomputed
        only near it (:class:`_LocalUpdate`), and only its new edges are tested; the result
        is that of a full build.

    The steps: the Voronoi diagram of the sampled boundaries (:func:`_boundary_voronoi`), its
    edges that are passages between two surfaces (:func:`_passages`), the ridge graph
    (:func:`_ridge_graph`) joined to the goal (:func:`_connect_goal`), the cost to the goal
    (:meth:`RidgeGraph.cost_to_go`), every piece directed along its shortest path to the goal
    (:func:`_direct_pieces`), its left and right surfaces (:func:`_piece_sides`) and the
    branches they make (:func:`_branches`).
    """
    goal = np.asarray(goal, dtype=float)
    local, samples, a, b = _boundary_voronoi(obstacles, arena, spacing, surfaces.radius, previous,
                                             added)
    grown = None  # the added obstacle's parts: (first index, count)
    if local is not None and previous is not None:
        count = len(surfaces) - previous.n_surfaces
        grown = (int(np.sum(surfaces.is_polygon)) - count, count)
    nearest = NearestSurface(surfaces, arena, reach=10 * surfaces.radius + 2 * spacing,
                             previous=previous.nearest_grid if grown else None, added=grown,
                             near_previous=previous.near_grid if grown else None)
    tests = _passages(surfaces, nearest, a, b, spacing, min_clearance, local, previous)
    if tests is None:
        # a free end outside the zone where the local diagram is exact, or a clearance
        # beyond the bound that made the old edges safe to keep
        return build_crisp_graph(surfaces, obstacles, arena, goal, spacing, min_clearance,
                                 clearance_weight, clearance_scale)
    ridges = _Ridges.of(a, b, tests)
    cost, nodes, ridge_nodes = _ridge_graph(ridges, clearance_weight, clearance_scale)
    G = RidgeGraph.of(ridge_nodes, cost, len(nodes))
    max_clearance = float(ridges.r_a.max()) if len(ridges.r_a) else 0.0
    _connect_goal(G, goal, nodes, ridges, nearest, surfaces, obstacles, arena)
    cost_to_go, parent = G.cost_to_go()
    directed = _direct_pieces(G, nodes, cost_to_go, parent)
    kept = {"samples": samples, "voronoi": (a, b), "edge_tests": tests, "nodes": nodes,
            "n_surfaces": len(surfaces), "nearest_grid": nearest.grid,
            "near_grid": nearest.near_grid}
    if directed is None:
        empty = np.zeros(0, int)
        return CrispGraph(G, cost_to_go, np.zeros((0, 4)), empty, empty, empty,
                          np.array([], object), empty, empty, max_clearance,
                          {"local_update": local is not None}, **kept)
    starts, ends, gens, sp, end_node = directed
    left, right = _piece_sides(ridges, starts, ends, gens)
    branch, n_branch, rounded, end_id = _branches(starts, ends, left, right, len(surfaces))
    pieces = np.concatenate([starts, ends], 1)
    b_left, b_right = _branch_sides(branch, n_branch, left, right)
    stats = {"samples": len(samples), "ridge_pieces": len(ridges.a), "branches": n_branch,
             "nodes": len(G.order) + 1, "local_update": local is not None}
    end_cost = cost_to_go[end_node]
    piece_cost = cost[gens] * np.where(sp, 0.5, 1.0)  # a split piece's half costs half
    return CrispGraph(G, cost_to_go, pieces, left, right, branch, None, b_left, b_right,
                      max_clearance, stats,
                      piece_cost_to_go=np.stack([end_cost + piece_cost, end_cost], 1),
                      _rounded=(pieces, rounded, end_id), **kept)


def _boundary_voronoi(obstacles, arena, spacing: float, radius: float,
                      previous: CrispGraph | None, added):
    """``(local, samples, a, b)``: the boundary samples and their Voronoi edges, recomputed near
    ``added`` only (``local``, a :class:`_LocalUpdate`) where ``previous`` has them, else whole
    (``local`` None)."""
    if (previous is not None and added is not None and len(previous.samples)
            and len(previous.pieces)):
        local = _LocalUpdate.compute(previous, added, arena, spacing, radius)
        return local, local.samples, local.a, local.b
    samples = sample_boundaries(obstacles, arena, spacing)
    a, b = voronoi_edges(samples, arena)
    return None, samples, a, b


@dataclass
class _Ridges:
    """The Voronoi edges that are crisp edges (eq. 11), with the two surfaces each separates."""

    a: np.ndarray  # (E, 2) one end
    b: np.ndarray  # (E, 2) the other end
    near_a: np.ndarray  # (E,) the surface nearest to the midpoint (lowest index among ties)
    near_b: np.ndarray  # (E,) the other generator's surface, across the ridge
    r_a: np.ndarray  # (E,) the clearance at the midpoint
    q_a: np.ndarray  # (E, 2) the point of ``near_a`` nearest to the midpoint
    end_r: np.ndarray  # (E, 2) the clearance at each end

    @classmethod
    def of(cls, a: np.ndarray, b: np.ndarray, tests: _EdgeTests) -> _Ridges:
        """The Voronoi edges ``(a, b)`` that pass ``tests``, in their order."""
        ok = np.flatnonzero(tests.passage)  # indices: one pass, taken by every array
        return cls(_rows(a, ok), _rows(b, ok), tests.near_a[ok], tests.near_b[ok],
                   tests.r_a[ok], _rows(tests.q_a, ok), _rows(tests.end_r, ok))


def _passages(surfaces: SurfaceSet, nearest: NearestSurface, a: np.ndarray, b: np.ndarray,
              spacing: float, min_clearance: float, local: _LocalUpdate | None,
              previous: CrispGraph | None) -> _EdgeTests | None:
    """The passage tests (eq. 11) of the Voronoi edges ``(a, b)``: a local update takes the old
    edges' from ``previous``, or ``None`` where it proves not exact
    (see :func:`_local_zone_exact`)."""
    if local is None or previous is None or previous.edge_tests is None:
        tests = _EdgeTests.run(surfaces, nearest, a, b, spacing, min_clearance)
    else:
        n_old = len(local.kept)
        # the added obstacle's parts come before the walls, which move up by their number
        added = len(surfaces) - previous.n_surfaces
        first_wall = int(np.sum(surfaces.is_polygon)) - added
        tests = previous.edge_tests.kept_then(local.kept, first_wall, added, _EdgeTests.run(
            surfaces, nearest, a[n_old:], b[n_old:], spacing, min_clearance))
    if local is not None and not _local_zone_exact(local, tests, min_clearance, surfaces.radius,
                                                   spacing):
        return None
    return tests


def _local_zone_exact(local: _LocalUpdate, tests: _EdgeTests, min_clearance: float,
                      radius: float, spacing: float) -> bool:
    """Whether the local update's diagram is exact at the free points of its candidate edges
    (see :class:`_LocalUpdate`): no new one has a free end beyond the exact zone, and no
    clearance seen on an old one reaches the cut."""
    n_old = len(local.kept)
    free_end = np.any(tests.end_r[n_old:] > min_clearance, axis=1)  # nan: not a candidate
    if np.any(tests.candidate[n_old:] & local.far_end & free_end):
        return False
    # the clearances seen: at a candidate's midpoint, and at its ends above min_clearance (nan
    # where no candidate), in one pass over the arrays
    old = tests.candidate[:n_old]
    ends = tests.end_r[:n_old]
    at_mid = old & (tests.r_a[:n_old] + radius + spacing >= local.cut)
    at_end = (ends > min_clearance) & (ends + radius + spacing >= local.cut)
    return not (at_mid.any() or (at_end[:, 0] & old).any() or (at_end[:, 1] & old).any())


def _ridge_graph(ridges: _Ridges, clearance_weight: float, clearance_scale: float):
    """``(cost, nodes, ridge_nodes)``: each ridge's cost (its length times the clearance
    penalty), the graph's node points (node ``i``: the point ``nodes[i]``, the ridges' ends
    rounded to 1e-7 m) and ``(E, 2)`` each ridge's two nodes."""
    a, b = ridges.a, ridges.b
    nodes, ids = unique_points(np.concatenate([a, b]), 7)
    ia, ib = ids[: len(a)], ids[len(a):]
    length = _norms(b - a)
    cost = length * (1.0 + clearance_weight
                     * np.exp(-np.maximum(ridges.r_a, 0.0) / clearance_scale))
    return cost, nodes, np.stack([ia, ib], 1)


def _norms(d: np.ndarray) -> np.ndarray:
    """``(n,)``: the length of each row of ``(n, 2)`` ``d``, as ``np.linalg.norm(d, axis=1)``
    computes it (the square root of the sum of the two squares), without its reduction over
    rows of two."""
    x, y = d[:, 0], d[:, 1]
    return np.sqrt(x * x + y * y)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _first_ridges(ends: np.ndarray, piece: np.ndarray, n_nodes: int):
    """``(first_of, last_of, U)`` for the ridges ``piece`` (indices into ``ends``, ends
    differing), numbered ``j``: the first ridge ``j`` of each one's (low, high) node pair, at a
    first ridge the pair's last one, and the number of pairs (a bucket per low node, searched
    in order)."""
    P = len(piece)
    bucket = np.zeros(n_nodes + 1, np.int64)
    for j in range(P):
        bucket[min(ends[piece[j], 0], ends[piece[j], 1]) + 1] += 1
    for w in range(n_nodes):
        bucket[w + 1] += bucket[w]
    fill = bucket[:n_nodes].copy()
    in_bucket = np.empty(P, np.int64)
    first_of = np.empty(P, np.int64)
    last_of = np.empty(P, np.int64)
    U = 0
    for j in range(P):
        a, b = ends[piece[j], 0], ends[piece[j], 1]
        lo, hi = min(a, b), max(a, b)
        first_of[j] = j
        for q in range(bucket[lo], fill[lo]):
            m = in_bucket[q]
            if max(ends[piece[m], 0], ends[piece[m], 1]) == hi:
                first_of[j] = m
                break
        in_bucket[fill[lo]] = j
        fill[lo] += 1
        last_of[first_of[j]] = j
        U += first_of[j] == j
    return first_of, last_of, U


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _ridge_edges(ends: np.ndarray, cost: np.ndarray, n_nodes: int):
    """``(order, edges, edge_cost, edge_first, start, neighbour, weight)`` of
    :meth:`RidgeGraph.of` for the ridges ``ends`` (``(E, 2)`` nodes) of ``cost``: the nodes in
    the order of their first appearance (``u0, v0, u1, v1, ...`` over the ridges whose ends
    differ, numbered ``j`` among them); one edge per node pair, at its first ridge's place
    ``j`` with its last ridge's cost and index, listed from its end that comes first in that
    order, the edges by that end's place in it, then by ``j``; and the edges as compressed
    rows (each node's neighbours by ``j``), in one pass and two counting sorts."""
    E = len(ends)
    piece = np.empty(E, np.int64)
    P = 0
    for i in range(E):
        if ends[i, 0] != ends[i, 1]:
            piece[P] = i
            P += 1
    rank = np.full(n_nodes, -1, np.int64)
    order = np.empty(2 * P, np.int64)
    M = 0
    for j in range(P):
        for c in range(2):
            w = ends[piece[j], c]
            if rank[w] < 0:
                rank[w], order[M] = M, w
                M += 1
    first_of, last_of, U = _first_ridges(ends, piece[:P], n_nodes)
    # the edges by (their first end's place in the order, first ridge), and the rows
    by_rank = np.zeros(M + 1, np.int64)
    degree = np.zeros(n_nodes + 1, np.int64)
    for j in range(P):
        if first_of[j] == j:
            a, b = ends[piece[j], 0], ends[piece[j], 1]
            by_rank[min(rank[a], rank[b]) + 1] += 1
            degree[a + 1] += 1
            degree[b + 1] += 1
    for k in range(M):
        by_rank[k + 1] += by_rank[k]
    for w in range(n_nodes):
        degree[w + 1] += degree[w]
    start = degree.copy()
    edges = np.empty((U, 3), np.int64)
    edge_cost = np.empty(U)
    edge_first = np.empty(U, np.int64)
    neighbour = np.empty(2 * U, np.int64)
    weight = np.empty(2 * U)
    for j in range(P):
        if first_of[j] != j:
            continue
        a, b = ends[piece[j], 0], ends[piece[j], 1]
        if rank[b] < rank[a]:
            a, b = b, a
        k = by_rank[rank[a]]
        by_rank[rank[a]] += 1
        ridge = piece[last_of[j]]
        edges[k, 0], edges[k, 1], edges[k, 2] = a, b, ridge
        edge_cost[k], edge_first[k] = cost[ridge], j
        neighbour[degree[a]], weight[degree[a]] = b, cost[ridge]
        neighbour[degree[b]], weight[degree[b]] = a, cost[ridge]
        degree[a] += 1
        degree[b] += 1
    return order[:M].copy(), edges, edge_cost, edge_first, start, neighbour, weight


@dataclass
class RidgeGraph:
    """The undirected ridge graph joined to the goal, as arrays.

    It is the graph networkx builds from the ridges ``(ends[i, 0], ends[i, 1])`` in their order
    (edge data ``cost[i]`` and ``piece = i``; a ridge whose ends are one node is no edge, a
    repeated one keeps its first place and its last data), then node ``"goal"`` joined to
    ``goal_nodes`` at ``goal_cost`` (``piece = -1``): :attr:`order` lists the ridge nodes in
    that graph's node order, :attr:`edges` its ridge edges in its edge order, and the rows
    (:func:`~fuzzy_gym.fuzzy.shortest_paths.csr_rows`) each node's neighbours in its adjacency
    order, so that :func:`~fuzzy_gym.fuzzy.shortest_paths.dijkstra` finds what networkx's does.
    :attr:`graph` builds the networkx graph itself.
    """

    n_nodes: int  # ridge nodes 0 .. n_nodes - 1; the goal is node n_nodes
    ends: np.ndarray  # (E, 2) each ridge's two nodes
    cost: np.ndarray  # (E,) each ridge's cost
    order: np.ndarray  # (M,) the nodes of the graph in its node order (first appearance)
    edges: np.ndarray  # (U, 3) the ridge edges ``(u, v, piece)`` in the graph's edge order
    edge_cost: np.ndarray  # (U,)
    edge_first: np.ndarray  # (U,) the index of each edge's first ridge (its adjacency place)
    goal_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    goal_cost: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # ``(start, neighbour, weight)``: the ridge edges alone as compressed rows, as :meth:`of`
    # makes them (None: :meth:`rows` sorts every entry)
    ridge_rows: tuple | None = field(default=None, repr=False, compare=False)

    @classmethod
    def of(cls, ends: np.ndarray, cost: np.ndarray, n_nodes: int) -> RidgeGraph:
        """The graph of the ridges ``ends`` (``(E, 2)`` node pairs) of ``cost``, no goal yet
        (:func:`_ridge_edges`, which gives its ridge rows too: :meth:`rows` adds the goal's)."""
        ids = np.ascontiguousarray(ends, dtype=np.int64).reshape(-1, 2)
        if len(ids) and (ids.min() < 0 or ids.max() >= n_nodes):  # the kernel reads by them
            raise ValueError(f"ends: node ids must lie in 0 .. {int(n_nodes) - 1}, got "
                             f"{int(ids.min())} .. {int(ids.max())}")
        order, edges, edge_cost, edge_first, start, neighbour, weight = _ridge_edges(
            ids, np.ascontiguousarray(cost, dtype=float), int(n_nodes))
        graph = cls(int(n_nodes), ends, cost, order, edges, edge_cost, edge_first)
        graph.ridge_rows = (start, neighbour, weight)
        return graph

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The graph with the goal (node ``n_nodes``) as compressed rows, each node's
        neighbours in its adjacency order (its edges by first ridge, the goal's last): the
        ridge rows of :meth:`of` with the goal's entries put in, else
        :func:`~fuzzy_gym.fuzzy.shortest_paths.csr_rows` of every entry."""
        g = np.asarray(self.goal_nodes)
        extra = np.bincount(g, minlength=self.n_nodes) if len(g) else None
        if self.ridge_rows is None or (extra is not None and (
                len(extra) != self.n_nodes or extra.max() > 1)):
            return self._sorted_rows()
        start, neighbour, weight = self.ridge_rows
        n, size = self.n_nodes, len(neighbour) + 2 * len(g)
        if extra is None:  # no goal entries: the goal's row is empty
            return np.append(start, start[-1]), neighbour, weight
        # a node's goal entry comes last in its row (its place follows every ridge's), and the
        # goal's row, last, lists them in their order
        out_start = np.zeros(n + 2, np.int64)
        np.cumsum(np.diff(start) + extra, out=out_start[1:n + 1])
        out_start[n + 1] = size
        before = np.cumsum(extra) - extra  # goal entries in the rows before each node's
        at = np.arange(len(neighbour)) + np.repeat(before, np.diff(start))
        out_neighbour = np.empty(size, np.int64)
        out_weight = np.empty(size)
        out_neighbour[at], out_weight[at] = neighbour, weight
        last = out_start[g + 1] - 1
        out_neighbour[last], out_weight[last] = n, self.goal_cost
        out_neighbour[out_start[n]:], out_weight[out_start[n]:] = g, self.goal_cost
        return out_start, out_neighbour, out_weight

    def _sorted_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`rows` by one sort of every entry (:func:`csr_rows`)."""
        u, v = self.edges[:, 0], self.edges[:, 1]
        g = self.goal_nodes
        goal = np.full(len(g), self.n_nodes)
        goal_place = len(self.ends) + np.arange(len(g))
        place = np.concatenate([self.edge_first, self.edge_first, goal_place, goal_place])
        # no two entries of a node share a place: an edge's two entries leave two nodes, the
        # edges' first ridges differ, the goal's places follow them and its nodes differ
        return csr_rows(self.n_nodes + 1, np.concatenate([u, v, goal, g]),
                        np.concatenate([v, u, g, goal]),
                        np.concatenate([self.edge_cost, self.edge_cost, self.goal_cost,
                                        self.goal_cost]), place, distinct=True)

    def cost_to_go(self) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, parent)`` per ridge node: the Dijkstra cost to the goal (inf: none) and the
        next node on the way (-1: none; ``GOAL_NODE``: the goal itself)."""
        dist, parent = dijkstra(*self._search_rows(), self.n_nodes)
        cost, parent = dist[:-1], parent[:-1]
        return cost, np.where(parent == self.n_nodes, GOAL_NODE, parent)

    def _search_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows :meth:`cost_to_go`'s search from the goal needs: :meth:`rows` without the
        goal's entries in the ridge nodes' rows (the ridge rows of :meth:`of`, then the goal's
        row). The goal, the source, is settled first, and an entry to a settled node is passed
        over: those entries change no distance, parent or push, so the search finds the same."""
        g = np.asarray(self.goal_nodes)
        if self.ridge_rows is None or (len(g) and not 0 <= g.min() <= g.max() < self.n_nodes):
            return self.rows()
        start, neighbour, weight = self.ridge_rows
        return (np.append(start, start[-1] + len(g)),
                np.concatenate([neighbour, g.astype(np.int64, copy=False)]),
                np.concatenate([weight, np.asarray(self.goal_cost, dtype=np.float64)]))

    @cached_property
    def graph(self) -> nx.Graph:
        """The networkx graph (node ``"goal"`` for the goal; edge data ``cost`` and
        ``piece``)."""
        import networkx as nx

        G = nx.Graph()
        G.add_edges_from((u, v, {"cost": c, "piece": i})
                         for i, (u, v, c) in enumerate(zip(self.ends[:, 0].tolist(),
                                                           self.ends[:, 1].tolist(),
                                                           self.cost.tolist(), strict=True))
                         if u != v)
        G.add_node("goal")
        for n, c in zip(self.goal_nodes.tolist(), self.goal_cost.tolist(), strict=True):
            G.add_edge("goal", n, cost=c, piece=-1)
        return G


def _connect_goal(graph: RidgeGraph, goal: np.ndarray, nodes: np.ndarray, ridges: _Ridges,
                  nearest: NearestSurface, surfaces: SurfaceSet, obstacles, arena) -> None:
    """Joins the goal to the ridge nodes in its Voronoi cell (the straight line there is free),
    else to the nearest ones it sees (``graph.goal_nodes``, ``graph.goal_cost``)."""
    order = graph.order
    if len(order) == 0:
        return
    dg = _norms(_rows(nodes, order) - goal)
    # a node is a ridge end (rounded by at most 1e-7 m): its clearance is at most the largest
    # clearance seen at the ends, so only nodes that near the goal can have it in their cell
    bound = float(np.max(ridges.end_r, initial=0.0)) + 1e-6
    near = np.flatnonzero(dg <= bound)
    in_cell = near[dg[near] <= nearest(_rows(nodes, order[near]))[1]]
    if len(in_cell) == 0:  # goal cell holds no ridge node: use the nearest visible ones
        free = _free_space(surfaces, obstacles, arena)
        closest = np.argsort(dg)[:50]
        lines = shapely.linestrings(np.stack([np.repeat(goal[None], len(closest), 0),
                                              nodes[order[closest]]], 1))
        in_cell = closest[shapely.covers(free, lines)][:8]
    graph.goal_nodes = order[in_cell].astype(np.int64)
    graph.goal_cost = dg[in_cell].astype(float)


def _direct_pieces(graph: RidgeGraph, nodes: np.ndarray, cost_to_go: np.ndarray,
                   parent: np.ndarray):
    """``(starts, ends, gens, split, end_node)``: the ridge pieces that reach the goal, each
    directed towards it (``gens``: its ridge; ``split``: a half; ``end_node``: the node it ends
    at), in the graph's edge order, or ``None`` where there is none.

    A piece off the shortest-path tree is split at its middle and each half flows to its own
    end (a source, not a junction that stalls).
    """
    edges = graph.edges
    if len(edges):
        edges = _rows(edges, np.flatnonzero(np.isfinite(cost_to_go[edges[:, 0]])
                                            & np.isfinite(cost_to_go[edges[:, 1]])))
    if len(edges) == 0:
        return None
    u_to_v = parent[edges[:, 0]] == edges[:, 1]
    split = ~u_to_v & (parent[edges[:, 1]] != edges[:, 0])  # neither end's way: off the tree
    # one row per directed piece, in edge order (a split edge gives two consecutive halves)
    row = np.repeat(np.arange(len(edges)), 1 + split)
    u, v, piece = _rows(edges, row).T
    sp = split[row]
    halves = np.flatnonzero(sp)
    second = np.zeros(len(row), bool)
    second[halves[1::2]] = True
    # a piece ends at v where it flows u -> v; a split piece's first half ends at u, its second
    # at v, and starts at the middle
    end_node = np.where(u_to_v[row] | second, v, u)
    starts = _rows(nodes, np.where(u_to_v[row], u, v))
    starts[halves] = 0.5 * (_rows(nodes, u[halves]) + _rows(nodes, v[halves]))
    return starts, _rows(nodes, end_node), piece, sp, end_node


def _piece_sides(ridges: _Ridges, starts: np.ndarray, ends: np.ndarray,
                 gens: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(left, right)``: the surfaces on the left (the ``i`` of eq. 15) and on the right of each
    directed piece ``starts -> ends`` of ridge ``gens``."""
    d = ends - starts
    rel = _rows(ridges.q_a, gens) - 0.5 * (starts + ends)
    a_left = d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0] > 0
    left = np.where(a_left, ridges.near_a[gens], ridges.near_b[gens])
    right = np.where(a_left, ridges.near_b[gens], ridges.near_a[gens])
    return left, right


@njit(cache=True, inline="always")
def _root(root: np.ndarray, i: int) -> int:
    while root[i] != i:
        root[i] = root[root[i]]  # path halving
        i = root[i]
    return i


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _components(n: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(n,)``: each node's component in the graph of ``n`` nodes and edges ``u[i] - v[i]``,
    labelled by its smallest node (union-find)."""
    root = np.arange(n)
    for i in range(len(u)):
        a, b = _root(root, u[i]), _root(root, v[i])
        if a != b:
            root[max(a, b)] = min(a, b)
    for i in range(n):
        root[i] = _root(root, i)
    return root


def _branches(starts: np.ndarray, ends: np.ndarray, left: np.ndarray, right: np.ndarray,
              n_surfaces: int) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """``(branch, n_branch, rounded, end_id)``: each piece's branch, a connected run of pieces
    with the same (left, right) surfaces; branches numbered by those surfaces, then by their
    first piece; and the pieces' starts, then ends, rounded to 1e-7 m, each numbered by its
    first equal (:meth:`CrispGraph.rounded_ends`)."""
    key = left * n_surfaces + right
    # pieces of one key that share an end are one branch: components of the graph on
    # (key, end point) nodes
    # (only equal numbers matter: the branches are ranked by their surfaces and first piece)
    n = len(starts)
    rounded = np.round(np.concatenate([starts, ends]), 7)
    end_id = first_equal(rounded)
    node = first_equal(np.stack([np.concatenate([key, key]), end_id], 1).astype(float))
    u, v = node[:n], node[n:]  # (keys and ids < 2**53)
    comp = _components(int(node.max()) + 1, u, v)[u]  # labelled by a node
    # each branch's first piece (they differ: the rank below needs no stable sort)
    first = np.full(len(node), n)
    np.minimum.at(first, comp, np.arange(n))
    first = first[first < n]
    rank = np.empty(len(node), int)
    rank[comp[first[np.argsort(key[first] * n + first)]]] = np.arange(len(first))
    return rank[comp], len(first), rounded, end_id


def _branch_lines(pieces: np.ndarray, branch: np.ndarray, n_branch: int) -> np.ndarray:
    """``(B,)``: each branch's pieces (``branch``: each piece's) as a MultiLineString."""
    by_branch = np.argsort(branch, kind="stable")
    # built from flat coordinates in one call (no geometry object per piece)
    line_offsets = np.arange(0, 2 * len(pieces) + 1, 2)
    geom_offsets = np.r_[0, np.cumsum(np.bincount(branch, minlength=n_branch))]
    return np.asarray(shapely.from_ragged_array(
        shapely.GeometryType.MULTILINESTRING, pieces[by_branch].reshape(-1, 2),
        (line_offsets, geom_offsets)), dtype=object)


def _branch_sides(branch: np.ndarray, n_branch: int, left: np.ndarray,
                  right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(left, right)`` per branch: its two surfaces (those of its pieces)."""
    b_left = np.zeros(n_branch, int)
    b_right = np.zeros(n_branch, int)
    b_left[branch], b_right[branch] = left, right
    return b_left, b_right


class NearestSurface:
    """Nearest surface to points (lowest index among ties), compiled first, shapely for the rest.

    A grid lists the surfaces within ``reach`` of each cell (:meth:`CandidateGrid.nearest`
    ranks them); a point whose nearest listed surface lies within ``reach`` has found its true
    nearest (any unlisted one is farther). A second grid of a smaller reach (``near_grid``,
    fewer surfaces a cell; on a crowded map, :data:`_NEAR_CROWD`) ranks every point first: where
    its nearest lies more than :data:`_NEAR_MARGIN` within that reach, every surface of as low a
    rank is listed there, so it is the grid's own answer; the other points ask the grid.
    The few others (open spaces) are ranked against every surface, compiled, and where two or
    more are within float noise of the nearest (a point equidistant from two walls) shapely's
    distances to those break the tie; on a map too large for that, an ``STRtree`` of the
    surfaces answers.
    """

    def __init__(self, surfaces: SurfaceSet, arena, reach: float, cell: float = 0.5,
                 previous: CandidateGrid | None = None, added: tuple[int, int] | None = None,
                 near_previous: CandidateGrid | None = None):
        self.surfaces = surfaces
        self.reach = float(reach)
        # with ``previous`` (``near_previous``): the grid (near grid) before the parts ``added``
        # (first, count) came in
        self.grid = CandidateGrid.for_surfaces(surfaces, arena, self.reach, cell, previous, added)
        self.near_reach = _NEAR_FRACTION * self.reach
        self.near_grid: CandidateGrid | None = None
        if near_previous is not None or self.grid.counts.mean() > _NEAR_CROWD:
            self.near_grid = CandidateGrid.for_surfaces(surfaces, arena, self.near_reach, cell,
                                                        near_previous, added)
        self._tree: shapely.STRtree | None = None
        self._geoms: np.ndarray | None = None

    def __call__(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(index, r)``: the nearest surface of each point and the distance ``r`` to it."""
        xy = np.ascontiguousarray(xy, dtype=float)
        if self.near_grid is None:
            idx, r, best = self.grid.nearest(self.surfaces, xy)
        else:
            idx, r, best = self.near_grid.nearest(self.surfaces, xy)
            rest = np.flatnonzero(~(best + self.surfaces.radius
                                    <= self.near_reach - _NEAR_MARGIN))
            if len(rest):
                idx[rest], r[rest], best[rest] = self.grid.nearest(self.surfaces,
                                                                   _rows(xy, rest))
        far = np.flatnonzero(~(best + self.surfaces.radius <= self.reach))
        if len(far) and len(far) * len(self.surfaces) <= _ALL_PAIRS:
            # every surface, compiled: where one is nearer than all others by more than float
            # noise, it is the one shapely finds; the others (near ties) are shapely's to break
            idx[far], r[far], sure = nearest_of_all(self.surfaces.arrays, _rows(xy, far), _TIE)
            far = far[~sure]
            if len(far):
                self._break_ties(xy, far, idx, r)
                return idx, r
        if len(far):
            if self._tree is None:
                self._tree = shapely.STRtree(self.surfaces.geometries())
            inp, found = self._tree.query_nearest(shapely.points(xy[far]))
            out = np.full(len(far), np.iinfo(np.int64).max)
            np.minimum.at(out, inp, found)  # ties (parts sharing a vertex): the lowest index
            idx[far] = out
            r[far], _ = self.surfaces.evaluate(xy[far], out)
        return idx, r

    def _break_ties(self, xy: np.ndarray, far: np.ndarray, idx: np.ndarray,
                    r: np.ndarray) -> None:
        """``idx[far]``, ``r[far]`` as shapely's nearest query finds them (the lowest index
        among the surfaces at the least of its distances), from shapely's distances to the
        surfaces within float noise of the nearest (:func:`_near_ties`) only; ``idx[far]``,
        ``r[far]`` hold :func:`nearest_of_all`'s answer (a surface and its ``r``) before."""
        pts = _rows(xy, far)
        point, surface = _near_ties(self.surfaces.arrays, pts, _TIE)
        sf = self.surfaces
        d, sure = geos_distances(sf.seg_a, sf.seg_b, np.asarray(sf.is_polygon, dtype=np.bool_),
                                 _rows(pts, point), surface)
        if not sure:
            if self._geoms is None:
                self._geoms = self.surfaces.geometries()
            d = shapely.distance(self._geoms[surface], shapely.points(pts[point]))
        # the pairs come by point (each point has one at least), its surfaces in order: the
        # least distance of each run, and the first surface of the run at it
        run = np.flatnonzero(np.concatenate([[True], point[1:] != point[:-1]]))
        at_low = np.flatnonzero(d == np.minimum.reduceat(d, run)[point])
        first = np.concatenate([[True], point[at_low[1:]] != point[at_low[:-1]]])
        out = surface[at_low[first]]
        # ``r`` where the nearest changes (elsewhere it is the one measured for it already)
        moved = np.flatnonzero(out != idx[far])
        if len(moved):
            idx[far[moved]] = out[moved]
            r[far[moved]] = self.surfaces.evaluate(_rows(pts, moved), out[moved])[0]


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _near_ties(surf, points: np.ndarray, tie: float) -> tuple[np.ndarray, np.ndarray]:
    """``(point, surface)`` pairs: for each of ``points``, the surfaces whose distance (eq. 2's
    ``r`` plus the radius, 0 inside a polygon: shapely's distance, up to float noise) is within
    ``tie`` of the least of them (one at least), by point, then surface."""
    n, K = len(points), len(surf.owner)
    d = np.empty(K)
    point = np.empty(n * K, np.int64)
    surface = np.empty(n * K, np.int64)
    m = 0
    for i in range(n):
        x, y = points[i, 0], points[i, 1]
        low = np.inf
        for k in range(K):  # a surface surely farther than the least so far is not measured
            d[k] = np.inf
            if not surface_beyond(surf, k, x, y, low - surf.radius):
                d[k] = max(surface_distance_at(surf, k, x, y)[0] + surf.radius, 0.0)
                low = min(low, d[k])
        for k in range(K):
            if d[k] == np.inf and not surface_beyond(surf, k, x, y, low + tie - surf.radius):
                d[k] = max(surface_distance_at(surf, k, x, y)[0] + surf.radius, 0.0)
            if d[k] <= low + tie:
                point[m], surface[m] = i, k
                m += 1
    return point[:m].copy(), surface[:m].copy()


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def geos_distances(seg_a: np.ndarray, seg_b: np.ndarray, is_polygon: np.ndarray,
                      points: np.ndarray, surface: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(d, sure)``: shapely's distance from each of ``points`` to the geometry of its
    ``surface`` (:meth:`SurfaceSet.geometries`: a polygon's ring of its padded edge starts, closed
    as shapely closes it, or a wall's segment), in GEOS's arithmetic (the least over the ring's
    segments of ``Distance::pointToSegment``); ``sure`` False where a point lies inside a polygon
    or within 1e-6 m of one (GEOS's containment test, not done here, might then answer)."""
    d = np.empty(len(points))
    sure = True
    for i in range(len(points)):
        x, y, k = points[i, 0], points[i, 1], surface[i]
        if not is_polygon[k]:
            d[i] = _geos_point_segment(x, y, seg_a[k, 0, 0], seg_a[k, 0, 1], seg_b[k, 0, 0],
                                       seg_b[k, 0, 1])
            continue
        m = seg_a.shape[1]
        closed = seg_a[k, m - 1, 0] == seg_a[k, 0, 0] and seg_a[k, m - 1, 1] == seg_a[k, 0, 1]
        best = np.inf
        inside = False
        for j in range(m - 1 if closed else m):  # ring point m (unclosed): point 0 again
            px, py = seg_a[k, j, 0], seg_a[k, j, 1]
            qx, qy = seg_a[k, (j + 1) % m, 0], seg_a[k, (j + 1) % m, 1]
            if (py > y) != (qy > y) and x < px + (y - py) * (qx - px) / (qy - py):
                inside = not inside
            best = min(best, _geos_point_segment(x, y, px, py, qx, qy))
        d[i] = best
        if inside or best <= 1e-6:
            sure = False
    return d, sure


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _geos_point_segment(x: float, y: float, ax: float, ay: float, bx: float, by: float) -> float:
    """The distance from ``(x, y)`` to the segment ``a -> b`` as GEOS's
    ``Distance::pointToSegment`` computes it, operation for operation."""
    if ax == bx and ay == by:
        return np.sqrt((x - ax) * (x - ax) + (y - ay) * (y - ay))
    r = ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / ((bx - ax) * (bx - ax)
                                                         + (by - ay) * (by - ay))
    if r <= 0.0:
        return np.sqrt((x - ax) * (x - ax) + (y - ay) * (y - ay))
    if r >= 1.0:
        return np.sqrt((x - bx) * (x - bx) + (y - by) * (y - by))
    s = ((ay - y) * (bx - ax) - (ax - x) * (by - ay)) / ((bx - ax) * (bx - ax)
                                                         + (by - ay) * (by - ay))
    return abs(s) * np.sqrt((bx - ax) * (bx - ax) + (by - ay) * (by - ay))


def _free_space(surfaces: SurfaceSet, obstacles, arena):
    r = surfaces.radius
    inner = shapely.box(*arena).buffer(-r, join_style="mitre")
    if len(obstacles) == 0:
        return inner
    return inner.difference(shapely.union_all([shapely.Polygon(v).buffer(r) for v in obstacles]))

