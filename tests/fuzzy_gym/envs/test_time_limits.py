"""Time limits the Gymnasium way: every id's made env has ``spec.max_episode_steps``, the step
its episodes truncate at, applied by a ``TimeLimit`` and matched by the env's own count."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym
from fuzzy_gym.envs import GOAL_EPISODE_STEPS, env_ids
from fuzzy_gym.envs.nav_env import FuzzyNavEnv

STILL = np.zeros(2, np.float32)


def _expected_limit(env_id: str) -> int:
    """The limit each id must have, read from its own definition: the bundled scenario's
    ``max_steps``, the generator's default for the random ids, the goal ids' constant."""
    if env_id.startswith("FuzzyNavGoal"):
        return GOAL_EPISODE_STEPS
    scenario = gym.spec(env_id).kwargs.get("scenario")
    if scenario is None:
        if gym.spec(env_id).kwargs.get("random_map"):
            return fuzzy_gym.generate_scenario(0).max_steps
        return fuzzy_gym.load_scenario("default").max_steps
    return fuzzy_gym.load_scenario(scenario).max_steps


def _still_episode(env, limit: int) -> tuple[int, bool, bool]:
    """Steps of a standing-still episode (at most ``limit + 1``), and how it ended."""
    env.reset(seed=0)
    for step in range(1, limit + 2):
        _, _, terminated, truncated, _ = env.step(STILL)
        if terminated or truncated:
            return step, terminated, truncated
    return limit + 1, False, False


@pytest.mark.parametrize("env_id", env_ids())
def test_every_id_says_its_limit(env_id):
    env = gym.make(env_id)
    limit = _expected_limit(env_id)
    assert env.spec.max_episode_steps == limit == env.unwrapped.max_steps
    assert isinstance(env.spec.max_episode_steps, int)
    env.close()


@pytest.mark.parametrize("env_id", env_ids())
def test_time_feature_wrapper_reads_the_true_limit(env_id):
    time_feature = pytest.importorskip("sb3_contrib.common.wrappers").TimeFeatureWrapper
    wrapped = time_feature(gym.make(env_id))
    # without a limit it would fall back to its default of 1000 steps
    assert wrapped._max_steps == _expected_limit(env_id) != 1000


def test_the_time_feature_runs_out_on_the_truncating_step():
    # a scenario's own limit through a made env, and max_steps=N: the feature (1 - t / limit)
    # reaches 0 on the very step the TimeLimit truncates, for the vector and the goal layouts
    time_feature = pytest.importorskip("sb3_contrib.common.wrappers").TimeFeatureWrapper
    assert time_feature(gym.make("FuzzyNav-v0", scenario="nested_trap"))._max_steps == 4000
    for env_id, key in (("FuzzyNav-UTrap-v0", None), ("FuzzyNavGoal-v0", "observation")):
        env = time_feature(gym.make(env_id, max_steps=12))
        obs, _ = env.reset(seed=0)
        features = [(obs if key is None else obs[key])[-1]]
        for _ in range(12):
            obs, _, terminated, truncated, _ = env.step(STILL)
            features.append((obs if key is None else obs[key])[-1])
        assert truncated and not terminated
        np.testing.assert_allclose(features, 1.0 - np.arange(13) / 12, atol=1e-6)


@pytest.mark.parametrize("env_id", ["FuzzyNav-v0", "FuzzyNavGoal-v0"])
def test_a_still_robot_is_truncated_at_the_limit(env_id):
    env = gym.make(env_id)
    limit = env.spec.max_episode_steps
    # the env's own count agrees with the TimeLimit: truncated on that step, not terminated
    assert _still_episode(env, limit) == (limit, False, True)
    bare = FuzzyNavEnv(**gym.spec(env_id).kwargs)
    assert _still_episode(bare, limit) == (limit, False, True)


def test_a_scenario_brings_its_own_limit():
    scenario = {**fuzzy_gym.load_scenario("default").to_dict(), "max_steps": 37}
    for env_id in ("FuzzyNav-v0", "FuzzyNav-UTrap-v0"):
        env = gym.make(env_id, scenario=scenario)
        assert env.spec.max_episode_steps == 37
        assert _still_episode(env, 37) == (37, False, True)
    # a bundled map through the generic id: its own limit (nested_trap: 4000, default: 2000)
    assert gym.make("FuzzyNav-v0", scenario="nested_trap").spec.max_episode_steps == 4000
    # the random ids: the generator's max_steps
    env = gym.make("FuzzyNav-Random-v0", map_kwargs={"max_steps": 25})
    assert env.spec.max_episode_steps == 25
    assert _still_episode(env, 25) == (25, False, True)


def test_max_steps_sets_the_limit_and_a_remade_spec_keeps_it():
    env = gym.make("FuzzyNav-UTrap-v0", max_steps=12)
    assert env.spec.max_episode_steps == 12
    again = gym.make(env.spec)
    assert again.spec.max_episode_steps == 12
    assert _still_episode(again, 12) == (12, False, True)
    with pytest.raises(ValueError, match="max_steps: must be >= 1"):
        gym.make("FuzzyNav-v0", max_steps=0)


def test_a_made_env_pickles_after_a_library_replaces_gymnasiums_time_limit():
    """rl-zoo3 replaces ``gymnasium.wrappers.TimeLimit`` on import; an env made afterwards
    holds the TimeLimit of the moment (as ``gym.make``'s own), so it pickles."""
    import subprocess
    import sys

    pytest.importorskip("rl_zoo3")
    code = ("import pickle, gymnasium as gym, fuzzy_gym\n"
            "import fuzzy_gym.envs.nav_env  # loaded before the replacement\n"
            "import rl_zoo3.gym_patches\n"
            "env = gym.make('FuzzyNav-v0')\n"
            "env.reset(seed=0)\n"
            "twin = pickle.loads(pickle.dumps(env))\n"
            "chain, e = [], twin\n"
            "while hasattr(e, 'env'):\n"
            "    chain.append(type(e).__name__)\n"
            "    e = e.env\n"
            "print(','.join(chain), twin.spec.max_episode_steps)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    chain, limit = out.stdout.split()
    assert "PatchedTimeLimit" in chain.split(",")
    assert int(limit) == gym.make("FuzzyNav-v0").spec.max_episode_steps
