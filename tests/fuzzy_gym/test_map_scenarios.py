"""Scenarios with ``map:``: the arena is the map's extent, the traced polygons the obstacles;
their refusals, events on top, the Scenario's equality, hashing and pickling, the env."""

from __future__ import annotations

import dataclasses
import pickle

import gymnasium as gym
import numpy as np
import pytest
from maps_helpers import image_of, raster, write_map
from shapely.geometry import box

import fuzzy_gym  # noqa: F401  (registers the ids)
from fuzzy_gym.scenario import ScenarioError, load_scenario


def _rooms():
    """10 x 6 m at 5 cm: two rooms, a wall with a door of 1 m at x = 5, a block, unknown space
    in the lower-left corner (row 0 at the bottom)."""
    shape = box(0, 0, 10, 6).difference(box(0.2, 0.2, 9.8, 5.8))
    shape = shape.union(box(4.9, 0, 5.1, 6).difference(box(4.8, 2.5, 5.2, 3.5)))
    shape = shape.union(box(7.0, 4.0, 8.0, 5.0))
    occupied = raster((120, 200), 0.05, shape)
    unknown = raster((120, 200), 0.05, box(0.2, 0.2, 1.5, 1.5))
    return occupied, unknown


SCENARIO = ("name: rooms\nmap: maps/rooms.yaml\nrobot: {radius: 0.2, start: [2.0, 4.0, 0.0]}\n"
            "goal: [8.0, 2.0]\n")


@pytest.fixture
def rooms(tmp_path):
    (tmp_path / "maps").mkdir()
    write_map(tmp_path / "maps", image_of(*_rooms()), name="rooms", origin=(-1.0, -1.0))
    path = tmp_path / "rooms.yaml"
    path.write_text(SCENARIO.replace("[2.0, 4.0", "[1.0, 3.0").replace("[8.0, 2.0]", "[7.0, 1.0]"))
    return path


def test_a_map_scenario_is_its_traced_polygons_in_the_maps_extent(rooms):
    s = load_scenario(rooms)
    assert s.arena == pytest.approx((-1.0, -1.0, 9.0, 5.0))  # 200 x 120 cells from (-1, -1)
    assert s.map is not None and s.map.path == str((rooms.parent / "maps/rooms.yaml").resolve())
    assert s.map.unknown == "occupied" and s.map.min_obstacle_area == 0.01
    assert len(s.obstacles) >= 2
    # the unknown corner counts as occupied: a point in it is inside an obstacle
    from shapely.geometry import Point

    assert any(p.covers(Point(-0.3, -0.3)) for p in s.obstacle_polygons())
    free = load_scenario({**_dict(rooms), "map_options": {"unknown": "free"}})
    assert not any(p.covers(Point(-0.3, -0.3)) for p in free.obstacle_polygons())


def _dict(path):
    from fuzzy_gym.files import read_yaml

    d = read_yaml(path)
    d["map"] = str(path.parent / d["map"])
    return d


def test_equality_hashing_and_pickling_ignore_the_grid_reference(rooms):
    s = load_scenario(rooms)
    back = pickle.loads(pickle.dumps(s))
    assert back == s and hash(back) == hash(s) and back.map == s.map
    plain = load_scenario(s.to_dict())  # the ordinary scenario: the same problem
    assert plain.map is None and plain == s and hash(plain) == hash(s)
    moved = dataclasses.replace(s, start=(1.2, 3.0, 0.0))
    assert moved.map == s.map
    with_event = s.with_events([{"add": [[3, 0], [3.5, 0], [3.5, 0.5]], "at_step": 5}])
    assert with_event.map == s.map and len(with_event.events) == 1


def test_a_dict_map_path_is_relative_to_the_current_directory(rooms, monkeypatch):
    from fuzzy_gym.files import read_yaml

    d = read_yaml(rooms)
    monkeypatch.chdir(rooms.parent)
    assert load_scenario(d).obstacles == load_scenario(rooms).obstacles
    monkeypatch.chdir(rooms.parent / "maps")
    with pytest.raises(ScenarioError, match=r"^maps/rooms.yaml: file: no such file"):
        load_scenario(d)


