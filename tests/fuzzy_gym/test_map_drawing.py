"""Occupancy grids drawn like SLAM output: seeded, their places clear, the files map_server
reads, and the bundled maps the ones the drawing script writes."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from agents.grid_reference import grid_path_length
from fuzzy_gym import map_drawing
from fuzzy_gym.occupancy import load_map

ROOT = Path(__file__).resolve().parents[2]
SMALL = ("askew", "speckled", "unknown", "rock")


def test_same_seed_same_cells_another_seed_other_cells():
    a, b = map_drawing.draw("speckled", 3), map_drawing.draw("speckled", 3)
    c = map_drawing.draw("speckled", 4)
    assert np.array_equal(a.canvas.pixels(), b.canvas.pixels())
    assert not np.array_equal(a.canvas.pixels(), c.canvas.pixels())


@pytest.mark.parametrize("name", [*SMALL, "office", "warehouse"])
def test_places_are_clear_and_routes_join_them(name):
    d = map_drawing.draw(name, 1)
    for place, (x, y) in d.places.items():
        assert d.canvas.clearance(x, y) >= map_drawing.PLACE_CLEARANCE, place
    blocked = ~d.canvas.known | d.canvas.occupied
    a, b = d.pairs[0]
    length = grid_path_length(blocked, d.canvas.resolution, d.places[a], d.places[b], 0.2)
    assert length is not None and length >= math.dist(d.places[a], d.places[b])


def test_a_wall_is_a_strip_of_its_thickness_with_its_doors_open():
    cv = map_drawing.Canvas(4.0, 2.0, 0.05)
    cv.clear(box(0, 0, 4, 2))
    cv.wall((0.5, 1.0), (3.5, 1.0), 0.2, doors=[(1.0, 2.0)])
    column = cv.occupied[:, int(1.0 / 0.05)]  # x = 1.0: the wall
    assert column.sum() == 4  # 0.2 m of 5 cm cells
    assert not cv.occupied[:, int(2.0 / 0.05)].any()  # x = 2.0: in the door (1.5 to 2.5)
    assert cv.occupied[:, int(3.55 / 0.05)].sum() == 4  # past the end by half the thickness


def test_askew_wall_leans_by_its_angle():
    cv = map_drawing.Canvas(12.0, 4.0, 0.05)
    cv.clear(box(0, 0, 12, 4))
    cv.wall((1.0, 2.0), (11.0, 2.0), 0.1, askew_deg=3.0)
    rows = [np.flatnonzero(cv.occupied[:, j]).mean() for j in (40, 200)]  # x = 2 and x = 10
    rise = (rows[1] - rows[0]) * 0.05
    assert rise == pytest.approx(8.0 * math.tan(math.radians(3.0)), abs=0.05)


def test_hollow_rack_is_an_occupied_rim_round_an_unknown_inside():
    cv = map_drawing.Canvas(4.0, 4.0, 0.05)
    cv.clear(box(0, 0, 4, 4))
    cv.hollow(box(1, 1, 3, 3), rim=0.1)
    assert cv.occupied[20:22, 40].all() and not cv.known[40, 40]  # rim, inside
    assert cv.known[10, 10] and not cv.occupied[10, 10]  # the floor outside


def test_written_map_reads_back_as_drawn(tmp_path):
    d = map_drawing.draw("unknown", 2)
    path = map_drawing.write_map(d.canvas, tmp_path / "m.yaml", origin=(-3.0, 1.5))
    occ = load_map(path)
    assert occ.resolution == 0.05 and occ.origin[:2] == (-3.0, 1.5)
    assert occ.extent == pytest.approx((-3.0, 1.5, 17.0, 15.5))
    assert np.array_equal(occ.unknown, ~d.canvas.known)
    assert np.array_equal(occ.occupied, ~d.canvas.known | d.canvas.occupied)
    free = load_map(path, unknown="free")
    assert np.array_equal(free.occupied, d.canvas.known & d.canvas.occupied)


def test_bundled_maps_are_what_the_script_draws():
    spec = importlib.util.spec_from_file_location("draw_maps", ROOT / "benchmarks" / "draw_maps.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    files = script.files()
    assert len(files) == 2 * (3 + 6)  # per map: YAML, PNG, scenario, six routes
    for path, data in files.items():
        assert path.read_bytes() == data, path
        if path.suffix == ".png":
            assert len(data) < 300_000
            from PIL import Image

            values = set(np.unique(np.asarray(Image.open(path))).tolist())
            assert values == {map_drawing.OCCUPIED, map_drawing.UNKNOWN, map_drawing.FREE}
