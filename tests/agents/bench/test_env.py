"""The env benchmark runs end to end (it measures; tests do not time anything)."""

from __future__ import annotations

import json

from agents.bench import env as bench_env
from agents.cli import main


def test_bench_env_writes_json(tmp_path, capsys):
    path = tmp_path / "bench.json"
    argv = ["bench", "env", "--steps", "30", "--warmup", "5", "--repeat", "1", "--json", str(path)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "steps/s" in printed and "PointMaze_UMaze-v3" in printed
    data = json.loads(path.read_text())
    names = [r["name"] for r in data["results"]]
    assert names[0] == "FuzzyNav-v0 default"
    assert [n for n in names if n.startswith("generated")] == [
        "generated 5 obstacles (20x20 m)", "generated 10 obstacles (20x20 m)",
        "generated 30 obstacles (20x20 m)", "generated 50 obstacles (20x20 m)",
        "generated 100 obstacles (40x40 m)"]
    for r in data["results"]:
        assert r["steps"] == 30 and r["steps_per_s"] > 0
        assert len(r["runs_steps_per_s"]) == 1


def test_measure_counts_resets():
    import gymnasium as gym

    import fuzzy_gym  # noqa: F401

    box = {"name": "box", "arena": [0, 0, 2, 2], "robot": {"radius": 0.2, "start": [1, 1, 0]},
           "goal": [1.6, 1.6], "max_steps": 10}
    r = bench_env.measure(lambda: gym.make("FuzzyNav-v0", scenario=box), steps=100, warmup=0,
                          repeat=2)
    assert r["resets"] >= 9 and r["steps"] == 100
