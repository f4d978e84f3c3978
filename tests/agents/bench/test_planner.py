"""The planner benchmark runs end to end on small settings (it measures; tests time nothing)."""

from __future__ import annotations

import json

import numpy as np
import shapely

from agents.bench import planner as bench_planner
from agents.cli import main
from fuzzy_gym import generate_scenario


def test_free_points_and_square_are_in_free_space():
    sc = generate_scenario(0, n_obstacles=10)
    blocked = shapely.union_all([p.buffer(sc.robot_radius) for p in sc.obstacle_polygons()])
    pts = bench_planner.free_points(sc, 500, seed=1)
    assert pts.shape == (500, 2)
    assert not shapely.intersects_xy(blocked, pts[:, 0], pts[:, 1]).any()
    square = shapely.Polygon(bench_planner.free_square(sc))
    assert square.area > 0 and not square.buffer(sc.robot_radius).intersects(blocked)


def test_bench_planner_writes_json(tmp_path, capsys):
    path = tmp_path / "planner.json"
    argv = ["bench", "planner", "--steps", "20", "--repeat", "1", "--calls", "5",
            "--max-obstacles", "10", "--seed", "0", "--json", str(path)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "from_scenario" in printed and "add_obstacle" in printed and "steps/s" in printed
    data = json.loads(path.read_text())
    assert [r["obstacles"] for r in data["construction"]] == [10, 30, 50]
    assert [r["obstacles"] for r in data["fixed_density"]] == [10]
    row = data["fixed_density"][0]
    assert np.isclose(row["arena_side_m"], 20 * np.sqrt(10 / 30))
    # the largest free disc of a map fits in its arena
    assert 0 < row["largest_clearance_m"] < row["arena_side_m"] / 2
    assert row["rules_us_per_point_batch"] > 0
    assert data["add_obstacle"]["add_ms"] > 0 and data["velocity"]["points_10000_ms"] > 0
    assert data["velocity"]["calls"] == data["velocity_rules_only"]["calls"] == 5
    assert data["policy_env"]["steps"] == 20 and data["seed"] == 0
