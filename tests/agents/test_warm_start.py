"""The BC warm start: the planner's demonstrations, and a clone that drives before any RL."""

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiny_setup import SMALL  # noqa: E402

from agents.fuzzy_policy import FuzzyPolicy  # noqa: E402
from agents.train import TrainError, make_env, resolve_config, train  # noqa: E402
from agents.warm_start import Demonstrations, behaviour_clone, collect_demonstrations  # noqa: E402

LONG = {**SMALL, "max_steps": 400}  # long enough for the planner to arrive


def test_returns_are_cut_at_episode_ends():
    d = Demonstrations(np.zeros((4, 1)), np.zeros((4, 2)), np.ones(4), np.array([0, 1, 0, 0]),
                       np.array([0, 1, 0, 0]), episodes=1, successes=1, seconds=0.0)
    # steps 0-1 end an episode at 1; steps 2-3 are an unfinished one, cut after step 3
    assert d.returns(0.5).tolist() == [1.5, 1.0, 1.5, 1.0]


def test_demonstrations_are_the_planners_actions_and_episodes():
    env = make_env("FuzzyNav-v0", {"scenario": LONG})
    demos = collect_demonstrations(env, 600, seed=3, noise=0.0)
    assert len(demos) == 600 and demos.episodes == demos.successes == int(demos.ends.sum()) >= 2
    # without noise, the first episode is the planner's own: replay it on a fresh env
    replay = make_env("FuzzyNav-v0", {"scenario": LONG})
    obs, _ = replay.reset(seed=3)
    policy = FuzzyPolicy(replay)
    first_end = int(np.argmax(demos.ends))
    for i in range(first_end + 1):
        np.testing.assert_allclose(demos.observations[i], obs, atol=1e-6)
        action, _ = policy.predict(obs)
        np.testing.assert_allclose(demos.actions[i], action, atol=1e-6)
        obs, reward, terminated, truncated, info = replay.step(action)
        assert demos.rewards[i] == pytest.approx(reward)
    assert terminated and info["is_success"]
    with pytest.raises(ValueError, match="warm_start_steps"):
        collect_demonstrations(env, 0)
    with pytest.raises(ValueError, match="noise"):
        collect_demonstrations(env, 10, noise=float("nan"))


def test_the_clone_reaches_the_goal_before_any_rl():
    """Behaviour cloning alone (no RL step) drives the small map to its goal, as the planner
    does."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kw = {"scenario": LONG}
    venv = VecNormalize(DummyVecEnv([lambda: make_env("FuzzyNav-v0", kw)]), gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu",
                policy_kwargs={"log_std_init": -1.0, "net_arch": {"pi": [64, 64], "vf": [64, 64]}})
    demos = collect_demonstrations(make_env("FuzzyNav-v0", kw), 5000, seed=5)
    fit = behaviour_clone(model, demos, epochs=20)
    assert fit["updates"] == 20 * int(np.ceil(5000 / 256)) and fit["action_mse"] < 0.05
    assert fit["value_mse"] is not None
    venv.training = False
    obs = venv.reset()
    for _ in range(400):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, done, info = venv.step(action)
        if done[0]:
            break
    assert done[0] and info[0]["is_success"] and not info[0]["collision"]


def test_train_records_the_warm_start_and_refuses_it_on_top(tmp_path):
    res = train("ppo", "FuzzyNav-v0", tmp_path / "bc", scenario=LONG, timesteps=64, eval_freq=0,
                warm_start="bc", warm_start_steps=300,
                hyperparams={"n_steps": 64, "batch_size": 32, "n_epochs": 1},
                n_envs=1, progress_bar=False, tensorboard=False)
    ws = res["warm_start"]
    assert ws["method"] == "bc" and ws["demo_steps"] == 300 and ws["epochs"] == 20
    cfg = yaml.safe_load((tmp_path / "bc" / "config.yml").read_text())
    assert cfg["warm_start"] == "bc" and cfg["warm_start_steps"] == 300
    assert cfg["warm_start_result"]["demo_steps"] == 300
    with pytest.raises(TrainError, match="warm_start: bc clones the planner into a pure policy"):
        resolve_config("ppo", "FuzzyNav-v0", on_top="residual", warm_start="bc")
    with pytest.raises(TrainError, match="warm_start: expected one of none, bc"):
        resolve_config("ppo", "FuzzyNav-v0", warm_start="dagger")
    with pytest.raises(TrainError, match="warm_start_steps"):
        resolve_config("ppo", "FuzzyNav-v0", warm_start="bc", warm_start_steps=0)
    assert resolve_config("ppo", "FuzzyNav-v0")["warm_start_steps"] == 0
