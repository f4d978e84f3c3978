"""``fuzzy-gym bench maps``: the 50 x 30 m occupancy grid read, traced and built, each part
printed and written (tests time nothing)."""

from __future__ import annotations

import json

from agents.bench import maps
from agents.cli import main


def test_bench_maps_prints_and_writes_each_part(tmp_path, capsys):
    path = tmp_path / "maps.json"
    assert main(["bench", "maps", "--repeat", "1", "--json", str(path)]) == 0
    printed = capsys.readouterr().out
    data = json.loads(path.read_text())
    assert data["cells"] == [1000, 600] and data["resolution"] == 0.05  # 50 x 30 m at 5 cm
    parts = ("load_map_s", "trace_s", "load_scenario_s", "planner_build_s")
    assert all(data[k] > 0 for k in parts) and data["obstacles"] > 10
    assert data["load_trace_planner_s"] == data["load_scenario_s"] + data["planner_build_s"]
    assert data["met"] == (data["load_trace_planner_s"] <= maps.TARGET_S)
    for word in ("load_map", "trace", "load_scenario", "planner_build", "office", "warehouse"):
        assert word in printed
    assert [b["name"] for b in data["bundled"]] == ["office", "warehouse"]
    assert all(b["obstacles"] > 50 and b["planner_build_s"] > 0 for b in data["bundled"])
