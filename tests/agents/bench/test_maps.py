"""``fuzzy-gym bench maps``: the 50 x 30 m occupancy grid and the bundled maps, each part
timed and printed (tests time nothing)."""

from __future__ import annotations

import json

from agents.bench import maps
from agents.cli import main


def test_bench_maps_prints_and_writes_each_part(tmp_path, capsys):
    path = tmp_path / "maps.json"
    assert main(["bench", "maps", "--repeat", "1", "--json", str(path)]) == 0
    printed = capsys.readouterr().out
    data = json.loads(path.read_text())
    large = data["large"]
    assert large["cells"] == [600, 1000] and large["resolution"] == 0.05  # 50 x 30 m at 5 cm
    assert large["obstacles"] > 50
    parts = ("load_map_s", "trace_s", "load_scenario_s", "from_scenario_s")
    assert all(large[k] > 0 for k in parts)
    assert large["total_s"] == large["load_scenario_s"] + large["from_scenario_s"]
    assert data["passed"] == (large["total_s"] <= maps.TARGET_S)
    assert [b["name"] for b in data["bundled"]] == ["office", "warehouse"]
    for word in ("load_map", "trace", "load_scenario", "from_scenario", "office", "warehouse"):
        assert word in printed
    assert ("pass" if data["passed"] else "MISS") in printed


def test_the_large_map_is_the_office_framed_by_unknown_space(tmp_path):
    from fuzzy_gym import load_scenario

    s = load_scenario(str(maps.write_large_map(tmp_path)))
    office = load_scenario("office")
    assert s.arena == (0.0, 0.0, 50.0, 30.0)
    assert len(s.obstacles) == len(office.obstacles)
