"""SB3's VecEnv over the native vector env (``agents.vec_env.FuzzyNavVecEnv``), the batched
``FuzzyPolicy`` (``agents.fuzzy_policy.BatchedFuzzyPolicy``) and ``train --vec native``."""

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym  # noqa: F401 (registers the ids)
from agents.fuzzy_policy import BatchedFuzzyPolicy, FuzzyPolicy
from agents.vec_env import FuzzyNavVecEnv, batched_infos

SHORT = {"num_maps": 3, "max_steps": 40}


@pytest.mark.parametrize("knowledge", ["full", "seen"])
def test_batched_fuzzy_policy_equals_fuzzy_policy_per_sub_env(knowledge):
    env_id, kwargs, n = "FuzzyNav-Dynamic-v0", {"num_maps": 3, "max_steps": 80}, 3
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    batched = BatchedFuzzyPolicy(venv, knowledge=knowledge)
    envs = [gym.make(env_id, **kwargs) for _ in range(n)]
    policies = [FuzzyPolicy(e, knowledge=knowledge) for e in envs]
    obs_v, _ = venv.reset(seed=5)
    batched.reset()
    obs_s = [e.reset(seed=5 + i)[0] for i, e in enumerate(envs)]
    for p in policies:
        p.reset()
    autoreset, start, differ, added = np.zeros(n, bool), np.zeros(n, bool), 0, 0
    for _ in range(200):
        actions, _ = batched.predict(obs_v, episode_start=start)
        obs_v, r_v, term_v, trunc_v, _ = venv.step(actions)
        for i, e in enumerate(envs):
            if autoreset[i]:  # Gymnasium's next-step autoreset
                obs_s[i] = e.reset()[0]
                policies[i].reset()
                continue
            action, _ = policies[i].predict(obs_s[i])
            differ += not np.array_equal(action, actions[i])
            obs_s[i], r, term, trunc, _ = e.step(action)
            differ += not (np.array_equal(obs_s[i], obs_v[i]) and r == r_v[i])
            added += len(e.unwrapped.obstacles) > len(e.unwrapped.scenario.obstacles)
        start, autoreset = autoreset, term_v | trunc_v
    assert differ == 0 and added > 0


def test_vec_env_resets_in_the_step_with_the_terminal_observation():
    venv = FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 2, SHORT, on_top="residual", scale=0.5)
    venv.seed(7)
    obs = venv.reset()
    twin = gym.make("FuzzyNav-Random-v0", **SHORT)  # sub-env 1, seeded as SB3 seeds it
    np.testing.assert_array_equal(obs[1], twin.reset(seed=8)[0])
    ended = 0
    for t in range(SHORT["max_steps"]):
        venv.step_async(np.zeros((2, 2), np.float32))
        obs, rewards, dones, infos = venv.step_wait()
        assert rewards.dtype == np.float32 and dones.dtype == bool
        assert "planner_action" in infos[0] and "is_success" in infos[0]
        for i in np.flatnonzero(dones):
            ended += 1
            info = infos[i]
            assert info["TimeLimit.truncated"] == (t == SHORT["max_steps"] - 1)
            assert info["terminal_observation"].shape == obs[i].shape
            # the observation returned is the next episode's first: the robot at its start
            start = venv.get_attr("scenario", [i])[0].start
            assert np.allclose(venv.get_attr("robot_pose", [i])[0], start)
    assert ended == 2  # both time out at max_steps (a zero residual is the planner: no crash)


def test_vec_env_methods_and_attributes_reach_the_sub_envs():
    venv = FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 3, SHORT)
    venv.seed(0)
    venv.reset()
    seeds = venv.get_attr("map_seed")
    assert len(seeds) == 3 and all(1_000_000 <= s < 1_000_003 for s in seeds)
    assert venv.env_method("add_obstacle", [[1, 1], [1.5, 1], [1.5, 1.5]], indices=[2]) == [None]
    counts = [len(o) for o in venv.get_attr("obstacles")]
    assert counts[2] == len(venv.get_attr("scenario", [2])[0].obstacles) + 1
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False, False]


def test_batched_infos_keep_the_rows_each_mask_marks():
    info = {"a": np.array([1.0, 2.0]), "_a": np.array([True, False]),
            "b": {"c": np.array([3, 4]), "_c": np.array([True, True])},
            "_b": np.array([True, True])}
    assert batched_infos(info, 2) == [{"a": 1.0, "b": {"c": 3}}, {"b": {"c": 4}}]


