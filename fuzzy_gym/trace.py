"""Occupied cells to polygon obstacles: the outlines of an occupancy grid.

:func:`trace_obstacles` works in four passes, each a library's:

1. **Outline** (contourpy): the filled contour of the grid (1 occupied, 0 free, a ring of
   free cells around it) over the cell centres, at :data:`LEVEL`, just below 1/2. Its
   boundary runs along the cell edges between an occupied and a free cell (0.01 cell beyond
   them) and cuts the corners of a staircase diagonally, so it holds every occupied cell's
   centre and no free cell's; two occupied cells that touch only at a corner are joined (a
   wall one cell thick drawn diagonally, as scanners leave them, stays one wall, not a row of
   specks). Each region comes with its holes (a building's walls around its rooms).
2. **Specks**: a region of less than ``min_obstacle_area`` (default 0.01 m^2, four cells at
   5 cm: a scanner's stray returns) is dropped.
3. **Simplification** (shapely, topology preserving Douglas-Peucker): a wall scanned a few
   degrees askew becomes a few straight edges instead of a staircase. The simplified boundary
   lies within ``simplify`` (default one cell, at most one) of the outline, and the outline
   within 0.8 of a cell of an occupied cell's centre; a free cell farther than 1.5 cells from
   every occupied one is 2 cells or more from them (cell centres lie on a grid), so more than
   a cell from the outline: it stays outside; an occupied cell's centre lies inside or within
   ``simplify`` of an obstacle.
4. **Holes** (shapely): a region with holes is cut by a vertical line through one of its
   holes (the median by x), recursively, until no piece has a hole. The pieces are simple
   polygons that share the cut edges, as the scenario format asks.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.polygon import orient

from fuzzy_gym.checks import is_real
from fuzzy_gym.files import shown
from fuzzy_gym.occupancy import OccupancyMap
from fuzzy_gym.scenario import ScenarioError

__all__ = ["trace_obstacles", "DEFAULT_MIN_OBSTACLE_AREA", "LEVEL", "check_trace_options",
           "fidelity"]

DEFAULT_MIN_OBSTACLE_AREA = 0.01  # m^2: specks of a scan below this are dropped
# the outline's level: just below 1/2, so that two occupied cells touching at a corner (a
# saddle, whose centre value is exactly 1/2) are joined, and 0.01 cell beyond the cell edges
LEVEL = 0.49
_SLIVER = 1e-9  # a piece of a cut below this many square cells holds no cell: dropped
_AREA_CHANGE = 0.1  # the share of a region's area its simplification may change


def check_trace_options(occ: OccupancyMap, min_obstacle_area, simplify) -> tuple[float, float]:
    """``(min_obstacle_area, simplify)`` checked (metres; ``simplify=None``: one cell), else a
    ``ScenarioError`` naming the option."""
    if not is_real(min_obstacle_area) or not math.isfinite(min_obstacle_area) \
            or min_obstacle_area < 0:
        raise ScenarioError("min_obstacle_area",
                            f"expected a number >= 0 (m^2), got {shown(min_obstacle_area)}")
    if simplify is None:
        simplify = occ.resolution
    if not is_real(simplify) or not math.isfinite(simplify) or simplify < 0:
        raise ScenarioError("simplify", f"expected a number >= 0 (m), got {shown(simplify)}")
    if simplify > occ.resolution * (1 + 1e-9):
        raise ScenarioError("simplify", f"{float(simplify):g} m is more than one cell "
                                        f"({occ.resolution:g} m): the outline would leave the "
                                        "occupied cells")
    return float(min_obstacle_area), float(simplify)


def trace_obstacles(occ: OccupancyMap, *, min_obstacle_area: float = DEFAULT_MIN_OBSTACLE_AREA,
                    simplify: float | None = None) -> list[np.ndarray]:
    """The occupied cells of ``occ`` as simple polygons ``[(n, 2) float64, ...]`` (metres,
    counter-clockwise, no repeated closing vertex), in the module docstring's four passes:
    specks below ``min_obstacle_area`` (m^2) dropped, outlines simplified within ``simplify``
    metres (``None``: one cell; 0: the unsimplified outline), holes cut away."""
    min_area, tol = check_trace_options(occ, min_obstacle_area, simplify)
    regions = _outline(occ)
    if len(regions) == 0:
        return []
    regions = regions[shapely.area(regions) >= max(min_area, 0.0)]
    if tol > 0 and len(regions):
        regions = _simplified(regions, tol)
    out = []
    sliver = _SLIVER * occ.resolution ** 2
    for region in regions:
        for piece in _without_holes(region, occ.resolution):
            if piece.area > sliver:
                out.append(_vertices(piece))
    return out


def fidelity(occ: OccupancyMap, polygons) -> tuple[np.ndarray, np.ndarray]:
    """The cells where ``polygons`` break the fidelity rule, as ``(row, col)`` arrays ``(k, 2)``
    (row 0 at the bottom): ``uncovered``, the occupied cells whose centre lies neither inside
    an obstacle nor within one cell of one; ``covered``, the free cells farther than 1.5 cells
    from every occupied cell (no occupied cell among their 8 neighbours) whose centre lies
    inside an obstacle. Both are empty for a faithful tracing (specks dropped aside)."""
    xs, ys = occ.cell_centres()
    shapes = [Polygon(v) for v in polygons]
    union = shapely.union_all(shapes) if shapes else Polygon()
    shapely.prepare(union)
    cells = np.argwhere(occ.occupied)
    inside = shapely.contains_xy(union, xs[cells[:, 1]], ys[cells[:, 0]])
    out = cells[~inside]
    if len(out) and shapes:
        d = shapely.distance(union, shapely.points(xs[out[:, 1]], ys[out[:, 0]]))
        out = out[d > occ.resolution * (1 + 1e-9)]
    rows, cols = occ.occupied.shape
    near = np.zeros((rows + 2, cols + 2), dtype=bool)  # an occupied cell among the 3 x 3
    for di in range(3):
        for dj in range(3):
            near[di:di + rows, dj:dj + cols] |= occ.occupied
    far = np.argwhere(~near[1:-1, 1:-1])
    covered = far[shapely.contains_xy(union, xs[far[:, 1]], ys[far[:, 0]])]
    return out, covered


def _simplified(regions: np.ndarray, tol: float) -> np.ndarray:
    """``regions`` simplified within ``tol``; a region whose area the simplification changes by
    more than :data:`_AREA_CHANGE` (a wall thinner than ``tol`` would collapse into a wedge) is
    simplified again at half the tolerance, then a quarter, else kept as it is, as is one the
    simplification would leave invalid."""
    out = regions.copy()
    todo = np.arange(len(regions))
    area = shapely.area(regions)
    for t in (tol, tol / 2, tol / 4):
        simple = shapely.simplify(regions[todo], t, preserve_topology=True)
        ok = (shapely.is_valid(simple) & ~shapely.is_empty(simple)
              & (np.abs(shapely.area(simple) - area[todo]) <= _AREA_CHANGE * area[todo]))
        out[todo[ok]] = simple[ok]
        todo = todo[~ok]
        if not len(todo):
            break
    return out


def _outline(occ: OccupancyMap) -> np.ndarray:
    """The filled contour at 1/2 of the occupied grid as shapely polygons (with holes)."""
    import contourpy  # a dependency of matplotlib

    rows, cols = occ.occupied.shape
    z = np.zeros((rows + 2, cols + 2), dtype=np.float64)  # a ring of free cells around the map
    z[1:-1, 1:-1] = occ.occupied
    res, (ox, oy) = occ.resolution, occ.origin[:2]
    x = ox + (np.arange(cols + 2) - 0.5) * res
    y = oy + (np.arange(rows + 2) - 0.5) * res
    gen = contourpy.contour_generator(x, y, z, name="serial", fill_type="OuterOffset",
                                      corner_mask=False)
    points, offsets = gen.filled(LEVEL, 2.0)
    polys = []
    x0, y0, x1, y1 = occ.extent
    for pts, offs in zip(points, offsets, strict=True):
        pts = np.clip(pts, (x0, y0), (x1, y1))  # the 0.01 cell beyond the map's edge: onto it
        rings = [pts[a:b] for a, b in zip(offs[:-1], offs[1:], strict=True)]
        polys.append(Polygon(rings[0], rings[1:]))
    return np.array(polys, dtype=object)


def _without_holes(region, resolution: float) -> list[Polygon]:
    """``region`` (a polygon, or a collection of them) cut into simple polygons: a piece with
    holes is split by a line through a point inside its median hole (by x), vertical or
    horizontal, whichever crosses less of the piece (a cut across a wall, not along it), just
    off the grid's lines, until no piece has holes."""
    out, todo = [], _polygons(region)
    while todo:
        p = todo.pop()
        if not p.interiors:
            out.append(p)
            continue
        inside = sorted((Polygon(h).representative_point() for h in p.interiors),
                        key=lambda q: q.x)
        q = inside[len(inside) // 2]
        x0, y0, x1, y1 = p.bounds
        pad = 1.0 + (x1 - x0) + (y1 - y0)
        step = 0.1 * resolution
        cx, cy = _off_grid(p, q.x, q.y, step, 0), _off_grid(p, q.x, q.y, 0, step)
        vertical = LineString([(cx, y0 - pad), (cx, y1 + pad)])
        horizontal = LineString([(x0 - pad, cy), (x1 + pad, cy)])
        if p.intersection(vertical).length <= p.intersection(horizontal).length:
            halves = (box(x0 - pad, y0 - pad, cx, y1 + pad), box(cx, y0 - pad, x1 + pad, y1 + pad))
        else:
            halves = (box(x0 - pad, y0 - pad, x1 + pad, cy), box(x0 - pad, cy, x1 + pad, y1 + pad))
        for half in halves:
            todo.extend(_polygons(p.intersection(half)))
    return out


def _off_grid(p: Polygon, x: float, y: float, dx: float, dy: float) -> float:
    """The coordinate of a cut through ``(x, y)`` (inside a hole of ``p``), moved by ``(dx,
    dy)`` off the lattice of the outline's vertices where that stays inside the hole."""
    inside = _in_some_hole(p, x + dx, y + dy)
    return (x + dx if inside else x) if dx else (y + dy if inside else y)


def _in_some_hole(p: Polygon, x: float, y: float) -> bool:
    pt = Point(x, y)
    return any(Polygon(h).contains(pt) for h in p.interiors)


def _polygons(geom) -> list[Polygon]:
    """The polygons of a geometry (a polygon, a multipolygon, a collection), empty ones left."""
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for part in getattr(geom, "geoms", []) for g in _polygons(part)]


def _vertices(p: Polygon) -> np.ndarray:
    """The exterior of ``p`` counter-clockwise, without its closing vertex and without a vertex
    on a straight line between its neighbours."""
    ring = orient(p, 1.0)
    v = np.asarray(ring.exterior.coords)[:-1]
    prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
    cross = (v[:, 0] - prev[:, 0]) * (nxt[:, 1] - prev[:, 1]) - \
        (v[:, 1] - prev[:, 1]) * (nxt[:, 0] - prev[:, 0])
    keep = np.abs(cross) > 1e-12 * max(1.0, float(np.abs(v).max())) ** 2
    return np.ascontiguousarray(v[keep]) if keep.sum() >= 3 else np.ascontiguousarray(v)
