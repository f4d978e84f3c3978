"""A reset to a scenario with the same obstacles but another arena or robot radius builds its
map anew: the env's per-map caches (lidar geometry, events, placements) follow the map."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_gym import load_scenario
from fuzzy_gym.envs.nav_env import FuzzyNavEnv


@pytest.mark.parametrize("change", [{"arena": (-1.0, -1.0, 20.0, 20.0)}, {"robot_radius": 0.35}])
def test_a_switched_map_runs_as_a_fresh_env(change):
    base = load_scenario("trap_appears")
    other = dataclasses.replace(base, **change)
    switched = FuzzyNavEnv(scenario=base, random_start_goal="both")
    switched.reset(seed=0)
    obs_a, _ = switched.reset(seed=1, options={"scenario": other})
    fresh = FuzzyNavEnv(scenario=other, random_start_goal="both")
    obs_b, _ = fresh.reset(seed=1)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert switched.robot_radius == fresh.robot_radius == other.robot_radius
    # the start and goal drawn in the free space of the new map (its arena, its radius)
    assert tuple(switched.scenario.start) == tuple(fresh.scenario.start)
    assert tuple(switched.scenario.goal) == tuple(fresh.scenario.goal)
    rng = np.random.default_rng(0)
    for _ in range(120):  # the event of trap_appears fires on the way
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        out_a, out_b = switched.step(action), fresh.step(action)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        assert out_a[1:4] == out_b[1:4]
        if out_a[2] or out_a[3]:
            break
    assert len(switched.obstacles) == len(fresh.obstacles)