def test_ppo_trains_on_the_vec_env_with_vec_normalize():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    venv = FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 4, SHORT, on_top="residual")
    venv = VecNormalize(VecMonitor(venv, info_keywords=("is_success",)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0)
    model.learn(256)
    assert model.num_timesteps == 256
    assert len(model.ep_info_buffer) >= 4  # episodes of 40 steps ended and were recorded
    assert all("is_success" in e for e in model.ep_info_buffer)


def test_vec_env_refuses_what_it_cannot_run():
    with pytest.raises(ValueError, match="on_top: expected 'none', 'residual' or 'observe'"):
        FuzzyNavVecEnv.make("FuzzyNav-v0", 2, on_top="bc")
    same_step = gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                             autoreset_mode="SameStep")
    with pytest.raises(ValueError, match="autoreset_mode"):
        FuzzyNavVecEnv(same_step)


def test_train_with_the_native_vec_env(tmp_path):
    from agents.train import train

    res = train("ppo", "FuzzyNav-Random-v0", tmp_path, vec_env="native", on_top="residual",
                timesteps=128, n_envs=2, num_maps=2, eval_freq=0,
                env_kwargs={"map_kwargs": {"max_steps": 40}},
                hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
                tensorboard=False, progress_bar=False)
    assert res["env_steps"] == 128 and (tmp_path / "model.zip").is_file()
    # with evaluations (VecNormalize over VecMonitor over the native env, the evaluation env
    # over a DummyVecEnv): SB3 syncs the normalisation through both chains
    res = train("ppo", "FuzzyNav-Random-v0", tmp_path / "eval", vec_env="native", timesteps=128,
                n_envs=2, num_maps=2, eval_freq=64, eval_episodes=1,
                env_kwargs={"map_kwargs": {"max_steps": 40}},
                hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
                tensorboard=False, progress_bar=False)
    import numpy as np

    assert list(np.load(tmp_path / "eval" / "evaluations.npz")["timesteps"]) == [0, 64, 128]
    with pytest.raises(ValueError, match="vec_env"):
        train("ppo", "FuzzyNav-v0", tmp_path, vec_env="threads", timesteps=64)


@pytest.mark.parametrize(("argv", "words"), [
    (["train", "--algo", "ppo", "--vec", "threads"], "--vec: expected one of"),
    (["compare", "--suite", "traps", "--timesteps", "10", "--vec", "subproc", "--modes",
      "none,observe"], "--vec: expected dummy or native"),
    (["study", "--timesteps", "10", "--vec", "subproc"], "--vec: expected dummy or native"),
])
def test_cli_refuses_a_vec_it_cannot_run(tmp_path, capsys, argv, words):
    from agents.cli import main

    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_vec_env_over_a_sync_vector_env_of_single_envs():
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("FuzzyNav-v0", max_steps=30)] * 2)
    venv = FuzzyNavVecEnv(sync)
    venv.seed(3)
    venv.reset()
    for _ in range(30):
        venv.step_async(np.zeros((2, 2), np.float32))
        _, _, dones, infos = venv.step_wait()
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert venv.get_attr("step_count") == [0, 0]  # reset in the step that ended them
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [True, True]


def test_batched_fuzzy_policy_drives_the_sb3_vec_env():
    # through SB3's VecEnv (and VecNormalize) the policy reads the native env's batched state:
    # its actions are those of the policy on the native vector env itself (the lockstep above)
    from stable_baselines3.common.vec_env import VecNormalize

    sb3_venv = VecNormalize(FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 2, SHORT))
    twin = FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 2, SHORT)
    policy, reference = BatchedFuzzyPolicy(sb3_venv), BatchedFuzzyPolicy(twin.venv)
    sb3_venv.seed(4)
    twin.seed(4)
    obs, twin_obs = sb3_venv.reset(), twin.reset()
    dones = np.zeros(2, bool)
    for _ in range(60):  # episodes of 40 steps: every sub-env resets once
        actions, _ = policy.predict(obs, episode_start=dones)
        expected, _ = reference.predict(twin_obs, episode_start=dones)
        np.testing.assert_array_equal(actions, expected)
        obs, _, dones, _ = sb3_venv.step(actions)
        twin_obs, _, twin_dones, _ = twin.step(expected)
        np.testing.assert_array_equal(dones, twin_dones)


def test_train_observe_mode_on_the_native_vec_env(tmp_path):
    # the observe mode runs on the native vector env too: the planner's action is the last two
    # entries of the training env's observations, as in the evaluation env's (a DummyVecEnv)
    from stable_baselines3 import PPO

    from agents.train import train

    res = train("ppo", "FuzzyNav-Random-v0", tmp_path, vec_env="native", on_top="observe",
                timesteps=128, n_envs=2, num_maps=2, eval_freq=64, eval_episodes=1,
                env_kwargs={"map_kwargs": {"max_steps": 40}},
                hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
                tensorboard=False, progress_bar=False)
    assert res["env_steps"] == 128
    single = gym.make("FuzzyNav-Random-v0").observation_space.shape[0]
    assert PPO.load(tmp_path / "model.zip").observation_space.shape == (single + 2,)
