"""The planner's size limits, and its memory bounded by the map's content, not its area."""

import numpy as np
import pytest

import fuzzy_gym.fuzzy.planner as planner_module
from fuzzy_gym import FuzzyParams, FuzzyPlanner, ScenarioError, generate_scenario, load_scenario
from fuzzy_gym.fuzzy.limits import MAX_BOUNDARY_SAMPLES, boundary_samples, check_planner_size


def test_an_arena_beyond_the_area_limit_is_refused_before_any_work():
    # this arena took 33 s and 7.3 GB before it was refused
    with pytest.raises(ScenarioError, match=r"^arena: 1,000,000 m\^2 is more than the fuzzy "
                                            r"planner's limit of 250,000 m\^2 .*4,000,000 cells"):
        FuzzyPlanner([], (0, 0, 1000, 1000), (990, 990), 0.2)
    check_planner_size((0, 0, 500, 500), [], 0.1)  # the limit itself is accepted
    with pytest.raises(ScenarioError, match="^arena"):
        check_planner_size((0, 0, 500, 500.01), [], 0.1)


def test_boundary_samples_count_the_walls_and_the_obstacles():
    square = [[1, 1], [3, 1], [3, 3], [1, 3]]  # perimeter 8 m
    assert boundary_samples((0, 0, 20, 10), [], 0.1) == 600 + 4
    assert boundary_samples((0, 0, 20, 10), [square], 0.1) == 600 + 4 + 80 + 4


def test_the_size_check_returns_the_obstacles_share_for_the_next_check():
    square = [[1, 1], [3, 1], [3, 3], [1, 3]]  # perimeter 8 m: 80 samples at 0.1 m, 4 vertices
    share = check_planner_size((0, 0, 20, 10), [square], 0.1)
    assert share == pytest.approx(84.0, abs=1e-9)
    moved = [[x + 5, y] for x, y in square]
    both = check_planner_size((0, 0, 20, 10), [square, moved], 0.1, added=1, known=(1, share))
    assert both == pytest.approx(168.0, abs=1e-9)


def test_the_share_of_earlier_obstacles_refuses_exactly_what_the_count_refuses():
    """At the cap, the check that takes the earlier obstacles' share (``known``) refuses a
    bar exactly when the count is over the cap, with the count's message: the share only
    spares the count where the map is far below it."""
    arena, spacing = (0, 0, 20, 10), 0.001  # walls: 60,004 samples
    first = [[[1, 1], [2, 1], [2, 2], [1, 2]], [[4, 4], [5, 4], [5, 5.5], [4, 5.5]]]
    share = check_planner_size(arena, first, spacing)
    assert boundary_samples(arena, first, spacing) == 60_004 + 4_004 + 5_004
    # a bar 0.5 m wide: 2,000 (0.5 + L) + 4 samples, the count at the cap for L = 14.992
    refused = 0
    for length in np.nextafter(14.992, 0) + np.r_[-1e-3, -5e-4, 0.0, 1e-12, 5e-4, 1e-3]:
        bar = [[3, 7], [3 + length, 7], [3 + length, 7.5], [3, 7.5]]
        n = boundary_samples(arena, [*first, bar], spacing)
        assert abs(n - MAX_BOUNDARY_SAMPLES) <= 2
        if n > MAX_BOUNDARY_SAMPLES:
            refused += 1
            with pytest.raises(ScenarioError, match=rf"^obstacle: .* need {n:,} boundary "):
                check_planner_size(arena, [*first, bar], spacing, added=1, known=(2, share))
        else:
            got = check_planner_size(arena, [*first, bar], spacing, added=1, known=(2, share))
            assert got == pytest.approx(n - 60_004, abs=1.0)
    assert 0 < refused < 6  # both sides of the cap were tried


