"""The targets benchmark runs end to end and reports every row (tests time nothing)."""

from __future__ import annotations

import importlib.util
import json

from agents.bench import targets
from agents.cli import main

HAS_POINT_MAZE = importlib.util.find_spec("gymnasium_robotics") is not None
TINY = ["--steps", "30", "--repeat", "1", "--calls", "5", "--resets", "1"]


def test_bench_targets_prints_and_writes_every_row(tmp_path, capsys):
    path = tmp_path / "targets.json"
    assert main(["bench", "targets", *TINY, "--skip-cold-start", "--json", str(path)]) == 0
    printed = capsys.readouterr().out
    data = json.loads(path.read_text())
    assert data["benchmark"] == "targets" and data["num_maps"] is None
    assert data["machine"]["cpus"] >= 1 and data["machine"]["platform"]
    rows = data["rows"]
    assert [r["metric"] for r in rows] == list(targets.TARGETS)
    for r in rows:
        op, limit, unit = targets.TARGETS[r["metric"]]
        assert (r["comparison"], r["limit"], r["unit"]) == (op, limit, unit)
        assert r["target"] == f"{op} {limit:g}"
        assert r["metric"] in printed
        if r["measured"] is None:
            assert r["passed"] is None and r["note"]
        else:
            assert r["measured"] > 0
            assert r["passed"] == (r["measured"] <= limit if op == "<=" else r["measured"] >= limit)
    by = {r["metric"]: r for r in rows}
    # the step ratios are of the figures beside them
    step = by["residual_step_over_bare_step"]
    assert step["measured"] == step["residual_us"] / step["bare_us"]
    assert by["ppo_residual_over_pure_steps_per_s"]["measured"] is None  # --train not given
    assert by["cold_start_s"]["measured"] is None and by["second_process_s"]["measured"] is None
    in_pm = ("from_scenario_10_obstacles", "from_scenario_50_obstacles", "add_obstacle_on_50",
             "random_v0_reset")
    assert all(by[m]["ms"] > 0 for m in in_pm) and by["random_v0_reset"]["repeated_map_ms"] > 0
    if HAS_POINT_MAZE:
        us = data["point_maze"]["us_per_step"]
        for m in in_pm:  # milliseconds in PointMaze steps of this run
            assert abs(by[m]["measured"] - 1e3 * by[m]["ms"] / us) < 1e-6 * by[m]["measured"]
    else:
        assert data["point_maze"] is None and all(by[m]["measured"] is None for m in in_pm)


def test_cold_start_rows_judge_the_processes_times(monkeypatch):
    monkeypatch.setattr(targets, "cold_start_times", lambda: {"cold_s": 31.0, "second_s": 1.5})
    lines = []
    data = targets.run(steps=20, repeat=1, calls=3, resets=1, log=lines.append)
    by = {r["metric"]: r for r in data["rows"]}
    assert (by["cold_start_s"]["measured"], by["cold_start_s"]["passed"]) == (31.0, False)
    assert (by["second_process_s"]["measured"], by["second_process_s"]["passed"]) == (1.5, True)
    assert any("cold_start_s" in line and "MISS" in line for line in lines)


def test_train_row_judges_the_warm_ratio(monkeypatch):
    from agents.bench import train as train_bench

    cases = {"none": {"steps_per_s": 100.0, "warm_steps_per_s": 120.0},
             "residual": {"steps_per_s": 70.0, "warm_steps_per_s": 114.0}}
    monkeypatch.setattr(train_bench, "warm_up", lambda: None)
    monkeypatch.setattr(train_bench, "init_worker", lambda: None)
    monkeypatch.setattr(train_bench, "_case", lambda mode, n_envs, steps: {
        "on_top": mode, "env_steps": steps, "seconds": 1.0, "first_rollout_s": 0.5,
        **cases[mode]})
    tr = train_bench.run(steps=64, log=lambda line: None)
    assert abs(tr["ratio"] - 114.0 / 120.0) < 1e-12 and abs(tr["whole_run_ratio"] - 0.7) < 1e-12
    monkeypatch.setattr(train_bench, "run", lambda log=print: tr)
    rows: list = []
    targets._process_rows(rows, cold_start=False, train=True, log=lambda line: None)
    row = {r["metric"]: r for r in rows}["ppo_residual_over_pure_steps_per_s"]
    assert row["measured"] == tr["ratio"] and row["passed"] is True  # 0.95 >= 0.9
    assert (row["pure_steps_per_s"], row["residual_steps_per_s"]) == (120.0, 114.0)
    assert row["whole_run_ratio"] == tr["whole_run_ratio"]  # 0.7 would miss
