"""``fuzzy-gym import-map`` and map scenarios on the command line: the round trip, the one-line
errors (exit 2), ``validate`` of map scenarios and map YAMLs, ``evaluate`` on a map."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from agents.cli import main
from fuzzy_gym.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "fuzzy_gym"))
from maps_helpers import image_of, raster, write_map  # noqa: E402


@pytest.fixture
def office(tmp_path):
    """8 x 5 m at 5 cm: a wall with a 1 m door at x = 4, a block; a scenario beside it."""
    shape = box(0, 0, 8, 5).difference(box(0.2, 0.2, 7.8, 4.8))
    shape = shape.union(box(3.9, 0, 4.1, 5).difference(box(3.8, 2.0, 4.2, 3.0)))
    shape = shape.union(box(5.5, 3.0, 6.5, 4.0))
    occupied = raster((100, 160), 0.05, shape)
    path = write_map(tmp_path, image_of(occupied), name="office", fmt="png")
    (tmp_path / "scen.yaml").write_text("name: office\nmap: office.yaml\n"
                                        "robot: {radius: 0.2, start: [1.0, 1.0, 0.0]}\n"
                                        "goal: [7.0, 1.0]\n")
    return path


def _one_error(capsys) -> str:
    out, err = capsys.readouterr()
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


def test_import_map_round_trip(office, tmp_path, capsys):
    out = tmp_path / "imported.yaml"
    assert main(["import-map", str(office), "--out", str(out), "--start", "1", "1", "0",
                 "--goal", "7", "1"]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: office, ")
    written = load_scenario(out)
    traced = load_scenario(tmp_path / "scen.yaml")
    assert written.map is None and written.name == "office"
    assert written.arena == traced.arena and written.start == traced.start
    assert len(written.obstacles) == len(traced.obstacles)
    for a, b in zip(written.obstacles, traced.obstacles, strict=True):
        assert np.allclose(a, b, atol=1e-6)  # written to a micrometre
    assert out.read_text().startswith("# traced from office.yaml by fuzzy-gym import-map")


def test_import_map_places_start_and_goal_far_apart_in_free_space(office, tmp_path, capsys):
    out = tmp_path / "imported.yaml"
    assert main(["import-map", str(office), "--out", str(out)]) == 0
    s = load_scenario(out)  # valid: clear of every obstacle and reachable
    # the farthest pair of free points lies in opposite rooms, 0.3 m (radius and margin) in
    assert s.start[0] < 3.9 < 4.1 < s.goal[0] or s.goal[0] < 3.9 < 4.1 < s.start[0]
    assert np.hypot(s.goal[0] - s.start[0], s.goal[1] - s.start[1]) > 7.0
    heading = np.arctan2(s.goal[1] - s.start[1], s.goal[0] - s.start[0])
    assert s.start[2] == pytest.approx(heading, abs=1e-6)


def test_import_map_never_replaces_a_file_silently(office, tmp_path, capsys):
    out = tmp_path / "imported.yaml"
    out.write_text("keep me\n")
    assert main(["import-map", str(office), "--out", str(out)]) == 2
    assert "exists (give --force to replace it)" in _one_error(capsys)
    assert out.read_text() == "keep me\n"
    assert main(["import-map", str(office), "--out", str(out), "--force"]) == 0
    assert load_scenario(out).name == "office"


@pytest.mark.parametrize(("argv", "words"), [
    (["--simplify", "0.2"], "error: --simplify: 0.2 m is more than one cell (0.05 m)"),
    (["--radius", "-1"], "error: --radius: must be positive"),
    (["--start", "4", "1", "0", "--goal", "7", "1"], "error: --start: "),
    (["--name", "a/b"], "error: --name: "),
])
def test_import_map_option_errors_name_the_option(office, tmp_path, capsys, argv, words):
    assert main(["import-map", str(office), "--out", str(tmp_path / "o.yaml"), *argv]) == 2
    assert _one_error(capsys).startswith(words)
    assert not (tmp_path / "o.yaml").exists()


def test_a_bad_map_is_one_line_naming_the_map_file(office, tmp_path, capsys):
    office.write_text(office.read_text().replace("resolution: 0.05", "resolution: 0"))
    assert main(["import-map", str(office), "--out", str(tmp_path / "o.yaml")]) == 2
    assert _one_error(capsys) == f"error: {office}: resolution: must be positive, got 0\n"
    assert main(["validate", str(tmp_path / "scen.yaml")]) == 2
    assert _one_error(capsys) == (f"error: {tmp_path / 'office.yaml'}: resolution: must be "
                                  "positive, got 0\n")
    assert main(["validate", str(office)]) == 2
    assert _one_error(capsys) == f"error: {office}: resolution: must be positive, got 0\n"


def test_validate_takes_map_scenarios_and_map_yamls(office, tmp_path, capsys):
    assert main(["validate", str(tmp_path / "scen.yaml"), str(office)]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0] == "ok office"
    assert lines[1].startswith(f"ok map {office}: 160 x 100 cells at 0.05 m (8 x 5 m), ")
    assert err == ""
    scen = tmp_path / "scen.yaml"
    scen.write_text(scen.read_text().replace("start: [1.0, 1.0, 0.0]", "start: [4.0, 1.0, 0.0]"))
    assert main(["validate", str(scen)]) == 2
    assert _one_error(capsys).startswith(f"error: {scen}: robot.start: point (4, 1) lies in an "
                                         "occupied cell of the map")


def test_evaluate_runs_a_map_scenario(office, tmp_path, capsys):
    assert main(["evaluate", "--scenario", str(tmp_path / "scen.yaml"), "--agent", "fuzzy",
                 "--episodes", "1", "--seed", "0", "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    (ep,) = result["episodes"]
    assert ep["scenario"] == "office"
    assert ep["success"] and not ep["collision"], ep  # through the door to the other room


def test_demo_draws_a_map_scenario_over_its_grid(office, tmp_path, capsys):
    png = tmp_path / "demo.png"
    assert main(["demo", "--scenario", str(tmp_path / "scen.yaml"), "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert "success         True" in out and f"wrote {png}" in out
    # the trajectory plot draws the grid under the polygons: an image of its cells
    from agents.plots import draw_runs
    from fuzzy_gym.plots import new_figure

    for scenario, images in ((load_scenario(tmp_path / "scen.yaml"), 1),
                             (load_scenario("u_trap"), 0)):
        ax = new_figure().add_subplot(1, 1, 1)
        draw_runs(ax, scenario, [])
        assert len(ax.images) == images


def test_an_output_never_replaces_the_map_file(office, tmp_path, capsys):
    before = office.read_text()
    assert main(["evaluate", "--scenario", str(tmp_path / "scen.yaml"), "--agent", "fuzzy",
                 "--episodes", "1", "--json", str(office)]) == 2
    assert "writing it would replace the input" in _one_error(capsys)
    assert main(["demo", "--scenario", str(tmp_path / "scen.yaml"), "--out",
                 str(tmp_path / "office.png")]) == 2  # the map's image
    assert "--out: expected" not in _one_error(capsys)
    assert office.read_text() == before
    image = tmp_path / "office.png"
    data = image.read_bytes()
    assert main(["import-map", str(office), "--out", str(image), "--force"]) == 2
    assert "writing it would replace the input" in _one_error(capsys)
    assert image.read_bytes() == data


@pytest.mark.parametrize("name", ["2024", "null", "a #b", "bad: name", "- x", "[x]", "it's"])
def test_import_map_keeps_a_name_yaml_would_read_as_something_else(office, tmp_path, name):
    # a map saved as 2024.yaml names the scenario 2024: written plain it would load as a number
    out = tmp_path / "named.yaml"
    assert main(["import-map", str(office), "--out", str(out), "--name", name]) == 0
    assert load_scenario(out).name == name
