"""A non-editable install ships what the code looks up: suites, agent configs, scenarios."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_a_built_wheel_finds_its_suites_and_configs_from_any_directory(tmp_path):
    wheels = tmp_path / "wheels"
    src = tmp_path / "src"  # a copy: setuptools writes build/ beside the sources
    shutil.copytree(ROOT, src, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "*.egg-info", "__pycache__", "*.nbi", "*.nbc", "docs", "runs",
        ".hypothesis"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    str(src), "-w", str(wheels)], check=True, capture_output=True, cwd=tmp_path)
    target = tmp_path / "site"
    (wheel,) = wheels.glob("fuzzy_gym-*.whl")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(wheel)],
                   check=True, capture_output=True, cwd=tmp_path)
    code = ("import agents, fuzzy_gym\n"
            "from agents.suites import available_suites, load_suite\n"
            "from agents.train import CONFIG_DIR\n"
            f"assert agents.__file__.startswith({str(target)!r}), agents.__file__\n"
            "print(sorted(available_suites()), len(load_suite('traps')), len(load_suite('maps')),"
            " len(fuzzy_gym.load_scenario('office').obstacles) > 50, "
            "sorted(p.name for p in CONFIG_DIR.iterdir()),"
            " len(fuzzy_gym.bundled_scenarios()))\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         cwd=elsewhere, env=env).stdout
    assert out.split() == ["['clutter',", "'dynamic',", "'dynamic-100',", "'generated-100',",
                           "'maps',", "'paper',",
                           "'traps']", "4", "12", "True", "['ppo.yml',", "'sac.yml',", "'td3.yml']",
                           "17"]
    _commands_run_from_the_wheel(tmp_path, elsewhere, env)


def _commands_run_from_the_wheel(tmp_path, elsewhere, env):
    """``fuzzy-gym evaluate --suite traps``, ``train`` and ``demo`` from the installed wheel,
    in a directory outside the repository (the suites and configs come from the package).
    The agent is the oracle: the fuzzy planner's kernels would first compile afresh in the
    new location (minutes of numba, nothing the package ships); the PPO run reads the
    package's ppo.yml, at one small rollout."""
    code = (
        "import json, sys\n"
        "from agents.cli import main\n"
        "assert main(['evaluate', '--suite', 'traps', '--agent', 'oracle', '--json', 'ev.json',\n"
        "             '--no-progress']) == 0\n"
        "assert main(['train', '--algo', 'ppo', '--timesteps', '64', '--n-envs', '1',\n"
        "             '--hyperparams', 'n_steps=64', 'batch_size=32', 'n_epochs=1',\n"
        "             '--out', 'run', '--eval-freq', '0', '--no-progress']) == 0\n"
        "assert main(['demo', '--agent', 'oracle', '--out', 'demo.png']) == 0\n"
        "ev = json.load(open('ev.json'))\n"
        "print(len(ev['episodes']), sum(e['success'] for e in ev['episodes']))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=elsewhere, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-2:] == ["4", "4"]  # the four trap maps, each reached
    assert (elsewhere / "run" / "model.zip").is_file()
    config = (elsewhere / "run" / "config.yml").read_text()
    assert "n_steps: 64" in config and "gae_lambda: 0.95" in config  # the override, ppo.yml
    assert (elsewhere / "demo.png").stat().st_size > 1000
