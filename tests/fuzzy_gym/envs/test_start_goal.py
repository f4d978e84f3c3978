"""The ``start``/``goal`` reset options and ``random_start_goal``: set, checked, drawn."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from shapely.geometry import Point, Polygon

import fuzzy_gym
from fuzzy_gym.envs.placement import MIN_DISTANCE_FRACTION
from fuzzy_gym.follower import PlannerFollower
from fuzzy_gym.scenario import connected, free_space

from .conftest import world

BOX = [[4, 4], [6, 4], [6, 6], [4, 6]]
# a closed ring of walls: its inside cannot be reached from outside
RING = [[[2, 2], [8, 2], [8, 2.4], [2, 2.4]], [[2, 7.6], [8, 7.6], [8, 8], [2, 8]],
        [[2, 2.4], [2.4, 2.4], [2.4, 7.6], [2, 7.6]], [[7.6, 2.4], [8, 2.4], [8, 7.6], [7.6, 7.6]]]


def test_options_set_start_and_goal_for_that_reset():
    env = gym.make("FuzzyNav-v0", scenario=world([BOX]))
    obs, info = env.reset(seed=0, options={"start": [1.0, 1.5, math.pi / 2], "goal": [9, 9]})
    u = env.unwrapped
    np.testing.assert_allclose(u.robot_pose, [1.0, 1.5, math.pi / 2], atol=1e-9)
    np.testing.assert_allclose(u.goal, [9, 9])
    assert u.scenario.start == (1.0, 1.5, math.pi / 2) and u.scenario.goal == (9.0, 9.0)
    assert info["distance_to_goal"] == pytest.approx(math.hypot(8, 7.5))
    # the goal's bearing in the observation: (8, 7.5) from a robot facing +y, -atan2(8, 7.5)
    n = u.n_beams
    assert math.atan2(obs[n + 2], obs[n + 1]) == pytest.approx(-math.atan2(8, 7.5), abs=1e-5)
    env.reset(options={"goal": [9, 1]})
    assert tuple(u.robot_pose[:2]) == (2.0, 5.0)  # the scenario's start again
    env.reset()
    assert u.scenario.goal == (8.0, 8.0)  # options hold for their reset only


@pytest.mark.parametrize("options, match", [
    ({"start": [11, 5, 0]}, r"options\.start: point \(11, 5\) is outside the arena"),
    ({"start": [5, 5, 0]}, r"options\.start: inside obstacles\[0\], closer than the robot"),
    ({"goal": [6.1, 5]}, r"options\.goal: 0\.1 m from obstacles\[0\]"),
    ({"goal": [0.1, 5]}, r"options\.goal: within the robot radius \(0\.2\) of the arena wall"),
    ({"start": [1, 1]}, r"options\.start: expected a list of 3"),
    ({"goal": [1, float("nan")]}, r"options\.goal"),
    ({"goal": "far"}, r"options\.goal"),
])
def test_bad_options_are_refused_by_name(options, match):
    env = gym.make("FuzzyNav-v0", scenario=world([BOX]))
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_an_unreachable_goal_is_refused():
    env = gym.make("FuzzyNav-v0", scenario=world(RING, start=(1, 1, 0), goal=(9, 9)))
    with pytest.raises(ValueError, match="options: the goal cannot be reached from the start"):
        env.reset(seed=0, options={"goal": [5, 5]})


def test_fixed_scenarios_keep_their_start_and_goal():
    env = gym.make("FuzzyNav-UTrap-v0")
    env.reset(seed=0)
    base = env.unwrapped.scenario
    for seed in (1, 2):
        env.reset(seed=seed)
        assert env.unwrapped.scenario is base  # nothing drawn, the very scenario
    assert base == fuzzy_gym.load_scenario("u_trap")


def _draws(env_id, which, seed, n=6, **kw):
    env = gym.make(env_id, random_start_goal=which, **kw)
    out = []
    env.reset(seed=seed)
    for k in range(n):
        if k:
            env.reset()
        out.append((env.unwrapped.scenario.start, env.unwrapped.scenario.goal))
    return env.unwrapped, out


@pytest.mark.parametrize("which", ["start", "goal", "both"])
def test_draws_are_in_the_free_space_far_apart_reachable_and_seeded(which):
    u, draws = _draws("FuzzyNav-UTrap-v0", which, seed=3)
    s0 = fuzzy_gym.load_scenario("u_trap")
    r = s0.robot_radius
    free = free_space(s0.arena, s0.obstacles, r)
    polys = [Polygon(o) for o in s0.obstacles]
    x0, y0, x1, y1 = s0.arena
    least = MIN_DISTANCE_FRACTION * math.hypot(x1 - x0, y1 - y0)
    for start, goal in draws:
        for xy in (start[:2], goal):
            # twice the robot's clearance from every obstacle and wall
            assert min(p.distance(Point(*xy)) for p in polys) >= 2 * r - 1e-9
            assert min(xy[0] - x0, x1 - xy[0], xy[1] - y0, y1 - xy[1]) >= 2 * r - 1e-9
        assert math.dist(start[:2], goal) >= least
        assert connected(free, start[:2], goal)
        assert -math.pi <= start[2] < math.pi
    starts, goals = {d[0] for d in draws}, {d[1] for d in draws}
    assert len(starts) == (6 if which != "goal" else 1)
    assert len(goals) == (6 if which != "start" else 1)
    if which == "goal":
        assert starts == {s0.start}
    if which == "start":
        assert goals == {s0.goal}
    assert _draws("FuzzyNav-UTrap-v0", which, seed=3)[1] == draws  # same seed, same draws
    assert _draws("FuzzyNav-UTrap-v0", which, seed=4)[1] != draws


def test_an_option_wins_over_a_draw():
    env = gym.make("FuzzyNav-v0", scenario=world([BOX]), random_start_goal="both")
    env.reset(seed=0, options={"goal": [9, 9]})
    assert env.unwrapped.scenario.goal == (9.0, 9.0)
    assert env.unwrapped.scenario.start != (2.0, 5.0, 0.0)  # still drawn


def test_draws_keep_out_of_event_polygons():
    wall = [[5, 0.1], [5.4, 0.1], [5.4, 9.9], [5, 9.9]]  # closes the arena in two
    scenario = world(events=[{"add": wall, "when_near": 1.0}])
    env = gym.make("FuzzyNav-v0", scenario=scenario, random_start_goal="both")
    poly = Polygon(wall)
    env.reset(seed=0)
    for _ in range(8):
        env.reset()
        s = env.unwrapped.scenario
        for xy in (s.start[:2], s.goal):
            assert poly.distance(Point(*xy)) >= 2 * s.robot_radius - 1e-9
        # both on one side of the wall-to-be: the goal stays reachable once it appears
        assert (s.start[0] < 5) == (s.goal[0] < 5)


def test_the_planner_follower_sees_a_new_goal():
    env = gym.make("FuzzyNav-UTrap-v0", random_start_goal="goal")
    follower = PlannerFollower(env)
    goals = set()
    for seed in range(3):
        env.reset(seed=seed)
        follower.reset()
        planner = follower.sync()
        np.testing.assert_array_equal(planner.goal, env.unwrapped.goal)
        goals.add(tuple(planner.goal))
    assert len(goals) == 3


def test_the_planner_follower_keeps_its_planner_when_only_the_start_moves():
    # a new start on the same map and goal: the same planner (not built again, the env's map
    # cache not even asked), whose actions are those of a planner built afresh, bit for bit
    env = gym.make("FuzzyNav-UTrap-v0", random_start_goal="start")
    follower = PlannerFollower(env)
    env.reset(seed=0)
    follower.reset()
    planner = follower.sync()

    def no_build(obstacles):
        raise AssertionError("the planner was built again")

    for seed in (1, 2):
        env.reset(seed=seed)
        follower.reset()
        follower._planner_for = no_build
        assert follower.sync() is planner
        twin = gym.make("FuzzyNav-UTrap-v0", random_start_goal="start")  # its own map cache
        twin.reset(seed=seed)
        fresh = PlannerFollower(twin)
        assert fresh.sync() is not planner
        assert twin.unwrapped.scenario.start == env.unwrapped.scenario.start != (3.0, 10.0, 0.0)
        for _ in range(25):
            a, b = follower.act(), fresh.act()
            np.testing.assert_array_equal(a, b)
            env.step(a)
            twin.step(b)
        np.testing.assert_array_equal(env.unwrapped.robot_pose, twin.unwrapped.robot_pose)
        del follower._planner_for
    # a new goal on the same map is another task: another planner
    env.reset(seed=3, options={"goal": [17.0, 4.0]})
    follower.reset()
    assert follower.sync() is not planner
    np.testing.assert_array_equal(follower.planner.goal, [17.0, 4.0])


def test_a_draw_without_room_is_refused_not_replaced_by_the_scenarios_own():
    # a 1.2 m arena and a 0.3 m robot: the free space with twice the clearance is empty
    tiny = {"name": "tiny", "arena": [0, 0, 1.2, 1.2], "obstacles": [],
            "robot": {"start": [0.4, 0.4, 0], "radius": 0.3}, "goal": [0.8, 0.8]}
    env = gym.make("FuzzyNav-v0", scenario=tiny, random_start_goal="both")
    with pytest.raises(ValueError, match="random_start_goal: 'both'"):
        env.reset(seed=0)


@pytest.mark.parametrize("env_id, which, kw", [
    ("FuzzyNavGoal-v0", "both", {}),
    ("FuzzyNavGoal-Random-v0", "both", {}),
    ("FuzzyNav-UTrap-v0", "goal", {}),
    ("FuzzyNav-UTrap-v0", "start", {}),
])
def test_goal_distance_draws_within_the_range(env_id, which, kw):
    """``goal_distance=(1, 3)``: every drawn start-goal pair is 1 to 3 m apart (straight line),
    the point drawn is clear of the map by twice the robot radius and in the component of the
    other, the kept point is the scenario's, and a seed gives the same tasks again."""
    env = gym.make(env_id, random_start_goal=which, goal_distance=(1, 3), **kw)
    u = env.unwrapped
    tasks = []
    for seed in range(12):
        _, info = env.reset(seed=seed)
        s = u.scenario
        d = math.hypot(s.goal[0] - s.start[0], s.goal[1] - s.start[1])
        assert 1.0 <= d <= 3.0 and info["distance_to_goal"] == pytest.approx(d, abs=1e-9)
        drawn = s.goal if which != "start" else s.start[:2]
        r = s.robot_radius
        assert all(Polygon(o).distance(Point(drawn)) >= 2 * r - 1e-9 for o in s.obstacles)
        assert connected(free_space(s.arena, s.obstacles, r), s.start[:2], s.goal)
        if which == "goal":
            assert s.start == fuzzy_gym.load_scenario("u_trap").start
        tasks.append((s.start, s.goal))
    env.reset(seed=3)
    assert (u.scenario.start, u.scenario.goal) == tasks[3]


