"""``FuzzyNavVecEnv`` as SB3 sees it: the goal env's ``Dict`` observations against SB3's
``DummyVecEnv`` of single goal envs, HER on top, the sub-envs' specs and ``close()``."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ClosedEnvironmentError
from stable_baselines3.common.vec_env import DummyVecEnv

import fuzzy_gym  # noqa: F401 (registers the ids)
from agents.vec_env import FuzzyNavVecEnv

GOAL = "FuzzyNavGoal-v0"


def _equal(a, b) -> bool:
    """Exactly equal: the same keys in the same order, the same types, arrays of the same
    dtype and every element equal."""
    if isinstance(a, dict) or isinstance(b, dict):
        return (type(a) is type(b) and list(a) == list(b)
                and all(_equal(a[k], b[k]) for k in a))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (type(a) is type(b) and a.dtype == b.dtype and a.shape == b.shape
                and np.array_equal(a, b))
    if isinstance(a, (tuple, list)):
        return (type(a) is type(b) and len(a) == len(b)
                and all(_equal(x, y) for x, y in zip(a, b, strict=True)))
    return type(a) is type(b) and a == b


def _pair(env_id, n, kwargs):
    native = FuzzyNavVecEnv.make(env_id, n, kwargs)
    dummy = DummyVecEnv([lambda: gym.make(env_id, **kwargs)] * n)
    return native, dummy


def test_goal_vec_env_equals_dummy_vec_env_of_single_goal_envs():
    """Same seeds, same actions, 300 steps with contacts, time-outs and SB3's resets: the same
    observation dicts, rewards, dones and infos (``terminal_observation`` included), exactly;
    ``compute_reward`` through ``env_method`` gives the single env's."""
    n, kwargs = 4, {"max_steps": 70}
    native, dummy = _pair(GOAL, n, kwargs)
    native.seed(11)
    dummy.seed(11)
    assert _equal(native.reset(), dummy.reset())
    assert _equal(native.reset_infos, dummy.reset_infos)
    rng = np.random.default_rng(1)
    ends = contacts = 0
    for _ in range(300):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        actions[:, 0] = np.abs(actions[:, 0]) * 0.9 + 0.1  # mostly forward: walls are hit
        got, want = native.step(actions), dummy.step(actions)
        obs, rewards, dones, infos = got
        assert _equal(obs, want[0]) and _equal(rewards, want[1]) and _equal(dones, want[2])
        assert _equal(infos, want[3])
        assert _equal(native.reset_infos, dummy.reset_infos)
        ends += int(dones.sum())
        contacts += sum(i["collision"] for i in infos)
        for i in np.flatnonzero(dones).tolist():
            terminal = infos[i]["terminal_observation"]
            assert set(terminal) == {"observation", "achieved_goal", "desired_goal"}
            assert not np.array_equal(terminal["achieved_goal"], obs["achieved_goal"][i])
    assert ends >= n * 4 and contacts >= 3  # every sub-env timed out and reset several times
    achieved, desired = obs["achieved_goal"], obs["desired_goal"]
    for k in range(n):
        got = native.env_method("compute_reward", achieved, desired, infos, indices=[k])
        want = dummy.env_method("compute_reward", achieved, desired, infos, indices=[k])
        assert _equal(got, want)
    # a goal reached is reward 0, one 1 m off is -1 (sparse, the goal tolerance under 1 m)
    off = desired.copy()
    off[1::2, 1] += 1.0
    assert native.env_method("compute_reward", desired, off, infos, indices=[0])[0].tolist() \
        == [0.0, -1.0, 0.0, -1.0]


def test_sac_with_her_trains_on_the_goal_vec_env():
    """SB3's ``HerReplayBuffer`` relabels the stored transitions through ``env_method(
    "compute_reward")``: the relabelled rewards are those of the single env's
    ``compute_reward`` for the sampled goals, and some relabelled goals are reached."""
    from stable_baselines3 import SAC, HerReplayBuffer

    venv = FuzzyNavVecEnv.make(GOAL, 2, {"max_steps": 50})
    model = SAC("MultiInputPolicy", venv, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                learning_starts=100, batch_size=32, buffer_size=2_000, seed=0,
                policy_kwargs={"net_arch": [32, 32]})
    model.learn(300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 150  # 2 envs
    batch = model.replay_buffer.sample(512)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    single = gym.make(GOAL).unwrapped
    want = single.compute_reward(achieved, desired, [{}] * len(achieved))
    np.testing.assert_array_equal(batch.rewards.numpy().ravel(), want.astype(np.float32))
    assert (batch.rewards.numpy() == 0).any() and (batch.rewards.numpy() == -1).any()


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("FuzzyNav-Random-v0", {"num_maps": 3}), ("FuzzyNav-UTrap-v0", {"max_steps": 90}),
    (GOAL, {})])
def test_get_attr_spec_is_dummy_vec_envs(env_id, kwargs):
    native, dummy = _pair(env_id, 2, kwargs)
    specs = native.get_attr("spec")
    assert specs == dummy.get_attr("spec") and specs[0] is not None
    assert specs[0].max_episode_steps == dummy.envs[0].unwrapped.max_steps
    assert native.get_attr("spec", [1]) == dummy.get_attr("spec", [1])
    limited = FuzzyNavVecEnv.make(env_id, 2, dict(kwargs, max_episode_steps=7))
    assert limited.get_attr("spec") == DummyVecEnv(
        [lambda: gym.make(env_id, max_episode_steps=7, **kwargs)] * 2).get_attr("spec")


def test_a_closed_vec_env_refuses_to_step_or_reset():
    venv = FuzzyNavVecEnv.make("FuzzyNav-v0", 2, on_top="residual")
    venv.reset()
    venv.close()
    venv.close()  # twice is fine
    with pytest.raises(ClosedEnvironmentError, match="step_async: the VecEnv was closed"):
        venv.step(np.zeros((2, 2), np.float32))
    with pytest.raises(ClosedEnvironmentError, match="reset"):
        venv.reset()
    # the Gymnasium vector env under it refuses too
    native = gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="vector_entry_point")
    native.reset(seed=0)
    native.close()
    for call in (lambda: native.step(np.zeros((2, 2))), lambda: native.reset(seed=0),
                 native.render):
        with pytest.raises(ClosedEnvironmentError, match="the vector env was closed"):
            call()


@pytest.mark.parametrize(("env_id", "on_top"), [(GOAL, "none"), ("FuzzyNav-Random-v0",
                                                                  "residual")])
def test_sb3_vec_env_checks_pass(env_id, on_top):
    """SB3's check of a VecEnv (``VecCheckNan``, which its ``check_env`` puts over a
    ``DummyVecEnv``; ``check_env`` itself takes a single env) over 200 random steps with
    resets, and the model's space check."""
    from stable_baselines3.common.utils import check_for_correct_spaces
    from stable_baselines3.common.vec_env import VecCheckNan

    venv = FuzzyNavVecEnv.make(env_id, 3, {"max_steps": 40}, on_top=on_top)
    checked = VecCheckNan(venv, raise_exception=True, check_inf=True)
    checked.seed(0)
    checked.reset()
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(200):
        _, rewards, dones, infos = checked.step(rng.uniform(-1, 1, (3, 2)).astype(np.float32))
        ends += int(dones.sum())
        assert np.isfinite(rewards).all() and len(infos) == 3
    assert ends >= 12
    single = gym.make(env_id)
    check_for_correct_spaces(venv, single.observation_space, single.action_space)
    with pytest.raises(ValueError, match="found inf in actions"):  # the check can fail
        checked.step(np.full((3, 2), np.inf, np.float32))