@pytest.mark.parametrize(("extra", "message"), [
    ("obstacles: []\n", "obstacles: not allowed with map:"),
    ("arena: [0, 0, 1, 1]\n", "arena: not allowed with map:"),
    ("map_options: {unknown: maybe}\n", "map_options.unknown: expected occupied or free"),
    ("map_options: {simplify: 0.2}\n", "map_options.simplify: 0.2 m is more than one cell"),
    ("map_options: {min_obstacle_area: -1}\n", "map_options.min_obstacle_area: expected a "
                                               "number >= 0"),
    ("map_options: {smooth: 1}\n", "map_options.smooth: unknown key"),
    ("map_options: 3\n", "map_options: expected a mapping"),
])
def test_map_fields_are_checked(rooms, extra, message):
    rooms.write_text(rooms.read_text() + extra)
    with pytest.raises(ScenarioError) as err:
        load_scenario(rooms)
    assert str(err.value).startswith(f"{rooms}: {message}")


def test_map_options_without_a_map_and_a_bad_map_value(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("name: s\narena: [0, 0, 5, 5]\nrobot: {radius: 0.2, start: [1, 1, 0]}\n"
                    "goal: [4, 4]\nmap_options: {unknown: free}\n")
    with pytest.raises(ScenarioError, match=r"s.yaml: map_options: given without map"):
        load_scenario(path)
    path.write_text("name: s\nmap: 3\nrobot: {radius: 0.2, start: [1, 1, 0]}\ngoal: [4, 4]\n")
    with pytest.raises(ScenarioError, match=r"s.yaml: map: expected the path of a map YAML"):
        load_scenario(path)


def test_a_bad_map_file_is_named_with_its_field(rooms):
    m = rooms.parent / "maps" / "rooms.yaml"
    m.write_text(m.read_text().replace("resolution: 0.05", "resolution: -1"))
    with pytest.raises(ScenarioError) as err:
        load_scenario(rooms)
    assert str(err.value) == f"{m}: resolution: must be positive, got -1"


@pytest.mark.parametrize(("field", "xy", "kind"), [
    ("robot.start", "[4.0, 1.0, 0.0]", "an occupied cell"),  # in the wall at x = 5 (map -1)
    ("goal", "[-0.5, -0.5]", "an unknown cell (map_options.unknown: occupied)"),
])
def test_a_start_or_goal_in_an_occupied_cell_is_refused(rooms, field, xy, kind):
    text = rooms.read_text()
    text = (text.replace("start: [1.0, 3.0, 0.0]", f"start: {xy}") if field == "robot.start"
            else text.replace("goal: [7.0, 1.0]", f"goal: {xy}"))
    rooms.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(rooms)
    assert str(err.value).startswith(f"{rooms}: {field}: point (")
    assert kind in str(err.value)


def test_events_on_top_of_a_map_and_the_env_runs_it(rooms):
    rooms.write_text(rooms.read_text() + "events:\n  - {add: [[2, 0], [2.5, 0], [2.5, 0.5]], "
                                         "at_step: 3}\n")
    env = gym.make("FuzzyNav-v0", scenario=str(rooms), render_mode="rgb_array")
    try:
        obs, info = env.reset(seed=0)
        assert env.unwrapped.scenario.map is not None
        n = len(env.unwrapped.obstacles)
        for _ in range(4):
            obs, *_ = env.step(np.zeros(2, dtype=np.float32))
        assert len(env.unwrapped.obstacles) == n + 1  # the event fired on top of the map
        frame = env.render()
    finally:
        env.close()
    assert frame.shape[2] == 3
    # the grid is drawn: the unknown corner's grey (185, 185, 190) under the half-transparent
    # polygon differs from a polygon drawn over the plain background
    h, w = frame.shape[:2]
    corner = frame[int(h * 0.9), int(w * 0.06)]
    free = frame[int(h * 0.667), int(w * 0.3)]  # (2, 1) in the map's frame: a free cell
    assert tuple(free) == (250, 250, 248)  # the background
    # neither the opaque obstacle colour nor the background: the grid shows through
    assert tuple(corner) not in ((70, 76, 92), (250, 250, 248))
