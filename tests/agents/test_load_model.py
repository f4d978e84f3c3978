"""A committed model rebuilt with its exact env (``agents.load_model``); refused with another."""

import pickle
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents import check_env, load_model  # noqa: E402
from agents.cli import main  # noqa: E402
from agents.registry import AgentError  # noqa: E402
from fuzzy_gym.wrappers import FuzzyActionWrapper  # noqa: E402

#: a committed study model: PPO residual, VecNormalize, ``on_top_safety: true`` with no version
#: (the safety rules' version 1, the only one there was when it was trained)
MODEL = Path(__file__).resolve().parents[2] / "docs/study/approach/models/ppo-residual-s0/model.zip"


def test_load_model_rebuilds_the_committed_models_env():
    from stable_baselines3.common.vec_env import VecNormalize

    model, env = load_model(str(MODEL))
    assert isinstance(env, VecNormalize) and not env.training and not env.norm_reward
    with open(MODEL.with_name("vecnormalize.pkl"), "rb") as fh:
        saved = pickle.load(fh)
    np.testing.assert_array_equal(env.obs_rms.mean, saved.obs_rms.mean)
    np.testing.assert_array_equal(env.obs_rms.var, saved.obs_rms.var)
    (inner,) = env.venv.envs
    wrapper = inner.env
    assert isinstance(wrapper, FuzzyActionWrapper)
    assert (wrapper.mode, wrapper.scale, wrapper.safety, wrapper.safety_version) == (
        "residual", 1.0, True, 2)
    assert wrapper.unwrapped.random_map
    env.seed(3)
    obs = env.reset()
    raw = env.get_original_obs()
    np.testing.assert_allclose(obs, saved.normalize_obs(raw), rtol=1e-6)
    action, _ = model.predict(obs, deterministic=True)
    obs, reward, done, info = env.step(action)
    assert obs.shape == (1, *model.observation_space.shape)
    check_env(str(MODEL), env)  # its own env passes its own check


@pytest.mark.parametrize(("wrap", "needle"), [
    (lambda e: FuzzyActionWrapper(e, scale=0.5),
     "the env's scale is 0.5, the model was trained with 1.0"),
    (lambda e: FuzzyActionWrapper(e, safety=False), "the env's safety is False"),
    (lambda e: FuzzyActionWrapper(e, safety_version=1), "the env's safety_version is 1, the "
                                                        "model was trained with 2"),
    (lambda e: FuzzyActionWrapper(e, mode="observe"), "the env's on_top is 'observe'"),
    (lambda e: e, "the env's on_top is 'none', the model was trained with 'residual'"),
])
def test_an_env_the_model_was_not_trained_for_is_refused_in_one_line(wrap, needle):
    env = wrap(gym.make("fuzzy_gym:FuzzyNav-Random-v0"))
    with pytest.raises(AgentError, match="^sb3:.*model.zip: ") as exc:
        load_model(str(MODEL), env=env)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_no_vecnormalize_in_an_env_of_ones_own_is_refused():
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = FuzzyActionWrapper(gym.make("fuzzy_gym:FuzzyNav-Random-v0"))
    with pytest.raises(AgentError, match="the env has no VecNormalize"):
        check_env(str(MODEL), DummyVecEnv([lambda: env]))
    model, venv = load_model(str(MODEL), env=env)  # a Gymnasium env: given the statistics
    assert hasattr(venv, "obs_rms")


def test_a_model_without_its_config_or_statistics_is_refused(tmp_path, capsys):
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(MODEL, bare / "model.zip")
    with pytest.raises(AgentError, match=r"config\.yml is missing: the env a model was trained on"):
        load_model(str(bare / "model.zip"))
    shutil.copy(MODEL.with_name("config.yml"), bare / "config.yml")
    with pytest.raises(AgentError, match=r"vecnormalize\.pkl is missing"):
        load_model(str(bare / "model.zip"))
    # and as an sb3: agent, from the command line: one line, exit 2
    assert main(["evaluate", "--scenario", "u_trap", "--agent", f"sb3:{bare / 'model.zip'}",
                 "--episodes", "1", "--json", str(tmp_path / "e.json"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "vecnormalize.pkl is missing" in err
    assert err.count("\n") == 1
