"""How far from a point the crisp edges it can face lie: the local reach of Rule III and the guide.

A free point ``p`` whose nearest surface is ``k`` lies in ``k``'s Voronoi cell. Going from
``p``'s foot on ``k`` along ``k``'s normal through ``p``, it meets the cell's border (the crisp
graph, eq. 11) at a ridge point ``q``; the disc of centre ``q`` and radius its clearance
``c(q)`` touches ``k`` at the foot, so it holds ``p``: ``|p - q| <= c(q)``. The crisp edges a
point faces therefore lie within the clearance of the ridge discs that cover it. The map's
largest clearance bounds that everywhere (the map-wide reach); the clearance of the discs near
the point bounds it locally, and on a building floor or in clutter that is much less than the
largest hole of the map.

The local reach is a function ``R(p)`` over the branch index's grid (:func:`node_reach`):

- at each node (cell corner) ``n``, the need ``g0(n) = 1.1 c + gr_width + 2 spacing``, with
  ``c`` the largest clearance of the ridge discs (each grown by half its piece, so that the
  discs of the piece's inner points are covered) that meet a cell with corner ``n``;
  ``gr_width + 2 spacing`` where none does (``1.1 c + gr_width + 2 spacing`` is the map-wide
  reach's formula, with the local ``c``);
- ``g``: the least node function at least ``g0`` whose values at two neighbouring nodes differ
  by at most ``cell / sqrt(2)`` (``max over m of g0(m) - |n - m|_1 cell / sqrt(2)``, two raster
  passes), capped at the map-wide reach;
- ``R(p)``: ``g`` interpolated bilinearly (:func:`reach_at`). On a cell each partial derivative
  of the interpolant is a blend of two neighbour differences over ``cell``, at most
  ``1 / sqrt(2)``, so ``|grad R| <= 1`` and the interpolant is continuous across cells: ``R``
  is 1-Lipschitz. A step of length ``h`` toward a point ``u`` within reach keeps it within
  reach, ``|p' - u| = |p - u| - h <= R(p) - h <= R(p')``: the guide's descent argument
  (:mod:`fuzzy_gym.fuzzy.guide`).

Where a point lies in a disc of clearance ``c`` the reach is at least the map-wide formula with
that ``c`` (the bilinear value is at least the least corner's), so Rule III finds the edge the
point faces as with the map-wide reach. The branch index lists per cell the segments within the
largest corner value of the cell (at least ``R`` at every point of it), so the kernels read
short lists where the clearance is small, whatever the map's largest clearance.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fuzzy_gym.fuzzy.crisp_graph import first_equal
from fuzzy_gym.fuzzy.primitives import segment_offset_len2

__all__ = ["NEED_SCALE", "node_reach", "piece_clearance", "reach_at", "reach_of_points",
           "cell_reach", "local_pairs"]

NEED_SCALE = 1.1  # the margin on the clearance of the map-wide reach, kept locally
LIPSCHITZ_STEP = math.sqrt(0.5)  # of a cell: the most two neighbouring node values may differ


def piece_clearance(surfaces, crisp, node: np.ndarray | None = None,
                    known: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``(P,)``: the clearance of each crisp piece (distance to the inflated surfaces, eq. 2): the
    largest of its two surfaces' at its two ends (a ridge lies between its two surfaces).
    ``node`` ``(2 P,)``: the pieces' starts, then their ends, numbered by exact coordinates
    (``first_equal``), where already known. A piece that ends where a piece between the same
    two surfaces starts (most of them: the pieces of a branch follow one another) has there
    the distances of that start: they are computed once. ``known``: ``(pieces, clearance)``
    of some pieces, known (the same ends and surfaces on an earlier graph): the others are
    measured, each at its two ends (the same distances)."""
    P = np.ascontiguousarray(crisp.pieces, dtype=float)
    m = len(P)
    if m == 0:
        return np.zeros(0)
    if known is not None:
        out = np.empty(m)
        rest = np.ones(m, bool)
        rest[known[0]] = False
        rest = np.flatnonzero(rest)
        out[known[0]] = known[1]
        left, right, Q = crisp.piece_left[rest], crisp.piece_right[rest], P[rest]
        r, _ = surfaces.evaluate(np.concatenate([Q[:, :2], Q[:, :2], Q[:, 2:], Q[:, 2:]]),
                                 np.concatenate([left, right, left, right]))
        out[rest] = np.maximum(r.reshape(4, -1).max(axis=0), 0.0)
        return out
    if node is None:
        node = first_equal(np.concatenate([P[:, :2], P[:, 2:]]))
    left, right = crisp.piece_left, crisp.piece_right
    starts_at = np.full(2 * m, -1, np.int64)
    starts_at[node[:m]] = np.arange(m)  # at a start's number, a piece starting there
    j = starts_at[node[m:]]
    own = np.flatnonzero((j < 0) | (left[j] != left) | (right[j] != right))
    r, _ = surfaces.evaluate(np.concatenate([P[:, :2], P[:, :2], P[own, 2:], P[own, 2:]]),
                             np.concatenate([left, right, left[own], right[own]]))
    at_start = np.maximum(r[:m], r[m: 2 * m])  # the larger of the two surfaces' (exact)
    at_end = at_start[j]  # the distances at each end's start
    at_end[own] = np.maximum(r[2 * m: 2 * m + len(own)], r[2 * m + len(own):])
    return np.maximum(np.maximum(at_start, at_end, out=at_end), 0.0, out=at_end)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _node_reach(mid: np.ndarray, radius: np.ndarray, need: np.ndarray, x0: float, y0: float,
                cell: float, nx: int, ny: int, base: float, step: float,
                cap: float) -> np.ndarray:
    """``(nx + 1) * (ny + 1)``: per node ``i * (ny + 1) + j``, the largest ``need`` of the discs
    (centre ``mid``, ``radius``) that meet a cell with that corner (the node's box of half side
    ``cell``), ``base`` where none does; then the least node function at least that whose
    neighbours differ by at most ``step`` (exact for the L1 distance between nodes: a forward
    and a backward raster pass), capped at ``cap``."""
    out = np.full((nx + 1) * (ny + 1), base)
    for d in range(len(mid)):
        mx, my, rho = mid[d, 0], mid[d, 1], radius[d]
        i_lo = max(int(math.ceil((mx - rho - x0) / cell - 1.0)), 0)
        i_hi = min(int(math.floor((mx + rho - x0) / cell + 1.0)), nx)
        j_lo = max(int(math.ceil((my - rho - y0) / cell - 1.0)), 0)
        j_hi = min(int(math.floor((my + rho - y0) / cell + 1.0)), ny)
        for i in range(i_lo, i_hi + 1):
            gx = max(abs(mx - (x0 + i * cell)) - cell, 0.0)
            for j in range(j_lo, j_hi + 1):
                gy = max(abs(my - (y0 + j * cell)) - cell, 0.0)
                if gx * gx + gy * gy <= rho * rho:
                    k = i * (ny + 1) + j
                    out[k] = max(out[k], need[d])
    m = ny + 1
    for i in range(nx + 1):
        for j in range(m):
            k = i * m + j
            if i > 0:
                out[k] = max(out[k], out[k - m] - step)
            if j > 0:
                out[k] = max(out[k], out[k - 1] - step)
    for i in range(nx, -1, -1):
        for j in range(m - 1, -1, -1):
            k = i * m + j
            if i < nx:
                out[k] = max(out[k], out[k + m] - step)
            if j < m - 1:
                out[k] = max(out[k], out[k + 1] - step)
    for k in range(len(out)):
        out[k] = min(out[k], cap)
    return out