@pytest.mark.parametrize("kw, match", [
    ({"goal_distance": (3, 1)}, r"goal_distance: must be finite with 0 <= lo < hi"),
    ({"goal_distance": (-1, 1)}, r"goal_distance: must be finite with 0 <= lo < hi"),
    ({"goal_distance": (1, float("inf"))}, r"goal_distance: must be finite"),
    ({"goal_distance": 2.0}, r"goal_distance: expected \(lo, hi\)"),
    ({"goal_distance": ("a", 2)}, r"goal_distance: expected two numbers"),
    ({"goal_distance": (1, 3), "random_start_goal": "none"},
     r"goal_distance: only used with random_start_goal"),
])
def test_bad_goal_distance_is_refused_by_name(kw, match):
    with pytest.raises((TypeError, ValueError), match=match):
        gym.make("FuzzyNavGoal-v0", **kw)


def test_a_goal_distance_no_point_can_meet_is_a_clear_error():
    """30 to 40 m in a 20 m arena (diagonal 28.3 m): no pair exists, said by name at reset."""
    env = gym.make("FuzzyNavGoal-v0", goal_distance=(30, 40))
    with pytest.raises(ValueError, match=r"goal_distance: no start drawn .* 30 to 40 m"):
        env.reset(seed=0)
    env = gym.make("FuzzyNav-UTrap-v0", random_start_goal="goal", goal_distance=(30, 40))
    with pytest.raises(ValueError, match=r"goal_distance: no free point .* 30 to 40 m from"):
        env.reset(seed=0)


@pytest.mark.parametrize("hi", [1e6, 1e200])
def test_a_goal_distance_beyond_the_arena_draws_as_its_far_corner(hi):
    """An upper bound past every point of the map (1e6 m; 1e200 m, whose square overflows)
    bounds nothing: a pair at least 2 m apart is drawn, as with (2, 30) in the 20 m arena."""
    env = gym.make("FuzzyNavGoal-v0", goal_distance=(2, hi))
    for seed in range(3):
        env.reset(seed=seed)
        s = env.unwrapped.scenario
        assert 2.0 <= math.hypot(s.goal[0] - s.start[0], s.goal[1] - s.start[1]) <= 20 * 2 ** 0.5
