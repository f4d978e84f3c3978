"""The native vector env (``vectorization_mode="vector_entry_point"``): equal, bit for bit, to
Gymnasium's ``SyncVectorEnv`` of single envs with the same seeds and actions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import fuzzy_gym  # noqa: F401
from fuzzy_gym.envs import env_ids
from fuzzy_gym.envs.vector_env import FuzzyNavVectorEnv
from fuzzy_gym.envs.vector_kernels import py_hypot


def _native(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _same(got, want) -> bool:
    """``data_equivalence(exact=True)`` of two reset or step results, leaving out the
    ``TimeLimit.truncated`` key that rl-zoo3's replacement ``TimeLimit`` (where rl_zoo3 has
    been imported) adds to the single envs' info."""
    def strip(info: dict) -> dict:
        return {key: strip(v) if isinstance(v, dict) else v for key, v in info.items()
                if key not in ("TimeLimit.truncated", "_TimeLimit.truncated")}

    want = (*want[:-1], strip(want[-1]))
    return data_equivalence(tuple(got), want, exact=True)


def _forward_actions(n_steps, n_envs, seed=0):
    """Random commands, mostly forward: the robots reach walls and obstacles (contacts,
    episodes ending, resets) within a few hundred steps."""
    a = np.random.default_rng(seed).uniform(-1, 1, (n_steps, n_envs, 2)).astype(np.float32)
    a[:, :, 0] = np.abs(a[:, :, 0]) * 0.9 + 0.1
    return a


@pytest.mark.parametrize("env_id", env_ids())
def test_every_id_has_the_native_vector_env(env_id):
    venv = _native(env_id, 2)
    single = gym.make(env_id)
    try:
        assert isinstance(venv, FuzzyNavVectorEnv)
        assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        assert venv.single_observation_space == single.observation_space
        assert venv.single_action_space == single.action_space
        assert venv.action_space.shape == (2, 2)
        obs, _ = venv.reset(seed=0)
        assert venv.observation_space.contains(obs)
        obs, reward, terminated, truncated, _ = venv.step(venv.action_space.sample())
        assert venv.observation_space.contains(obs)
        assert reward.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    finally:
        venv.close()
        single.close()


CASES = [
    ("FuzzyNav-v0", {}),
    ("FuzzyNav-v0", {"collision": "penalize", "reward_type": "sparse", "max_steps": 150}),
    ("FuzzyNav-UTrap-v0", {"substeps": 1, "max_steps": 120}),
    ("FuzzyNav-Random-v0", {"num_maps": 16}),
    ("FuzzyNav-Dynamic-v0", {}),
    ("FuzzyNavGoal-v0", {}),
]