def node_reach(crisp, clearance: np.ndarray, origin, cell: float, shape, gr_width: float,
               spacing: float, cap: float) -> np.ndarray:
    """``((nx + 1) * (ny + 1),)``: the local reach at the nodes of the grid of ``shape`` cells of
    side ``cell`` from ``origin`` (module doc), from the crisp pieces' ``clearance``
    (:func:`piece_clearance`); ``cap`` is the map-wide reach."""
    nx, ny = int(shape[0]), int(shape[1])
    P = crisp.pieces
    mid = np.ascontiguousarray(0.5 * (P[:, :2] + P[:, 2:]), dtype=float).reshape(-1, 2)
    half = 0.5 * np.hypot(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1]) if len(P) else np.zeros(0)
    base = gr_width + 2 * spacing
    return _node_reach(mid, np.ascontiguousarray(clearance + half, dtype=float),
                       np.ascontiguousarray(NEED_SCALE * clearance + base, dtype=float),
                       float(origin[0]), float(origin[1]), float(cell), nx, ny, float(base),
                       LIPSCHITZ_STEP * float(cell), float(cap))


@njit(cache=True, inline="always")
def reach_at(br, x: float, y: float) -> float:
    """``R(x, y)``: the node reach of the branch index ``br`` (fields ``x0, y0``, the reach
    grid's ``reach_cell, reach_nx, reach_ny`` and its node values ``reach``) interpolated
    bilinearly; a point beyond the grid gets its nearest border point's."""
    nx, ny = br.reach_nx, br.reach_ny
    fx = min(max((x - br.x0) / br.reach_cell, 0.0), float(nx))
    fy = min(max((y - br.y0) / br.reach_cell, 0.0), float(ny))
    i = min(int(fx), nx - 1)
    j = min(int(fy), ny - 1)
    tx, ty = fx - i, fy - j
    k = i * (ny + 1) + j
    g = br.reach
    return ((1.0 - tx) * ((1.0 - ty) * g[k] + ty * g[k + 1])
            + tx * ((1.0 - ty) * g[k + ny + 1] + ty * g[k + ny + 2]))


