"""The goal ids: a new goal (and start) at every reset, on their map and on random maps, and a
``compute_reward`` equal to the step reward, batched as HER calls it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from .conftest import world

GOAL_IDS = ("FuzzyNavGoal-v0", "FuzzyNavGoal-Random-v0")


@pytest.mark.parametrize("env_id", GOAL_IDS)
def test_every_reset_a_new_task(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    tasks = []
    for k in range(5):
        if k:
            obs, _ = env.reset()
        assert env.observation_space.contains(obs)
        tasks.append((tuple(obs["achieved_goal"]), tuple(obs["desired_goal"])))
        np.testing.assert_array_equal(obs["desired_goal"],
                                      np.float32(env.unwrapped.goal))
    assert len({t[0] for t in tasks}) == 5 and len({t[1] for t in tasks}) == 5
    again = gym.make(env_id)
    obs, _ = again.reset(seed=0)
    assert (tuple(obs["achieved_goal"]), tuple(obs["desired_goal"])) == tasks[0]


def test_goal_id_keeps_its_map():
    env = gym.make("FuzzyNavGoal-v0")
    env.reset(seed=0)
    first = env.unwrapped.scenario
    env.reset()
    assert env.unwrapped.scenario.obstacles is first.obstacles  # same map, other task
    assert env.unwrapped.scenario.goal != first.goal


@pytest.mark.parametrize("env_id", GOAL_IDS)
def test_compute_reward_matches_the_step_reward_batched(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=1)
    compute = env.unwrapped.compute_reward
    achieved, desired, infos, rewards = [], [], [], []
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1, 1, 2).astype(np.float32))
        assert compute(obs["achieved_goal"], obs["desired_goal"], info) == reward
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(reward)
        if terminated or truncated:
            break
    # as SB3's HerReplayBuffer calls it: (k, 2) arrays and an object array of k info dicts
    out = compute(np.array(achieved), np.array(desired), np.array(infos, dtype=object))
    assert out.shape == (len(rewards),) and out.tolist() == rewards
    # relabelled with the achieved goal itself: reached
    assert compute(np.array(achieved), np.array(achieved), np.array(infos)).tolist() == [
        0.0] * len(rewards)


def test_compute_reward_reads_a_crash_where_contact_terminates():
    scenario = world([[[3, 1], [3.4, 1], [3.4, 9], [3, 9]]], start=(2, 5, 0), goal=(8, 5))
    env = gym.make("FuzzyNavGoal-v0", scenario=scenario, random_start_goal="none",
                   collision="terminate")
    obs, _ = env.reset(seed=0)
    compute = env.unwrapped.compute_reward
    infos, achieved, rewards = [], [], []
    while True:
        obs, reward, terminated, _, info = env.step(np.array([1.0, 0.0], np.float32))
        infos.append(info)
        achieved.append(obs["achieved_goal"])
        rewards.append(reward)
        if terminated:
            break
    assert info["collision"] and rewards[-1] == -1.0 - env.unwrapped.max_steps
    desired = np.tile(obs["desired_goal"], (len(rewards), 1))
    assert compute(np.array(achieved), desired, infos).tolist() == rewards
    # the crash relabelled as its own goal: reached, so no crash term
    assert compute(achieved[-1], achieved[-1], info) == 0.0
