"""``num_maps``/``start_seed`` through ``fuzzy-gym train`` and ``compare``: checked, recorded."""

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiny_setup import TINY  # noqa: E402

from agents.cli import main  # noqa: E402
from agents.train import TrainError, random_maps, resolve_config  # noqa: E402
from fuzzy_gym.envs import TRAIN_SEED_START  # noqa: E402


def test_resolve_config_records_the_maps():
    cfg = resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=64, num_maps=5, start_seed=100)
    assert cfg["env_kwargs"]["num_maps"] == 5 and cfg["env_kwargs"]["start_seed"] == 100
    cfg = resolve_config("ppo", "FuzzyNav-Dynamic-v0", timesteps=64, num_maps=3)
    # the default first seed: the training maps'
    assert (cfg["env_kwargs"]["num_maps"], cfg["env_kwargs"]["start_seed"]) == (3, TRAIN_SEED_START)
    assert cfg["train_maps"]["seeds"] == {"start": TRAIN_SEED_START, "count": 3}
    cfg = resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=64)
    assert "num_maps" not in cfg["env_kwargs"]
    assert random_maps("FuzzyNav-Random-v0", None, None) == {}


@pytest.mark.parametrize(("env_id", "kwargs", "needle"), [
    ("FuzzyNav-v0", {"num_maps": 3}, "num_maps: only the random-map ids"),
    ("FuzzyNav-UTrap-v0", {"start_seed": 3}, "start_seed: only the random-map ids"),
    ("FuzzyNav-Random-v0", {"num_maps": 0}, "num_maps: must be >= 1"),
    ("FuzzyNav-Random-v0", {"num_maps": 2, "start_seed": -1}, "start_seed: must be >= 0"),
    ("FuzzyNav-Random-v0", {"start_seed": 4}, "start_seed: only used with num_maps"),
])
def test_resolve_config_refuses_bad_maps(env_id, kwargs, needle):
    with pytest.raises(TrainError, match=f"^{needle}"):
        resolve_config("ppo", env_id, timesteps=64, **kwargs)


def test_cli_train_refuses_bad_maps_in_one_line(tmp_path, capsys):
    base = ["train", "--algo", "ppo", "--timesteps", "64", "--out", str(tmp_path / "o")]
    for extra, needle in (
        (["--num-maps", "3"], "--num-maps: only the random-map ids"),
        (["--env", "FuzzyNav-Random-v0", "--num-maps", "0"], "--num-maps: must be >= 1"),
        (["--env", "FuzzyNav-Random-v0", "--num-maps", "2", "--start-seed", "-2"],
         "--start-seed: must be >= 0"),
    ):
        assert main(base + extra) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1


def test_cli_compare_refuses_maps_on_a_listed_suite(tmp_path, suite, capsys):
    argv = ["compare", "--suite", str(suite), "--out", str(tmp_path / "o"), "--timesteps", "8",
            "--num-maps", "4"]
    assert main(argv) == 2
    assert "--num-maps: only the random-map ids" in capsys.readouterr().err
    assert not (tmp_path / "o" / "raw").exists()  # refused before any work


@pytest.mark.slow
def test_cli_train_on_n_maps_records_them(tmp_path):
    out = tmp_path / "run"
    hp = [f"{k}={v}" for k, v in TINY["ppo"].items()]
    argv = ["train", "--algo", "ppo", "--env", "FuzzyNav-Random-v0", "--num-maps", "2",
            "--start-seed", "500", "--timesteps", "64", "--eval-freq", "0", "--no-progress",
            "--out", str(out), "--hyperparams", *hp]
    assert main(argv) == 0
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["env_kwargs"] == {"num_maps": 2, "start_seed": 500}
    assert config["args"]["num_maps"] == 2 and config["args"]["start_seed"] == 500