def test_too_many_boundary_samples_are_refused_by_the_planner_and_by_add_obstacle():
    with pytest.raises(ScenarioError, match=r"^obstacles: the walls and obstacles need 120,004 "
                                            r"boundary samples at 0.01 m spacing, more than the "
                                            r"fuzzy planner's limit of 100,000"):
        FuzzyPlanner([], (0, 0, 300, 300), (150, 150), 0.2, FuzzyParams(spacing=0.01))
    p = FuzzyPlanner([], (0, 0, 20, 20), (19.5, 19.5), 0.04)  # spacing 0.02 m: 4,004 samples
    # a comb of 70 teeth 16.8 m tall: about 2,350 m of boundary, 117,000 samples
    comb = [[1.0, 1.0], [15.0, 1.0]]
    for k in reversed(range(70)):
        x = 1.0 + 0.2 * k
        comb += ([[x + 0.1, 18.0], [x, 18.0]] if k == 69
                 else [[x + 0.2, 1.2], [x + 0.1, 1.2], [x + 0.1, 18.0], [x, 18.0]])
    comb[2:4] = [[15.0, 1.2], [14.9, 1.2]]  # the base's right end
    assert boundary_samples(p.arena, [comb], p.spacing) > MAX_BOUNDARY_SAMPLES
    with pytest.raises(ScenarioError, match=r"^obstacle: the walls and obstacles need"):
        p.add_obstacle(comb)
    assert p.obstacles == []  # refused before anything changed


@pytest.mark.parametrize("scenario", ["indoor", "clutter_a", 3])
def test_the_branch_index_cell_does_not_change_the_field(monkeypatch, scenario):
    """A cell lists every crisp segment within reach of any of its points, so a larger cell (the
    bound on memory for open maps) only adds segments the field skips: the same field bit for
    bit."""
    s = (load_scenario(scenario) if isinstance(scenario, str)
         else generate_scenario(scenario, n_obstacles=30))
    rng = np.random.default_rng(0)
    points = rng.uniform(s.arena[:2], s.arena[2:], (3000, 2))
    default = FuzzyPlanner.from_scenario(s)
    monkeypatch.setattr(planner_module, "REACH_CELLS", 0.5)  # cells of twice the reach
    coarse = FuzzyPlanner.from_scenario(s)
    np.testing.assert_array_equal(coarse.velocity(points), default.velocity(points))
    want = default.rule_weights(points)
    for rule, got in coarse.rule_weights(points).items():
        np.testing.assert_array_equal(got, want[rule])
    assert coarse.guide(points[:500])[0].tolist() == default.guide(points[:500])[0].tolist()


def _squares(n, at=2.0, spacing=2.0):
    return [[[x, y], [x + 0.5, y], [x + 0.5, y + 0.5], [x, y + 0.5]]
            for x, y in ((at + spacing * (k % 8), at + spacing * (k // 8)) for k in range(n))]


def test_obstacles_clustered_in_a_large_open_arena_are_refused():
    """The largest clearance (85 m) sets the surface grid's reach: 80 squares in the middle of a
    300 m arena each reach about 147,000 of its 360,000 cells (22.6 million pairs, from 100
    obstacles in a corner, took 8.7 s and 1.7 GB)."""
    with pytest.raises(ScenarioError, match=r"^obstacles: the planner's surface grid would weigh "
                                            r"[\d,]+ \(cell, surface\) pairs, more than its limit "
                                            r"of 10,000,000"):
        FuzzyPlanner(_squares(80, at=140.0), (0, 0, 300, 300), (290, 290), 0.2)


def test_a_refused_add_obstacle_leaves_the_planner_as_it_was(monkeypatch):
    import fuzzy_gym.fuzzy.limits as limits

    p = FuzzyPlanner(_squares(4), (0, 0, 20, 20), (18, 18), 0.2)
    points = np.random.default_rng(0).uniform(0.5, 19.5, (500, 2))
    before = p.velocity(points)
    monkeypatch.setattr(limits, "MAX_GRID_PAIRS", 1000)  # refused after the crisp graph is rebuilt
    with pytest.raises(ScenarioError, match=r"^obstacle: the planner's surface grid"):
        p.add_obstacle([[10, 10], [12, 10], [12, 12], [10, 12]])
    assert len(p.obstacles) == 4 and len(p.surfaces) == 8
    np.testing.assert_array_equal(p.velocity(points), before)
