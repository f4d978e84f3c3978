"""``fuzzy-gym bench residual`` (the batched residual) and ``bench vecenv`` (PPO on the native
vector env against SubprocVecEnv): a small run, the input errors and the scripts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from agents.bench import BenchError
from agents.bench import residual as bench_residual
from agents.bench import vecenv as bench_vecenv
from agents.cli import main

ROOT = Path(__file__).resolve().parents[3]


def test_bench_residual_small_run_gives_the_single_followers_commands():
    lines = []
    out = bench_residual.run(steps=3, num_envs=4, num_maps=2, repeat=1, log=lines.append)
    assert out["identical"] and out["rows"] == 12  # 4 sub-envs at 3 states, none resetting
    assert set(out["results"]) == {"batched", "kernel", "single", "after_step"}
    assert lines[-1].startswith("batched over single followers:")


@pytest.mark.parametrize(("module", "kwargs", "field"), [
    (bench_residual, {"steps": 0}, "steps"), (bench_residual, {"num_envs": 0}, "num_envs"),
    (bench_residual, {"num_maps": 1.5}, "num_maps"), (bench_residual, {"seed": -1}, "seed"),
    (bench_vecenv, {"n_envs": 0}, "n_envs"), (bench_vecenv, {"steps": 0}, "steps"),
    (bench_vecenv, {"on_top": "observe"}, "on_top"),
])
def test_bench_inputs_are_refused_by_name(module, kwargs, field):
    with pytest.raises(BenchError, match=f"^{field}: "):
        module.run(**kwargs, log=lambda line: None)


@pytest.mark.parametrize("what", ["residual", "vecenv"])
def test_scripts_and_options(what, capsys):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / f"bench_{what}.py"),
                           "--no-such-option"], capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr == "error: unrecognized arguments: --no-such-option\n"
    flag = "--num-envs" if what == "residual" else "--n-envs"
    assert main(["bench", what, flag, "0"]) == 2
    assert capsys.readouterr().err.startswith(f"error: {flag}: must be positive")
