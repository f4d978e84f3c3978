"""A grid reference path length on an occupancy grid: 8-connected Dijkstra on the grid
inflated by the robot radius.

The reference a driven path on a map is compared with (``path_length / reference``). It is
computed on the cells, not on the traced polygons, so it checks the tracing too:

- a cell is *open* when its centre is at least ``radius + resolution / 2`` from the centre of
  every blocked cell (occupied, or unknown where unknown counts as occupied), the disc of the
  robot clear of each blocked cell's inscribed circle. Outside the grid counts as blocked (the
  arena's walls are the map's edges), so a cell is open only when its centre is ``radius``
  from the edge;
- the path runs from the start to the centre of its cell, between the centres of open cells
  (moves of one cell, ``resolution``, or one diagonal, ``resolution * sqrt(2)``, a diagonal
  only where both cells beside it are open: no corner is cut), and from the goal's cell's
  centre to the goal.

An 8-connected path is longer than the shortest path in the plane by up to
``1 / cos(22.5 deg) = 1.082`` (a straight line at 22.5 degrees to the axes), and by nothing
along the axes and diagonals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["open_cells", "grid_path_length", "map_reference_length", "DIAGONAL_EXCESS"]

#: the most an 8-connected path exceeds the straight line it stands for
DIAGONAL_EXCESS = 1.0 / math.cos(math.pi / 8)


def open_cells(blocked: np.ndarray, resolution: float, radius: float) -> np.ndarray:
    """The cells a disc of ``radius`` may stand on: centres at least
    ``radius + resolution / 2`` from every blocked cell's centre, and ``radius`` from the
    grid's edge. ``blocked[i, j]``: the cell in row ``i`` (y), column ``j`` (x)."""
    from scipy import ndimage

    blocked = np.asarray(blocked, dtype=bool)
    padded = np.pad(blocked, 1, constant_values=True)
    distance = ndimage.distance_transform_edt(~padded, sampling=resolution)[1:-1, 1:-1]
    return distance >= radius + resolution / 2 - 1e-9 * resolution


def _graph(free: np.ndarray, resolution: float):
    """The 8-connected graph of ``free`` cells (no corner cut), as a sparse matrix over
    ``index`` (the cell's number among the free ones, -1 elsewhere)."""
    from scipy.sparse import coo_matrix

    rows, cols = free.shape
    index = np.full(free.shape, -1, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    a_list, b_list, w_list = [], [], []
    for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
        i0, i1 = 0, rows - di
        j0, j1 = max(0, -dj), cols - max(0, dj)
        here = free[i0:i1, j0:j1]
        there = free[i0 + di:i1 + di, j0 + dj:j1 + dj]
        ok = here & there
        if di and dj:  # a diagonal: both cells beside it open
            ok &= free[i0 + di:i1 + di, j0:j1] & free[i0:i1, j0 + dj:j1 + dj]
        a_list.append(index[i0:i1, j0:j1][ok])
        b_list.append(index[i0 + di:i1 + di, j0 + dj:j1 + dj][ok])
        w_list.append(np.full(int(ok.sum()), resolution * math.hypot(di, dj)))
    n = int(free.sum())
    a, b, w = np.concatenate(a_list), np.concatenate(b_list), np.concatenate(w_list)
    return coo_matrix((w, (a, b)), shape=(n, n)).tocsr(), index


def _cell(point: Sequence[float], origin: Sequence[float], resolution: float,
          shape: tuple[int, int], what: str) -> tuple[int, int]:
    j = math.floor((float(point[0]) - float(origin[0])) / resolution)
    i = math.floor((float(point[1]) - float(origin[1])) / resolution)
    if not (0 <= i < shape[0] and 0 <= j < shape[1]):
        raise ValueError(f"{what}: ({float(point[0])}, {float(point[1])}) is outside the grid")
    return i, j


def grid_path_length(blocked: np.ndarray, resolution: float, start: Sequence[float],
                     goal: Sequence[float], radius: float,
                     origin: Sequence[float] = (0.0, 0.0)) -> float | None:
    """The grid reference from ``start`` to ``goal`` (x, y in metres; extra entries, such as a
    heading, ignored), in metres; ``None`` when no open path joins their cells (or either cell
    is not open). ``blocked[i, j]`` is the cell ``[origin + (j, i) * resolution, + resolution]``
    (row 0 at the bottom, as y grows); raises ``ValueError`` for a point off the grid."""
    from scipy.sparse.csgraph import dijkstra

    if not (resolution > 0 and radius >= 0):
        raise ValueError("resolution: must be positive and radius >= 0")
    free = open_cells(blocked, resolution, radius)
    si, sj = _cell(start, origin, resolution, free.shape, "start")
    gi, gj = _cell(goal, origin, resolution, free.shape, "goal")
    if not (free[si, sj] and free[gi, gj]):
        return None
    graph, index = _graph(free, resolution)
    dist = dijkstra(graph, directed=False, indices=int(index[si, sj]))[index[gi, gj]]
    if not math.isfinite(dist):
        return None

    def centre(i: int, j: int) -> np.ndarray:
        return np.array([origin[0] + (j + 0.5) * resolution, origin[1] + (i + 0.5) * resolution])

    ends = (np.linalg.norm(np.asarray(start[:2], float) - centre(si, sj))
            + np.linalg.norm(np.asarray(goal[:2], float) - centre(gi, gj)))
    return float(dist + ends)


def map_reference_length(occupancy, start: Sequence[float], goal: Sequence[float],
                         radius: float) -> float | None:
    """:func:`grid_path_length` on a loaded map (``fuzzy_gym.occupancy.OccupancyMap``, row 0
    at the bottom): its ``occupied`` cells blocked (the unknown ones among them, as the map
    was loaded with ``unknown="occupied"``)."""
    return grid_path_length(np.asarray(occupancy.occupied, dtype=bool), occupancy.resolution,
                            start, goal, radius, origin=tuple(occupancy.origin[:2]))
