"""Bad input to the benchmarks, refused before any work: ``run`` raises a ``ValueError`` whose
message starts with the parameter's name (and logs nothing); ``fuzzy-gym bench`` says one line
``error: ...`` that names the option, exit 2."""

from __future__ import annotations

import importlib

import pytest

from agents.cli import main

CASES = [
    ("env", {"steps": 0}, "steps"), ("env", {"repeat": 0}, "repeat"),
    ("env", {"warmup": -1}, "warmup"), ("env", {"steps": 2.5}, "steps"),
    ("env", {"repeat": True}, "repeat"),
    ("planner", {"steps": 0}, "steps"), ("planner", {"repeat": -1}, "repeat"),
    ("planner", {"calls": 0}, "calls"), ("planner", {"max_obstacles": -1}, "max_obstacles"),
    ("planner", {"seed": -1}, "seed"), ("planner", {"seed": "0"}, "seed"),
    ("train", {"steps": 0}, "steps"), ("train", {"n_envs": 0}, "n_envs"),
    ("train", {"n_envs": 1.0}, "n_envs"),
    ("convergence", {"spacing": 0}, "spacing"), ("convergence", {"step": float("nan")}, "step"),
    ("convergence", {"threads": 0}, "threads"), ("convergence", {"workers": 1.5}, "workers"),
    ("convergence", {"generated": -1}, "generated"),
    ("convergence", {"obstacles": -2, "generated": 1}, "obstacles"),
    ("convergence", {"scenarios": ["no_such_map"]}, "scenarios"),
    ("convergence", {"guide_floor": 2.0}, "guide_floor"),
    # the stall hunt (bench convergence --hunt)
    ("convergence", {"hunt": -1}, "hunt"), ("convergence", {"plot": "x.png"}, "plot"),
    ("convergence", {"hunt": 2, "obstacles": 30}, "obstacles"),
    ("convergence", {"hunt": 2, "scenarios": ["u_trap"]}, "hunt"),
    ("convergence", {"hunt": 2, "generated": 1}, "hunt"),
    ("convergence", {"hunt": 2, "plot": "worst.xyz"}, "plot"),
    ("limits", {"cases": ["no such case"]}, "cases"), ("limits", {"cases": []}, "cases"),
    ("targets", {"steps": 0}, "steps"), ("targets", {"resets": 0}, "resets"),
    ("targets", {"calls": 1.5}, "calls"), ("targets", {"seed": -1}, "seed"),
    ("targets", {"cold_start": "no"}, "cold_start"), ("targets", {"train": 1}, "train"),
    ("vector", {"steps": 0}, "steps"), ("vector", {"num_envs": 0}, "num_envs"),
    ("vector", {"num_maps": 1.5}, "num_maps"), ("vector", {"seed": -1}, "seed"),
]


@pytest.mark.parametrize(("what", "kwargs", "name"), CASES)
def test_run_bad_input_names_the_parameter(what, kwargs, name):
    run = importlib.import_module(f"agents.bench.{what}").run
    lines = []
    with pytest.raises(ValueError, match=f"^{name}: "):
        run(log=lines.append, **kwargs)
    assert lines == []


@pytest.mark.parametrize(("argv", "option"), [
    (["env", "--warmup", "-1"], "--warmup"), (["env", "--repeat", "0"], "--repeat"),
    (["env", "--steps", "x"], "--steps"),
    (["planner", "--calls", "0"], "--calls"), (["planner", "--seed", "-1"], "--seed"),
    (["planner", "--max-obstacles", "-5"], "--max-obstacles"),
    (["train", "--steps", "0"], "--steps"), (["train", "--n-envs", "0"], "--n-envs"),
    (["train", "--hunt", "2"], "--hunt"), (["limits", "--steps", "3"], "--steps"),
    (["convergence", "--spacing", "nan"], "--spacing"),
    (["targets", "--resets", "0"], "--resets"), (["targets", "--repeat", "-1"], "--repeat"),
    (["vector", "--num-envs", "0"], "--num-envs"),
])
def test_cli_bad_input_names_the_option(capsys, argv, option):
    assert main(["bench", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: ") and option in err and err.count("\n") == 1
