"""Gymnasium's and SB3's env checkers, and same-seed determinism, on every registered id."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import fuzzy_gym  # noqa: F401

FUZZY_IDS = sorted(k for k in gym.envs.registry if k.startswith("FuzzyNav"))


def test_ids_found():
    assert {"FuzzyNav-v0", "FuzzyNav-Random-v0", "FuzzyNavGoal-v0"} <= set(FUZZY_IDS)


@pytest.mark.parametrize("env_id", FUZZY_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", FUZZY_IDS)
def test_sb3_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped, warn=True)
    env.close()
    assert [str(w.message) for w in caught] == []


def _rollout(env_id: str, seed: int, n: int = 200, **kwargs):
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
    out = [env.reset(seed=seed)]
    for a in actions:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    env.close()
    return out


@pytest.mark.parametrize("env_id", FUZZY_IDS)
def test_same_seed_same_episode(env_id):
    a, b = _rollout(env_id, seed=7), _rollout(env_id, seed=7)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert data_equivalence(x, y, exact=True)


def test_collisions_are_deterministic_too():
    # a 3 x 3 m box: random driving at 2 m/s keeps hitting the walls; contacts must replay exactly
    box = {"name": "box", "arena": [0, 0, 3, 3], "robot": {"radius": 0.2, "start": [1.5, 1.5, 0.0]},
           "goal": [2.5, 2.5], "obstacles": [[[0.8, 0.4], [1.2, 0.4], [1.0, 0.9]]]}
    kw = {"scenario": box, "collision": "penalize", "max_speed": 2.0}
    a, b = (_rollout("FuzzyNav-v0", seed=3, n=400, **kw),
            _rollout("FuzzyNav-v0", seed=3, n=400, **kw))
    assert sum(s[4]["collision"] for s in a if len(s) == 5) > 10
    for x, y in zip(a, b, strict=True):
        assert data_equivalence(x, y, exact=True)


def test_random_map_depends_on_seed():
    env = gym.make("FuzzyNav-Random-v0")
    env.reset(seed=1)
    first = env.unwrapped.scenario
    env.reset(seed=1)
    assert env.unwrapped.scenario == first
    env.reset(seed=2)
    assert env.unwrapped.scenario != first
    env.reset()
    env.close()
