"""The grid reference path length: 8-connected Dijkstra on the inflated grid, checked on grids
whose shortest path is known in closed form (octile distances, a gap in a wall, a corridor
just wide enough)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agents.grid_reference import (
    DIAGONAL_EXCESS,
    grid_path_length,
    map_reference_length,
    open_cells,
)

RES = 0.1
SQRT2 = math.sqrt(2.0)


def centre(i: int, j: int, origin=(0.0, 0.0)) -> tuple[float, float]:
    """The centre of cell (row i, column j)."""
    return (origin[0] + (j + 0.5) * RES, origin[1] + (i + 0.5) * RES)


def test_open_grid_is_the_octile_distance():
    blocked = np.zeros((30, 40), dtype=bool)
    length = grid_path_length(blocked, RES, centre(5, 5), centre(15, 25), radius=0.0)
    # 10 diagonal moves and 10 straight ones
    assert length == pytest.approx((10 * SQRT2 + 10) * RES, rel=1e-12)


def test_off_centre_points_add_their_way_to_the_cell_centres():
    blocked = np.zeros((10, 20), dtype=bool)
    start, goal = (0.52, 0.53), (1.47, 0.58)  # cells (5, 5) and (5, 14)
    length = grid_path_length(blocked, RES, start, goal, radius=0.0)
    ends = math.dist(start, centre(5, 5)) + math.dist(goal, centre(5, 14))
    assert length == pytest.approx(9 * RES + ends, rel=1e-12)


def test_inflation_keeps_the_centre_a_radius_from_the_edge():
    free = open_cells(np.zeros((20, 20), dtype=bool), RES, radius=0.3)
    # column j's centre is (j + 0.5) * 0.1 from the west edge: open from 0.35 on
    assert not free[10, 2] and free[10, 3] and free[10, 16] and not free[10, 17]
    assert free[3, 3] and not free[2, 10]


def test_wall_with_a_gap_goes_through_the_gap_without_cutting_its_corner():
    blocked = np.zeros((40, 60), dtype=bool)
    blocked[:, 30] = True
    blocked[18:23, 30] = False  # a gap of 5 cells, rows 18 to 22
    length = grid_path_length(blocked, RES, centre(5, 10), centre(5, 50), radius=0.0)
    # (5, 10) -> (18, 29): 13 diagonal + 6 straight; (18, 29) -> (18, 31): 2 straight (the
    # diagonal into (18, 30) would cut the wall's corner); (18, 31) -> (5, 50) as the first
    assert length == pytest.approx((26 * SQRT2 + 14) * RES, rel=1e-12)


def test_a_wall_without_a_gap_has_no_path():
    blocked = np.zeros((20, 30), dtype=bool)
    blocked[:, 15] = True
    assert grid_path_length(blocked, RES, centre(5, 5), centre(5, 25), radius=0.0) is None


@pytest.mark.parametrize(("radius", "expected"), [(0.25, 2.0), (0.26, None)])
def test_a_corridor_of_five_cells_passes_a_radius_up_to_a_quarter_metre(radius, expected):
    # rows 0-2 and 8-10 blocked, rows 3-7 free: row 5's centre is 3 cells (0.3 m) from the
    # nearest blocked centre, open while 0.3 >= radius + 0.05
    blocked = np.zeros((11, 40), dtype=bool)
    blocked[:3] = blocked[8:] = True
    length = grid_path_length(blocked, RES, centre(5, 10), centre(5, 30), radius=radius)
    if expected is None:
        assert length is None
    else:
        assert length == pytest.approx(expected, rel=1e-12)


def test_a_point_in_an_inflated_cell_has_no_reference():
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[10, 10] = True
    assert grid_path_length(blocked, RES, centre(10, 12), centre(2, 2), radius=0.2) is None


def test_a_straight_line_at_22_5_degrees_is_the_worst_case_of_the_grid():
    blocked = np.zeros((60, 120), dtype=bool)
    start, goal = centre(10, 10), centre(10 + 40, 10 + 97)  # slope 40 / 97 ~ tan(22.4 deg)
    length = grid_path_length(blocked, RES, start, goal, radius=0.0)
    assert length == pytest.approx((40 * SQRT2 + 57) * RES, rel=1e-12)
    assert 1.07 < length / math.dist(start, goal) <= DIAGONAL_EXCESS


def test_point_off_the_grid_is_refused():
    with pytest.raises(ValueError, match="goal: .* outside the grid"):
        grid_path_length(np.zeros((5, 5), dtype=bool), RES, (0.2, 0.2), (0.6, 0.2), 0.0)


def test_a_loaded_map_uses_its_occupied_cells_and_origin():
    occupied = np.zeros((30, 40), dtype=bool)
    occupied[:, 20] = True
    occupied[25:, 20] = False  # the way round: rows 25 to 29
    occ = SimpleNamespace(occupied=occupied, resolution=RES, origin=(-2.0, -1.0, 0.0))
    origin = (-2.0, -1.0)
    length = map_reference_length(occ, centre(25, 10, origin), centre(25, 30, origin), 0.0)
    assert length == pytest.approx(20 * RES, rel=1e-12)
    # (5, 10) -> (25, 19): 9 diagonal + 11 straight, 2 through the way round, and back
    assert map_reference_length(occ, centre(5, 10, origin), centre(5, 30, origin),
                                radius=0.0) == pytest.approx((18 * SQRT2 + 24) * RES, rel=1e-12)
