"""The planner benchmark runs end to end on small settings (it measures; tests do not time anything)."""

from __future__ import annotations

import json

import numpy as np
import shapely

from agents.bench import planner as bench_planner
from fuzzy_gym import generate_scenario


def test_free_points_and_square_are_in_free_space():
    sc = generate_scenario(0, n_obstacles=10)
    blocked = shapely.union_all([p.buffer(sc.robot_radius) for p in sc.obstacle_polygons()])
    pts = bench_planner.free_points(sc, 500, seed=1)
    assert pts.shape == (500, 2)
    assert not shapely.intersects_xy(blocked, pts[:, 0], pts[:, 1]).any()
    square = shapely.Polygon(bench_planner.free_square(sc))
    assert square.area > 0 and not square.buffer(sc.robot_radius).intersects(blocked)


def test_bench_planner_main_writes_json(tmp_path, capsys):
    path = tmp_path / "planner.json"
    argv = ["--steps", "20", "--repeat", "1", "--calls", "5", "--max-obstacles", "10", "--json", str(path)]
    assert bench_planner.main(argv) == 0
    printed = capsys.readouterr().out
    assert "from_scenario" in printed and "add_obstacle" in printed and "steps/s" in printed
    data = json.loads(path.read_text())
    assert [r["obstacles"] for r in data["construction"]] == [10, 30, 50]
    assert [r["obstacles"] for r in data["fixed_density"]] == [10]
    assert np.isclose(data["fixed_density"][0]["arena_side_m"], 20 * np.sqrt(10 / 30))
    assert data["add_obstacle"]["add_ms"] > 0 and data["velocity"]["points_10000_ms"] > 0
    assert data["policy_env"]["steps"] == 20


def test_bench_limits_case_runs_in_its_own_process():
    from agents.bench.limits import CASES, run_case

    r = run_case(CASES["planner, empty 1 km x 1 km arena"])
    assert r["refused"].startswith("arena: 1,000,000 m^2")
    assert r["peak_rss_mb"] > 50 and r["seconds"] >= 0