@pytest.mark.parametrize("env_id, kwargs", CASES)
def test_equal_to_single_envs_bit_for_bit(env_id, kwargs):
    """The equality rule: 8 sub-envs and 8 single envs (``SyncVectorEnv`` of ``gym.make``),
    the same seeds (``seed + k``), 500 steps of the same actions, walls hit and episodes
    reset: the same observations, rewards, ends and infos, every bit (``==`` on every
    array). The compiled path carries most steps of the first ids and never a step with a
    contact."""
    n, steps = 8, 500
    native, sync = _native(env_id, n, **kwargs), gym.make_vec(
        env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    compiled = contacts = ends = 0
    try:
        assert _same(native.reset(seed=3), sync.reset(seed=3))
        for a in _forward_actions(steps, n):
            got, want = native.step(a), sync.step(a)
            assert _same(got, want)
            fast = native.unwrapped._buf["stepped"]
            assert not (fast & got[4]["collision"]).any()  # a contact is never compiled
            compiled += int(fast.sum())
            contacts += int(got[4]["collision"].sum())
            ends += int((got[2] | got[3]).sum())
    finally:
        native.close()
        sync.close()
    assert contacts >= 3 and ends >= 3  # walls hit, episodes reset
    if env_id != "FuzzyNav-Dynamic-v0":  # events still to fire: every step in pymunk
        assert compiled > 0.45 * n * steps


def test_seed_k_gives_sub_env_k_the_single_envs_map():
    venv = _native("FuzzyNav-Random-v0", 3)
    venv.reset(seed=10)
    for k in range(3):
        single = gym.make("FuzzyNav-Random-v0").unwrapped
        single.reset(seed=10 + k)
        assert venv.unwrapped.sub_env(k).map_seed == single.map_seed
        np.testing.assert_array_equal(venv.unwrapped.robot_pose[k], single.robot_pose)
        np.testing.assert_array_equal(venv.unwrapped.goal[k], single.goal)
    assert len({venv.unwrapped.sub_env(k).map_seed for k in range(3)}) == 3
    venv.reset(seed=[12, 11, 10])  # a list: each its own
    single = gym.make("FuzzyNav-Random-v0").unwrapped
    single.reset(seed=12)
    assert venv.unwrapped.sub_env(0).map_seed == single.map_seed


def test_same_step_autoreset_as_sync():
    n = 4
    kwargs = {"autoreset_mode": AutoresetMode.SAME_STEP}
    native = _native("FuzzyNav-v0", n, **kwargs)
    sync = gym.make_vec("FuzzyNav-v0", num_envs=n, vectorization_mode="sync",
                        vector_kwargs=kwargs)
    assert native.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    ended = 0
    assert _same(native.reset(seed=0), sync.reset(seed=0))
    for a in _forward_actions(300, n, seed=2):
        got, want = native.step(a), sync.step(a)
        assert _same(got, want)
        if "final_obs" in got[4]:
            ended += int(got[4]["_final_obs"].sum())
            k = int(np.flatnonzero(got[4]["_final_obs"])[0])
            assert got[4]["final_info"]["_distance_to_goal"][k]
            assert got[4]["final_info"]["distance_to_goal"][k] > 0.0
    assert ended >= 2


def test_disabled_autoreset_needs_the_reset_mask():
    venv = _native("FuzzyNav-v0", 2, autoreset_mode="Disabled")
    venv.reset(seed=0)
    for a in _forward_actions(400, 2):
        _, _, terminated, truncated, _ = venv.step(a)
        if (terminated | truncated).any():
            break
    done = terminated | truncated
    assert done.any()
    with pytest.raises(ValueError, match="actions: a sub-env whose episode ended"):
        venv.step(np.zeros((2, 2), np.float32))
    obs, info = venv.reset(options={"reset_mask": done})
    assert info["_is_success"].tolist() == done.tolist()  # only the reset ones
    venv.step(np.zeros((2, 2), np.float32))


def test_truncates_at_the_time_limit_as_the_single_env():
    venv = _native("FuzzyNav-v0", 2, max_steps=7)
    venv.reset(seed=0)
    for t in range(1, 8):
        _, reward, terminated, truncated, _ = venv.step(np.zeros((2, 2), np.float32))
        assert truncated.tolist() == [t == 7] * 2 and not terminated.any()
    # next step: the reset (NEXT_STEP), reward 0
    _, reward, terminated, truncated, info = venv.step(np.zeros((2, 2), np.float32))
    assert reward.tolist() == [0.0, 0.0] and not (terminated | truncated).any()
    assert venv.unwrapped.sub_env(0).step_count == 0


def test_max_episode_steps_cuts_shorter_as_gym_makes_does():
    venv = FuzzyNavVectorEnv(2, max_episode_steps=5)
    single = gym.make("FuzzyNav-v0", max_episode_steps=5)
    venv.reset(seed=0)
    single.reset(seed=0)
    for t in range(1, 6):
        truncated = venv.step(np.zeros((2, 2), np.float32))[3]
        assert truncated.tolist() == [t == 5] * 2
        assert single.step(np.zeros(2, np.float32))[3] == (t == 5)


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="num_envs"):
        FuzzyNavVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        FuzzyNavVectorEnv(2, autoreset_mode="sometimes")
    venv = FuzzyNavVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \(2, 2\)"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="actions: must be finite"):
        venv.step(np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="seed: a list of 2"):
        venv.reset(seed=[1, 2, 3])
    for seed in (1.5, "12"):  # not an int, nor a list of seeds (a string is not one seed each)
        with pytest.raises(TypeError, match="seed: expected an int, a list of 2 seeds"):
            venv.reset(seed=seed)
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.zeros(2, bool)})


def test_render_draws_sub_env_zero():
    venv = _native("FuzzyNav-v0", 3, render_mode="rgb_array")
    single = gym.make("FuzzyNav-v0", render_mode="rgb_array")
    venv.reset(seed=5)
    single.reset(seed=5)
    for a in _forward_actions(20, 3):
        venv.step(a)
        single.step(a[0])
    np.testing.assert_array_equal(venv.render(), single.render())
    venv.close()
    single.close()


def test_batched_state_is_each_sub_envs():
    venv = FuzzyNavVectorEnv(4)
    venv.reset(seed=1)
    for a in _forward_actions(30, 4):
        venv.step(a)
    pose, vel = venv.robot_pose, venv.robot_velocity
    for k in range(4):
        env = venv.sub_env(k)
        np.testing.assert_array_equal(pose[k], env.robot_pose)
        assert tuple(vel[k]) == env.robot_velocity
        np.testing.assert_array_equal(venv.lidar_ranges[k], env.lidar_ranges)
    start = np.array(venv.sub_env(0).scenario.start[:2])
    moved = np.hypot(*(pose[:, :2] - start).T)
    assert (moved > 0.1).all() and (moved <= 30 * 0.1 * 1.0 + 1e-9).all()  # <= 1 m/s for 3 s


def test_py_hypot_is_cpythons():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-30, 30, (20000, 2))
    xy[:100] *= 1e-12
    import math

    for x, y in xy.tolist():
        assert py_hypot(x, y) == math.hypot(x, y)
    assert py_hypot(3.0, 4.0) == 5.0 and py_hypot(0.0, -0.0) == 0.0
