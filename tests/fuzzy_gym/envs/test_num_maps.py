"""``num_maps`` and ``start_seed`` of the random-map ids, and the map cache behind them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.fuzzy_policy import FuzzyPolicy
from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.envs import TRAIN_SEED_START, TRAIN_SEED_STOP
from fuzzy_gym.mapcache import MapCache

RANDOM_IDS = ("FuzzyNav-Random-v0", "FuzzyNav-Dynamic-v0")

def _signature(scenario) -> tuple:
    return (tuple(np.round(scenario.goal, 9)),
            tuple(tuple(map(tuple, np.round(o, 9))) for o in scenario.obstacles))


@pytest.mark.parametrize("env_id", RANDOM_IDS)
def test_unset_every_reset_draws_a_training_map_by_its_seed(env_id):
    def episodes(env):
        env.reset(seed=7)
        out = []
        for k in range(3):
            if k:
                env.reset()
            u = env.unwrapped
            total = 0.0
            for t in range(20):
                _, r, terminated, truncated, _ = env.step(
                    np.array([0.5, 0.1 * (t % 3 - 1)], np.float32))
                total += r
                if terminated or truncated:
                    break
            out.append((u.map_seed, _signature(u.scenario), u.scenario.start, total))
        return out

    env = gym.make(env_id)
    first = episodes(env)
    assert len({seed for seed, *_ in first}) == 3  # a new map at every reset
    kwargs = env.unwrapped.map_kwargs
    for seed, signature, start, _ in first:
        assert TRAIN_SEED_START <= seed < TRAIN_SEED_STOP
        # the map is the generator's for that seed: the same obstacles, start and goal
        s = generate_scenario(seed, **kwargs)
        assert signature == _signature(s) and start == s.start
    assert env.unwrapped.map_cache is None  # no map comes back: nothing is kept
    assert episodes(gym.make(env_id)) == first  # same seed, same maps, same returns


@pytest.mark.parametrize("env_id", RANDOM_IDS)
def test_n_maps_are_the_seeds_start_to_start_plus_n(env_id):
    env = gym.make(env_id, num_maps=4, start_seed=30)
    env.reset(seed=0)
    seeds, maps = [], set()
    for _ in range(60):
        env.reset()
        seeds.append(env.unwrapped.map_seed)
        maps.add(_signature(env.unwrapped.scenario))
    assert set(seeds) == {30, 31, 32, 33}
    assert len(maps) == 4
    kwargs = env.unwrapped.map_kwargs
    assert maps == {_signature(generate_scenario(s, **kwargs)) for s in range(30, 34)}
    # each map is built once and then taken from the cache: the same object
    by_seed = {}
    for _ in range(20):
        env.reset()
        by_seed.setdefault(env.unwrapped.map_seed, set()).add(id(env.unwrapped.scenario))
    assert all(len(ids) == 1 for ids in by_seed.values())


def test_one_map_and_the_default_start():
    env = gym.make("FuzzyNav-Random-v0", num_maps=1)
    for seed in range(3):
        env.reset(seed=seed)
        assert env.unwrapped.map_seed == TRAIN_SEED_START
    assert (_signature(env.unwrapped.scenario)
            == _signature(generate_scenario(TRAIN_SEED_START)))


def test_same_seed_same_sequence():
    def sequence(seed):
        env = gym.make("FuzzyNav-Random-v0", num_maps=10, start_seed=5)
        env.reset(seed=seed)
        out = [env.unwrapped.map_seed]
        for _ in range(15):
            env.reset()
            out.append(env.unwrapped.map_seed)
        return out

    a = sequence(3)
    assert a == sequence(3)
    assert a != sequence(4)
    assert min(a) >= 5 and max(a) <= 14


@pytest.mark.parametrize(("kwargs", "error", "name"), [
    ({"num_maps": 0}, ValueError, "num_maps"),
    ({"num_maps": -3}, ValueError, "num_maps"),
    ({"num_maps": 2.0}, TypeError, "num_maps"),
    ({"num_maps": True}, TypeError, "num_maps"),
    ({"num_maps": "5"}, TypeError, "num_maps"),
    ({"num_maps": 5, "start_seed": -1}, ValueError, "start_seed"),
    ({"num_maps": 5, "start_seed": 1.5}, TypeError, "start_seed"),
    ({"start_seed": 3}, ValueError, "start_seed"),
    ({"num_maps": 5, "map_cache": {}}, TypeError, "map_cache"),
])
def test_bad_values_are_refused_by_name(kwargs, error, name):
    with pytest.raises(error, match=f"^{name}:"):
        gym.make("FuzzyNav-Random-v0", **kwargs)


def test_num_maps_needs_random_maps():
    with pytest.raises(ValueError, match="^num_maps: only used with random_map"):
        gym.make("FuzzyNav-v0", num_maps=3)


def test_the_cache_is_bounded_least_recently_used_first():
    cache = MapCache(2)
    built = []

    def build(k):
        built.append(k)
        return k * 10

    assert cache.get("a", lambda: build(1)) == 10
    assert cache.get("b", lambda: build(2)) == 20
    assert cache.get("a", lambda: build(99)) == 10  # a hit: "a" is now the most recent
    assert cache.get("c", lambda: build(3)) == 30  # "b" goes
    assert len(cache) == 2 and "a" in cache and "c" in cache and "b" not in cache
    assert cache.get("b", lambda: build(4)) == 40
    assert built == [1, 2, 3, 4]
    assert (cache.hits, cache.misses) == (1, 4)
    with pytest.raises(ValueError, match="^maxsize:"):
        MapCache(0)


def test_the_env_cache_holds_at_most_its_size():
    cache = MapCache(5)
    env = gym.make("FuzzyNav-Random-v0", num_maps=6, map_cache=cache)
    env.reset(seed=0)
    for _ in range(30):
        env.reset()
        assert len(cache) <= 5
    assert env.unwrapped.map_cache is cache


def _episode(env, seed=None):
    policy = FuzzyPolicy(env)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    actions, info = [], {}
    for _ in range(env.unwrapped.scenario.max_steps):
        action, _ = policy.predict(obs)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return np.array(actions), info, policy


def test_a_cached_planner_drives_as_a_cold_build_and_is_never_extended():
    # a map whose events add walls during the episode: the follower extends its planner
    cache = MapCache()
    env = gym.make("FuzzyNav-Dynamic-v0", num_maps=1, start_seed=3, map_cache=cache)
    cold, cold_info, policy = _episode(env, seed=0)
    assert cold_info["is_success"]
    scenario = env.unwrapped.scenario
    assert len(env.unwrapped.obstacles) > len(scenario.obstacles)  # walls were added
    assert len(policy.planner.obstacles) == len(env.unwrapped.obstacles)
    misses = cache.misses
    warm, warm_info, _ = _episode(env)  # the same map again: every build is a hit
    assert cache.misses == misses
    assert warm_info["is_success"] and len(warm) == len(cold)
    np.testing.assert_array_equal(warm, cold)
    # a new env and cache: the same actions
    other, _, _ = _episode(gym.make("FuzzyNav-Dynamic-v0", num_maps=1, start_seed=3), seed=0)
    np.testing.assert_array_equal(other, cold)
    # the cached planner is the map's own, as a planner built on it now; those with the
    # events' walls are copies, one per wall added
    planners = [cache.get(k, None) for k in cache.keys() if k[0] == "planner"]
    added = [cache.get(k, None) for k in cache.keys() if k[0] == "added"]
    assert len(planners) == 1
    walls = len(env.unwrapped.obstacles) - len(scenario.obstacles)
    assert sorted(len(p.obstacles) for p in added) == [
        len(scenario.obstacles) + k for k in range(1, walls + 1)]
    assert any(policy.planner is p for p in added)  # the extended planner is held
    assert len(planners[0].obstacles) == len(scenario.obstacles)
    fresh = FuzzyPlanner(scenario.obstacles, scenario.arena, scenario.goal,
                         scenario.robot_radius, planners[0].params)
    pts = np.array([scenario.start[:2], [10.0, 10.0], [4.0, 15.0]])
    np.testing.assert_array_equal(planners[0].velocity(pts), fresh.velocity(pts))


def test_envs_sharing_a_cache_build_each_map_once():
    cache = MapCache()
    a = gym.make("FuzzyNav-Random-v0", num_maps=1, start_seed=11, map_cache=cache)
    b = gym.make("FuzzyNav-Random-v0", num_maps=1, start_seed=11, map_cache=cache)
    a.reset(seed=0)
    b.reset(seed=1)
    assert a.unwrapped.scenario is b.unwrapped.scenario
    # another lidar: its own geometry, the same scenario
    c = gym.make("FuzzyNav-Random-v0", num_maps=1, start_seed=11, map_cache=cache, n_beams=8)
    c.reset(seed=2)
    assert c.unwrapped.scenario is a.unwrapped.scenario
    assert len(c.unwrapped.lidar_ranges) == 8
    assert sum(k[0] == "geometry" for k in cache.keys()) == 2


def test_an_env_own_cache_has_room_for_its_maps():
    from fuzzy_gym.mapcache import DEFAULT_MAXSIZE, ENTRIES_PER_MAP, MAX_ENV_MAXSIZE

    assert gym.make("FuzzyNav-v0").unwrapped.map_cache.maxsize == DEFAULT_MAXSIZE
    sizes = {n: gym.make("FuzzyNav-Random-v0", num_maps=n).unwrapped.map_cache.maxsize
             for n in (1, 50, 10_000)}
    assert sizes == {1: DEFAULT_MAXSIZE, 50: 50 * ENTRIES_PER_MAP, 10_000: MAX_ENV_MAXSIZE}