def reach_of_points(node: np.ndarray, origin, cell: float, shape,
                    points: np.ndarray) -> np.ndarray:
    """``(n,)``: :func:`reach_at` of ``(n, 2)`` points, in numpy (for tests and diagnostics)."""
    nx, ny = int(shape[0]), int(shape[1])
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    fx = np.clip((p[:, 0] - origin[0]) / cell, 0.0, nx)
    fy = np.clip((p[:, 1] - origin[1]) / cell, 0.0, ny)
    i = np.minimum(fx.astype(np.int64), nx - 1)
    j = np.minimum(fy.astype(np.int64), ny - 1)
    tx, ty = fx - i, fy - j
    k = i * (ny + 1) + j
    return ((1.0 - tx) * ((1.0 - ty) * node[k] + ty * node[k + 1])
            + tx * ((1.0 - ty) * node[k + ny + 1] + ty * node[k + ny + 2]))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _cell_reach(nx_: int, ny_: int, cell: float, node: np.ndarray, rcell: float, rnx: int,
                rny: int) -> np.ndarray:
    """``(nx_ * ny_,)``: per cell of side ``cell`` (the grids share their origin), the largest
    node value of the reach grid (``rcell``, ``rnx x rny`` cells, ``node``) at the corners of the
    reach cells it overlaps: at least :func:`reach_at` at every point of it."""
    out = np.empty(nx_ * ny_)
    for ix in range(nx_):
        i_lo = min(max(int(math.floor(ix * cell / rcell)), 0), rnx)
        i_hi = min(max(int(math.ceil((ix + 1) * cell / rcell)), 0), rnx)
        for iy in range(ny_):
            j_lo = min(max(int(math.floor(iy * cell / rcell)), 0), rny)
            j_hi = min(max(int(math.ceil((iy + 1) * cell / rcell)), 0), rny)
            best = 0.0
            for i in range(i_lo, i_hi + 1):
                for j in range(j_lo, j_hi + 1):
                    best = max(best, node[i * (rny + 1) + j])
            out[ix * ny_ + iy] = best
    return out


@njit(cache=True, inline="always")
def _segment_distance(x: float, y: float, ax: float, ay: float, ex: float, ey: float,
                      len2: float) -> float:
    """The distance from ``(x, y)`` to the segment ``a -> a + e`` (``len2 = max(|e|^2,
    1e-300)``): :func:`fuzzy_gym.fuzzy.surfaces.cell_near_item`'s distance to a one-segment
    item, the same operations."""
    dx, dy = segment_offset_len2(x - ax, y - ay, ex, ey, len2)
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def _cell_near_segment(cx: float, cy: float, half: float, h: float, ax: float, ay: float,
                       bx: float, by: float, ex: float, ey: float, len2: float,
                       reach: float) -> bool:
    """:func:`fuzzy_gym.fuzzy.surfaces.cell_near_item` of the cell of centre ``(cx, cy)``, half
    side ``half`` and half diagonal ``h``, and the segment ``a -> b`` (``e = b - a``, ``len2``
    as :func:`_segment_distance`): the same tests in the same order, the segment's constants
    computed once per segment rather than once per cell."""
    d = _segment_distance(cx, cy, ax, ay, ex, ey, len2)
    if d <= reach - h:
        return True
    if d > reach + h:
        return False
    if d <= h or d <= reach:
        return True
    for vx, vy in ((ax, ay), (bx, by)):  # the segment's ends to the cell box
        gx, gy = max(abs(vx - cx) - half, 0.0), max(abs(vy - cy) - half, 0.0)
        if math.sqrt(gx * gx + gy * gy) <= reach:
            return True
    for sx, sy in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):  # the cell's corners
        if _segment_distance(cx + half * sx, cy + half * sy, ax, ay, ex, ey, len2) <= reach:
            return True
    return False


