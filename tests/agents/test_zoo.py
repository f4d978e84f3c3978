"""rl-zoo3 with the native vector env (``python -m agents.cli.zoo --vec-env native``): its
``ExperimentManager.default_vec_env_cls`` hook, :func:`agents.zoo.zoo_vec_env`.

rl-zoo3's import replaces Gymnasium's ``TimeLimit`` everywhere, so its runs are subprocesses."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecMonitor

import fuzzy_gym  # noqa: F401 (registers the ids)
from agents.vec_env import FuzzyNavVecEnv
from agents.zoo import zoo_vec_env
from fuzzy_gym.vector_wrappers import VectorFuzzyActionWrapper
from fuzzy_gym.wrappers import FuzzyActionWrapper


def _residual(env):
    return FuzzyActionWrapper(env, scale=0.5)


def test_zoo_vec_env_matches_the_dummy_vec_env_sb3_would_build(tmp_path):
    """Built from the env factories ``make_vec_env`` hands a ``DummyVecEnv`` (a Monitor, the
    residual wrapper above it): the native env with the residual, one VecMonitor file, and the
    same observations, rewards and dones as the ``DummyVecEnv`` for the same actions."""
    kwargs = {"max_steps": 25}
    native = make_vec_env("FuzzyNav-v0", n_envs=3, seed=4, env_kwargs=kwargs,
                          monitor_dir=str(tmp_path), wrapper_class=_residual,
                          vec_env_cls=zoo_vec_env)
    dummy = make_vec_env("FuzzyNav-v0", n_envs=3, seed=4, env_kwargs=kwargs,
                         wrapper_class=_residual)
    assert isinstance(native, VecMonitor) and isinstance(native.venv, FuzzyNavVecEnv)
    assert isinstance(native.venv.venv, VectorFuzzyActionWrapper)
    assert native.venv.venv.scale == 0.5 and native.num_envs == 3
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        (o1, r1, d1, _), (o2, r2, d2, _) = native.step(a), dummy.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
    native.close()
    rows = (tmp_path / "0.monitor.csv").read_text().splitlines()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.monitor.csv"]
    assert len(rows) - 2 >= 6  # two episodes of <= 25 steps per sub-env in 60 steps


def test_zoo_vec_env_takes_the_wrappers_arguments():
    venv = make_vec_env("FuzzyNav-v0", n_envs=2, vec_env_cls=zoo_vec_env,
                        wrapper_class=lambda e: FuzzyActionWrapper(
                            e, mode="observe", knowledge="seen", safety_version=1))
    wrapper = venv.venv.venv
    assert (wrapper.mode, wrapper.batch.knowledge, wrapper.safety_version) == \
        ("observe", "seen", 1)
    assert venv.observation_space == FuzzyActionWrapper(
        gym.make("FuzzyNav-v0"), mode="observe").observation_space


def test_zoo_vec_env_refuses_what_the_native_env_cannot_run():
    def clip(env):
        return gym.wrappers.ClipAction(env)

    with pytest.raises(ValueError, match="env_wrapper: the native vector env runs"):
        make_vec_env("FuzzyNav-v0", n_envs=2, wrapper_class=clip, vec_env_cls=zoo_vec_env)
    with pytest.raises(ValueError, match="env: the native vector env runs the FuzzyNav ids"):
        make_vec_env("Pendulum-v1", n_envs=2, vec_env_cls=zoo_vec_env)


CONFIG = """\
FuzzyNav-v0:
  n_timesteps: 256
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  env_wrapper:
    - {wrapper}
"""


def _zoo(tmp_path, wrapper, *extra):
    conf = tmp_path / "ppo.yml"
    conf.write_text(CONFIG.format(wrapper=wrapper))
    cmd = [sys.executable, "-m", "agents.cli.zoo", "--vec-env", "native", "--algo", "ppo",
           "--env", "FuzzyNav-v0", "--gym-packages", "fuzzy_gym", "--conf-file", str(conf),
           "-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "0",
           "--env-kwargs", "max_steps:30", *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_rl_zoo3_trains_ppo_on_the_native_vec_env(tmp_path):
    """A real rl-zoo3 run (256 steps, 4 sub-envs, the residual from the hyperparameters'
    ``env_wrapper``): the model and normalisation saved, and one monitor file (the
    VecMonitor over the native env; a DummyVecEnv writes one per sub-env) with every
    sub-env's episodes (30 steps at most: 4 x 64 steps end at least 8)."""
    pytest.importorskip("rl_zoo3")
    proc = _zoo(tmp_path, "fuzzy_gym.wrappers.FuzzyActionWrapper: {scale: 0.5}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp_path / "logs" / "ppo"
    assert list(run.rglob("FuzzyNav-v0.zip")) and list(run.rglob("vecnormalize.pkl"))
    monitors = list(run.rglob("*.monitor.csv"))
    assert len(monitors) == 1, monitors
    lengths = [int(line.split(",")[1]) for line in monitors[0].read_text().splitlines()[2:]]
    assert len(lengths) >= 8 and max(lengths) <= 30


def test_rl_zoo3_with_a_wrapper_the_native_env_cannot_run_is_one_error_line(tmp_path):
    pytest.importorskip("rl_zoo3")
    proc = _zoo(tmp_path, "gymnasium.wrappers.ClipAction")
    assert proc.returncode == 2
    assert proc.stderr.splitlines()[-1].startswith("error: env_wrapper: the native vector env")
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("args, message", [
    (["--vec-env", "bogus"], "error: --vec-env: 'bogus' is not one of native, dummy, subproc"),
    (["--vec-env=nativ"], "error: --vec-env: 'nativ' is not one of native, dummy, subproc"),
    (["--algo", "ppo", "--vec-env"], "error: --vec-env: a value is needed"),
    (["--vec-env", "dummy", "--vec-env", "bogus"],
     "error: --vec-env: 'bogus' is not one of native, dummy, subproc"),
    (["--vec", "nativ"], "error: --vec-env: 'nativ' is not one of native, dummy, subproc"),
])
def test_an_unknown_vec_env_is_one_error_line_before_rl_zoo3_runs(args, message, capsys):
    """Checked before rl-zoo3 is imported (its argparse would print its whole usage)."""
    from agents.cli.zoo import main

    assert main(args) == 2
    assert capsys.readouterr().err.splitlines() == [message]


def test_the_last_vec_env_counts_as_in_argparse():
    """Every ``--vec-env`` (or a prefix argparse takes) is taken out; the last one's value is
    the run's: ``native`` selects the native env, another goes back to rl-zoo3 once."""
    from agents.zoo import split_vec_env

    assert split_vec_env(["--algo", "ppo", "--vec-env", "native", "--vec-env=subproc"]) == (
        ["--algo", "ppo"], "subproc")
    assert split_vec_env(["--vec-env", "dummy", "--vec", "native", "-n", "8"]) == (
        ["-n", "8"], "native")
    assert split_vec_env(["--verbose", "1"]) == (["--verbose", "1"], None)
