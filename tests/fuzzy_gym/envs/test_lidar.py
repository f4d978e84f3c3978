"""The lidar: exact ranges, agreement with geometry.ray_cast, obstacles added at run time."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import shapely

from fuzzy_gym import generate_scenario, load_scenario
from fuzzy_gym.geometry import SegmentScene, convex_parts, point_segment_distance, ray_cast


def test_range_to_a_known_wall(make_world):
    # box face at x = 6; robot at x = 2.3 facing +x; 8 beams -> beam 0 ahead, beam 2 up (+y),
    # beam 4 back
    env = gym.make("FuzzyNav-v0", n_beams=8, lidar_range=8.0,
                   scenario=make_world([[[6, 3], [7, 3], [7, 7.5], [6, 7.5]]],
                                       start=(2.3, 5.2, 0.0)))
    obs, _ = env.reset(seed=0)
    r = env.unwrapped.lidar_ranges
    assert r[0] == pytest.approx(6.0 - 2.3, abs=1e-6)
    assert r[2] == pytest.approx(10.0 - 5.2, abs=1e-6)  # top arena wall
    assert r[4] == pytest.approx(2.3, abs=1e-6)  # left arena wall
    assert r[6] == pytest.approx(5.2, abs=1e-6)  # bottom arena wall
    assert obs[0] == pytest.approx((6.0 - 2.3) / 8.0, abs=1e-6)


def test_range_along_a_rotated_heading(make_world):
    env = gym.make("FuzzyNav-v0", n_beams=4, lidar_range=20.0,
                   scenario=make_world(start=(3.0, 4.0, np.pi / 2)))
    env.reset(seed=0)
    r = env.unwrapped.lidar_ranges
    assert r == pytest.approx([6.0, 3.0, 4.0, 7.0], abs=1e-6)  # up, left, down, right


def test_ranges_are_capped_and_normalised(make_world):
    env = gym.make("FuzzyNav-v0", n_beams=16, lidar_range=1.0, scenario=make_world())
    obs, _ = env.reset(seed=0)
    assert np.all(env.unwrapped.lidar_ranges <= 1.0)
    assert np.all((obs[:16] >= 0) & (obs[:16] <= 1))
    assert np.all(obs[:16] == 1.0)  # nothing within 1 m of (2, 5)


@pytest.mark.parametrize("name", ["default", "u_trap", "indoor", "gen30", "gen100"])
def test_scene_agrees_with_ray_cast_and_distances(name):
    if name == "gen30":
        sc = generate_scenario(1, n_obstacles=30)
    elif name == "gen100":
        sc = generate_scenario(2, n_obstacles=100, arena=(0, 0, 40, 40))
    else:
        sc = load_scenario(name)
    parts = [p for o in sc.obstacles for p in convex_parts(o)]
    angles = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    scene = SegmentScene(parts, sc.arena, angles, 5.0)
    # brute force against every edge of every convex part plus the walls
    from fuzzy_gym.geometry import arena_segments, polygon_segments

    all_edges = np.concatenate([polygon_segments(parts), arena_segments(sc.arena)])
    free = sc.free_space()
    rng = np.random.default_rng(0)
    checked = 0
    while checked < 100:
        x, y = rng.uniform(sc.arena[:2], sc.arena[2:])
        if not shapely.contains_xy(free, x, y):
            continue
        checked += 1
        h = rng.uniform(-4, 4)
        ranges, nearest = scene.scan(x, y, h)
        np.testing.assert_allclose(ranges, ray_cast(np.array([x, y]), angles + h, all_edges, 5.0),
                                   atol=1e-9)
        assert nearest == pytest.approx(
            point_segment_distance(np.array([x, y]), all_edges)[0].min(), abs=1e-9)


def test_scene_handles_a_robot_on_an_edge_line(make_world):
    # the robot centre on the line of two box edges, beams parallel to them: no division by zero
    scene = SegmentScene([np.array([[5.0, 4.0], [7.0, 4.0], [7.0, 6.0], [5.0, 6.0]])],
                         (0, 0, 10, 10), np.linspace(0, 2 * np.pi, 8, endpoint=False), 10.0)
    with np.errstate(all="raise"):
        ranges, nearest = scene.scan(2.0, 4.0, 0.0)
    assert ranges[0] == pytest.approx(3.0) and nearest == pytest.approx(2.0)  # left wall


def test_add_obstacle_is_seen_at_once(make_world):
    env = gym.make("FuzzyNav-v0", n_beams=8, lidar_range=10.0, scenario=make_world(start=(2, 5, 0)))
    env.reset(seed=0)
    assert env.unwrapped.lidar_ranges[0] == pytest.approx(8.0)
    # concave C opening away from the robot: its outer face at x = 4.5
    env.unwrapped.add_obstacle([[4.5, 4], [6, 4], [6, 4.3], [4.8, 4.3], [4.8, 5.7], [6, 5.7],
                                [6, 6], [4.5, 6]])
    assert env.unwrapped.lidar_ranges[0] == pytest.approx(2.5, abs=1e-6)
    obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert obs[0] == pytest.approx(0.25, abs=1e-6)
    env.reset()
    assert env.unwrapped.lidar_ranges[0] == pytest.approx(8.0)