def cell_reach(shape, cell: float, node: np.ndarray, rcell: float, rshape) -> np.ndarray:
    """``(nx * ny,)``: per cell of the grid of ``shape`` cells of side ``cell``, the largest
    node reach ``node`` of the reach grid (cells of ``rcell``, ``rshape``, the same origin)
    around it (:func:`_cell_reach`): the reach :func:`local_pairs` lists the cell within."""
    return _cell_reach(int(shape[0]), int(shape[1]), float(cell),
                       np.ascontiguousarray(node, dtype=float), float(rcell), int(rshape[0]),
                       int(rshape[1]))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def local_pairs(shape, origin, cell: float, seg_a: np.ndarray, seg_b: np.ndarray,
                cell_reach: np.ndarray, cap: float, same: np.ndarray, old_cells: np.ndarray,
                old_start: np.ndarray, changed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cell_index, segment_index)`` of every grid cell within its own reach ``cell_reach``
    (:func:`cell_reach`) of a segment ``seg_a[g, 0] -> seg_b[g, 0]``, by the test of
    :func:`fuzzy_gym.fuzzy.surfaces.cell_near_item` (:func:`_cell_near_segment`). The cells
    tried are those overlapping the segment's bounding box grown by ``cap`` (no node exceeds
    it); pairs come by segment, then cell, as :func:`fuzzy_gym.fuzzy.surfaces.grid_pairs`
    gives them.

    An index built before on the same grid with the same ``cap`` passes what it found:
    ``same[g]``, the segment of that index with exactly the coordinates of segment ``g`` (-1:
    none), its cells ``old_cells[old_start[m]:old_start[m + 1]]`` for its segment ``m``, and
    ``changed`` ``(nx + 1, ny + 1)``, the prefix sums of the cells whose reach differs from
    its. A segment found there whose box holds no changed cell has the cells it had: the test
    reads only the segment, the cell and the cell's reach. Without one, ``same`` is all -1.

    A cell whose centre lies within its reach less ``h`` (the half diagonal) of the segment's
    start, by more than the rounding of either distance, is in without the segment's distance
    (it is at most the start's): the test's first answer."""
    nx_, ny_ = shape
    ox, oy = origin[0], origin[1]
    half = 0.5 * cell
    h = (2.0 * half) * math.sqrt(0.5)  # the half diagonal
    n = 0
    box = np.empty((len(seg_a), 4), np.int64)
    for g in range(len(seg_a)):
        ax, ay, bx, by = seg_a[g, 0, 0], seg_a[g, 0, 1], seg_b[g, 0, 0], seg_b[g, 0, 1]
        box[g, 0] = min(max(int(math.floor((min(ax, bx) - cap - ox) / cell)), 0), nx_ - 1)
        box[g, 1] = min(max(int(math.floor((max(ax, bx) + cap - ox) / cell)), 0), nx_ - 1)
        box[g, 2] = min(max(int(math.floor((min(ay, by) - cap - oy) / cell)), 0), ny_ - 1)
        box[g, 3] = min(max(int(math.floor((max(ay, by) + cap - oy) / cell)), 0), ny_ - 1)
        n += (box[g, 1] - box[g, 0] + 1) * (box[g, 3] - box[g, 2] + 1)
    cells = np.empty(n, np.int64)
    items = np.empty(n, np.int64)
    # per cell, the squared distance from a segment's start that puts it in (-1: none); the
    # margin far above the rounding of a distance at the grid's coordinates
    margin = 1e-7 * (1.0 + cap + abs(ox) + abs(oy) + (nx_ + ny_) * cell)
    sure2 = np.empty(len(cell_reach))
    for c in range(len(cell_reach)):
        s = cell_reach[c] - h - margin
        sure2[c] = s * s if s > 0.0 else -1.0
    k = 0
    for g in range(len(seg_a)):
        i0, i1, j0, j1 = box[g, 0], box[g, 1] + 1, box[g, 2], box[g, 3] + 1
        m = same[g]
        if m >= 0 and (changed[i1, j1] - changed[i0, j1] - changed[i1, j0]
                       + changed[i0, j0]) == 0:
            for q in range(old_start[m], old_start[m + 1]):
                cells[k], items[k] = old_cells[q], g
                k += 1
            continue
        ax, ay, bx, by = seg_a[g, 0, 0], seg_a[g, 0, 1], seg_b[g, 0, 0], seg_b[g, 0, 1]
        ex, ey = bx - ax, by - ay
        len2 = max(ex * ex + ey * ey, 1e-300)
        for ix in range(i0, i1):
            cx = ox + (ix + 0.5) * cell
            for iy in range(j0, j1):
                c = ix * ny_ + iy
                cy = oy + (iy + 0.5) * cell
                if ((cx - ax) * (cx - ax) + (cy - ay) * (cy - ay) <= sure2[c]
                        or _cell_near_segment(cx, cy, half, h, ax, ay, bx, by, ex, ey, len2,
                                              cell_reach[c])):
                    cells[k], items[k] = c, g
                    k += 1
    return cells[:k], items[:k]
