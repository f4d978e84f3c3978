"""Visibility-graph oracle: lengths known from the geometry, and the policy in the env."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from agents.oracle import OracleParams, OraclePolicy, optimal_length, shortest_path
from fuzzy_gym import load_scenario

R_ROBOT = 0.2


def _scenario(obstacles=(), start=(5.0, 5.0), goal=(15.0, 15.0)):
    return load_scenario(
        {
            "name": "hand",
            "arena": [0, 0, 20, 20],
            "robot": {"radius": R_ROBOT, "start": [start[0], start[1], 0.0]},
            "goal": list(goal),
            "obstacles": [list(map(list, o)) for o in obstacles],
        }
    )


SQUARE = [(9, 9), (11, 9), (11, 11), (9, 11)]


def test_empty_arena_is_the_straight_line():
    s = _scenario(start=(1.0, 1.0), goal=(19.0, 12.0))
    assert optimal_length(s) == pytest.approx(math.hypot(18.0, 11.0), abs=1e-6)
    path = shortest_path(s)
    assert path.shape == (2, 2)
    np.testing.assert_allclose(path[0], [1, 1])
    np.testing.assert_allclose(path[-1], [19, 12])


def test_square_detour_touches_the_mitred_corner_exactly():
    # start (5,5), goal (15,15); the square [9,11]^2 blocks the diagonal. With a mitre
    # inflation by R = r + margin the C-obstacle is the square [9-R, 11+R]^2, and the
    # shortest path is two segments through its top-left corner (9-R, 11+R) (or, by
    # symmetry, the bottom-right one (11+R, 9-R): same length).
    params = OracleParams(join="mitre")
    R = R_ROBOT + params.margin
    corner = np.array([9 - R, 11 + R])
    expected = np.linalg.norm(corner - [5, 5]) + np.linalg.norm([15, 15] - corner)
    s = _scenario([SQUARE])
    assert optimal_length(s, params=params) == pytest.approx(expected, abs=1e-6)
    path = shortest_path(s, params=params)
    assert len(path) == 3
    assert min(np.linalg.norm(path[1] - corner), np.linalg.norm(path[1] - corner[::-1])) < 1e-6


def _tangent_arc_length(p, g, c, rho):
    """Shortest path from p to g bending round a disc of radius rho at c (tangent, arc, tangent).

    The path wraps the side of the disc away from the angle pcg (theta, < pi):
    the arc spans 2 pi - theta minus the two tangent angles acos(rho / d).
    """
    p, g, c = map(np.asarray, (p, g, c))
    dp, dg = np.linalg.norm(p - c), np.linalg.norm(g - c)
    cos_theta = np.dot(p - c, g - c) / (dp * dg)
    theta = math.acos(np.clip(cos_theta, -1, 1))
    arc = 2 * math.pi - theta - math.acos(rho / dp) - math.acos(rho / dg)
    assert arc > 0
    return math.sqrt(dp**2 - rho**2) + math.sqrt(dg**2 - rho**2) + rho * arc


def test_square_detour_with_round_inflation_is_within_the_polygonisation_bounds():
    # The round buffer's vertices lie on the exact corner arc of radius R around (9, 11),
    # so the inflated polygon lies between the discs of radius R cos(pi / (4 q)) and R:
    # the shortest path around it lies between the tangent-arc-tangent lengths of both.
    # (The tangent points, at 148 and 122 degrees round (9, 11), lie on the corner's
    # arc, between the square's left and top sides, so the disc model is exact there.)
    params = OracleParams(join="round", quad_segs=4)
    R = R_ROBOT + params.margin
    delta = math.pi / (4 * params.quad_segs)
    lo = _tangent_arc_length((5, 5), (15, 15), (9, 11), R * math.cos(delta))
    hi = _tangent_arc_length((5, 5), (15, 15), (9, 11), R)
    got = optimal_length(_scenario([SQUARE]), params=params)
    assert lo - 1e-6 <= got <= hi + 1e-6
    assert hi - lo < 0.01


def test_path_keeps_the_clearance_and_starts_where_asked():
    s = load_scenario("default")
    params = OracleParams()
    path = shortest_path(s, params=params)
    line = LineString(path)
    clear = min(Polygon(o).distance(line) for o in s.obstacles)
    # chords of the round inflation cut in by at most R (1 - cos(pi / (4 q)))
    assert clear >= (R_ROBOT + params.margin) * math.cos(math.pi / (4 * params.quad_segs)) - 1e-6
    other = shortest_path(s, start=(3.0, 10.0))
    np.testing.assert_allclose(other[0], [3.0, 10.0])
    np.testing.assert_allclose(other[-1], s.goal)


def test_u_trap_path_goes_around_the_pocket():
    s = load_scenario("u_trap")
    length = optimal_length(s)
    assert length > np.linalg.norm(np.subtract(s.goal, s.start[:2])) + 2.0
    path = shortest_path(s)
    assert max(abs(path[:, 1] - 10.0)) > 4.0  # passes above or below the U (y in [6, 14])


def test_added_obstacle_changes_the_path():
    s = _scenario(start=(2.0, 10.0), goal=(18.0, 10.0))
    straight = optimal_length(s)
    wall = np.array([[9.0, 5.0], [11.0, 5.0], [11.0, 15.0], [9.0, 15.0]])
    detour = optimal_length(s, obstacles=[wall])
    assert detour > straight + 1.0


@pytest.mark.parametrize("name", ["default", "u_trap"])
def test_oracle_policy_reaches_the_goal_without_collision(name):
    from fuzzy_gym.envs.nav_env import FuzzyNavEnv

    env = FuzzyNavEnv(scenario=name)
    agent = OraclePolicy(env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    contacts = 0
    for _ in range(env.unwrapped.scenario.max_steps):
        action, _ = agent.predict(obs)
        assert action.shape == (2,) and action.dtype == np.float32
        obs, _, terminated, truncated, info = env.step(action)
        contacts += info["collision"]
        if terminated or truncated:
            break
    assert info["is_success"]
    assert contacts == 0


def test_oracle_replans_when_an_obstacle_is_added():
    from fuzzy_gym.envs.nav_env import FuzzyNavEnv

    env = FuzzyNavEnv(scenario=_scenario(start=(2.0, 10.0), goal=(18.0, 10.0)))
    agent = OraclePolicy(env)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    contacts, steps = 0, 0
    while True:
        if steps == 10:  # a wall across the straight line, well ahead of the robot
            env.unwrapped.add_obstacle([[9, 5], [11, 5], [11, 15], [9, 15]])
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        contacts += info["collision"]
        if terminated or truncated:
            break
    assert info["is_success"] and contacts == 0
    assert np.max(np.abs(agent.path[:, 1] - 10.0)) > 5.0  # the new path goes round the wall


def _dijkstra_on_every_visible_pair(vg, start, goal):
    """The reference: Dijkstra over every pair of free-space vertices (and start and goal) whose
    segment the free space covers, no bitangent filter, no A*."""
    import networkx as nx
    import shapely

    pts = np.r_[vg.nodes, [start], [goal]]
    i, j = np.triu_indices(len(pts), k=1)
    ok = shapely.covers(vg.free_test, shapely.linestrings(np.stack([pts[i], pts[j]], axis=1)))
    g = nx.Graph()
    g.add_weighted_edges_from(zip(i[ok].tolist(), j[ok].tolist(),
                                  np.linalg.norm(pts[i[ok]] - pts[j[ok]], axis=1).tolist(),
                                  strict=True))
    try:
        return nx.dijkstra_path_length(g, len(pts) - 2, len(pts) - 1)
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return None


@pytest.mark.parametrize("name", ["u_trap", "nested_trap", "clutter_b", "goal_in_pocket"])
def test_a_star_finds_the_shortest_path_of_the_full_visibility_graph(name):
    from agents.oracle import VisibilityGraph

    s = load_scenario(name)
    vg = VisibilityGraph(s.arena, s.obstacles, s.robot_radius + OracleParams().margin)
    rng = np.random.default_rng(1)
    starts = [s.start[:2], *rng.uniform(s.arena[:2], s.arena[2:], (6, 2))]
    checked = 0
    for start in starts:
        if not vg.free_test.covers(Point(start)):
            continue
        path = vg.shortest_path(start, s.goal)
        want = _dijkstra_on_every_visible_pair(vg, start, s.goal)
        got = None if path is None else float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        assert (got is None) == (want is None)
        if want is not None:
            assert got == pytest.approx(want, abs=1e-9)
            checked += 1
    assert checked >= 3


def test_oracle_memory_on_500_squares_is_bounded():
    """All pairs of its 10,000 vertices took 7.7 GB and 53 s; A* expands a few hundred."""
    import tracemalloc

    from agents.bench.limits import squares_map

    s = squares_map(500, seed=0)
    tracemalloc.start()
    try:
        length = optimal_length(s)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert length == pytest.approx(141.294, abs=1e-3)  # the straight diagonal is 141.14 m
    assert peak < 100e6
