"""Vectorised and pickled envs."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import data_equivalence


def test_make_vec_async():
    envs = gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="async")
    try:
        obs, info = envs.reset(seed=0)
        assert obs.shape == (2, 37) and obs.dtype == np.float32
        for _ in range(20):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert reward.shape == (2,) and "clearance" in info
    finally:
        envs.close()


def test_make_vec_goal_env_sync():
    envs = gym.make_vec("FuzzyNavGoal-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    assert obs["achieved_goal"].shape == (2, 2)
    envs.step(envs.action_space.sample())
    envs.close()


def test_sb3_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # workers start fresh interpreters (forkserver): the module prefix registers the ids there
    venv = make_vec_env("fuzzy_gym:FuzzyNav-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 37)
        for _ in range(20):
            obs, rewards, dones, infos = venv.step(np.stack([venv.action_space.sample()
                                                             for _ in range(2)]))
        assert rewards.shape == (2,) and len(infos) == 2 and "distance_to_goal" in infos[0]
        assert venv.env_method("add_obstacle", [[9, 9], [10, 9], [10, 10]], indices=[0]) == [None]
    finally:
        venv.close()


def test_pickle_and_deepcopy_continue_identically():
    env = gym.make("FuzzyNav-v0", collision="penalize").unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for a in rng.uniform(-1, 1, (40, 2)).astype(np.float32):
        env.step(a)
    env.add_obstacle([[9, 9], [10, 9], [10, 10], [9, 10]])
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = rng.uniform(-1, 1, (100, 2)).astype(np.float32)
    ref = [env.step(a) for a in actions]
    for clone in clones:
        assert len(clone.obstacles) == len(env.obstacles)
        assert data_equivalence([clone.step(a) for a in actions], ref, exact=True)
