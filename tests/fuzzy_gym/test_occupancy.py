"""Occupancy grids: map_server's pixel rules, the image formats, every refusal, the tracing's
fidelity rule cell by cell on maps drawn to be hard."""

from __future__ import annotations

import numpy as np
import pytest
from maps_helpers import building, image_of, raster, write_map, write_pgm
from PIL import Image
from shapely.geometry import Polygon, box

from fuzzy_gym import occupancy
from fuzzy_gym.occupancy import cell_values, load_map
from fuzzy_gym.scenario import ScenarioError, check_polygon
from fuzzy_gym.trace import fidelity, trace_obstacles

TH = {"occupied_thresh": 0.65, "free_thresh": 0.196}


def _yaml(folder, image="m.pgm", **fields):
    base = {"image": image, "resolution": 0.05, "origin": "[0.0, 0.0, 0.0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    base.update(fields)
    text = "".join(f"{k}: {v}\n" for k, v in base.items() if v is not None)
    path = folder / "m.yaml"
    path.write_text(text)
    return path


# --- map_server's rule ------------------------------------------------------------------------


def test_trinary_thresholds_on_map_saver_values():
    # occ = 1 - v/255: 254 -> 0.0039 (free), 0 -> 1 (occupied), 205 -> 0.19608 (just above
    # free_thresh 0.196: unknown, map_saver's unknown grey), 100 -> 0.608 (between: unknown),
    # 80 -> 0.686 (> 0.65: occupied), 206 -> 0.19216 (< 0.196: free)
    gray = np.array([[254, 0, 205, 100, 80, 206]]) / 255.0
    v = cell_values(gray, None, "trinary", False, **TH)
    assert v.tolist() == [[0, 100, -1, -1, 100, 0]]
    # negate: occ = v/255, white occupied (80: occ 0.314, between the thresholds)
    v = cell_values(gray, None, "trinary", True, **TH)
    assert v.tolist() == [[100, 0, 100, -1, -1, 100]]


def test_scale_mode_values_between_the_thresholds_and_alpha():
    # 128: occ = 127/255 = 0.49804, (0.49804 - 0.196) / 0.454 = 0.6653 -> 67
    # 180: occ = 75/255 = 0.29412, (0.29412 - 0.196) / 0.454 = 0.2161 -> 22
    gray = np.array([[128, 180, 0, 254]]) / 255.0
    assert cell_values(gray, None, "scale", False, **TH).tolist() == [[67, 22, 100, 0]]
    # a pixel not fully opaque is unknown in scale mode, whatever its colour
    alpha = np.array([[1.0, 254 / 255, 0.0, 1.0]])
    assert cell_values(gray, alpha, "scale", False, **TH).tolist() == [[67, -1, -1, 0]]


def test_trinary_averages_alpha_in_as_a_fourth_channel():
    # white and transparent: shade = (3 * 254/255 + 0) / 4 = 0.747, occ 0.253: unknown;
    # black and transparent: shade 0, occ 1: occupied; white opaque: free
    gray = np.array([[254, 0, 254]]) / 255.0
    alpha = np.array([[0.0, 0.0, 1.0]])
    assert cell_values(gray, alpha, "trinary", False, **TH).tolist() == [[-1, 100, 0]]


def test_raw_mode_is_the_pixel_value_up_to_100():
    gray = np.array([[0, 50, 100, 101, 255]]) / 255.0
    assert cell_values(gray, None, "raw", False, **TH).tolist() == [[0, 50, 100, -1, -1]]
    assert cell_values(gray, None, "raw", True, **TH).tolist() == [[0, 50, 100, -1, -1]]


IMG = np.array([[0, 254, 205], [254, 254, 0]], dtype=np.uint8)  # row 0 = top of the map
EXPECTED = [[0, 0, 100], [100, 0, -1]]  # row 0 = bottom


@pytest.mark.parametrize("fmt", ["pgm", "p2", "png"])
def test_p5_p2_and_png_read_alike_with_row_0_at_the_bottom(tmp_path, fmt):
    occ = load_map(write_map(tmp_path, IMG, fmt=fmt, origin=(-1.0, 2.0)))
    assert occ.values.tolist() == EXPECTED
    assert occ.occupied.tolist() == [[False, False, True], [True, False, True]]
    assert occ.unknown.tolist() == [[False, False, False], [False, False, True]]
    assert occ.extent == pytest.approx((-1.0, 2.0, -0.85, 2.1))
    assert occ.cell_of(-0.96, 2.06) == (1, 0)  # the top-left pixel, black
    assert load_map(occ.path, unknown="free").occupied.tolist() == [[False, False, True],
                                                                    [True, False, False]]


def test_pgm_of_any_maxval_reads_exactly(tmp_path):
    # maxval 1000: 500 -> occ 0.5 (unknown), 300 -> 0.7 (occupied), 900 -> 0.1 (free)
    write_pgm(tmp_path / "m.pgm", np.array([[500, 300, 900]]), maxval=1000)
    occ = load_map(_yaml(tmp_path))
    assert occ.values.tolist() == [[-1, 100, 0]]
    write_pgm(tmp_path / "m.pgm", np.array([[500, 300, 900]]), plain=True, maxval=1000)
    assert load_map(_yaml(tmp_path)).values.tolist() == [[-1, 100, 0]]


def test_png_colour_alpha_palette_and_16_bit(tmp_path):
    # RGB (255, 0, 0): mean 85, occ 0.667 > 0.65: occupied; (0, 255, 255): mean 170, occ 0.333
    # unknown; white: free
    rgb = np.array([[[255, 0, 0], [0, 255, 255], [254, 254, 254]]], dtype=np.uint8)
    Image.fromarray(rgb).save(tmp_path / "c.png")
    assert load_map(_yaml(tmp_path, "c.png")).values.tolist() == [[100, -1, 0]]
    # grey + alpha in trinary: white transparent is unknown (alpha averaged in)
    la = np.array([[[254, 0], [254, 255], [0, 255]]], dtype=np.uint8)
    Image.fromarray(la).save(tmp_path / "la.png")
    assert load_map(_yaml(tmp_path, "la.png")).values.tolist() == [[-1, 0, 100]]
    # the same image in scale mode: a transparent pixel is unknown
    assert load_map(_yaml(tmp_path, "la.png", mode="scale")).values.tolist() == [[-1, 0, 100]]
    # a palette image reads as its colours
    Image.fromarray(IMG).convert("P").save(tmp_path / "p.png")
    assert load_map(_yaml(tmp_path, "p.png")).values.tolist() == EXPECTED
    # 16-bit grey: over 65535 (60000 -> occ 0.0845 free; 20000 -> occ 0.695 occupied)
    Image.fromarray(np.array([[60000, 20000]], dtype=np.uint16)).save(tmp_path / "g16.png")
    assert load_map(_yaml(tmp_path, "g16.png")).values.tolist() == [[0, 100]]


# --- refusals -----------------------------------------------------------------------------------


BAD_FIELDS = [
    ({"resolution": 0}, "resolution: must be positive"),
    ({"resolution": -0.05}, "resolution: must be positive"),
    ({"resolution": "fine"}, "resolution: expected a finite number"),
    ({"resolution": ".nan"}, "resolution: expected a finite number"),
    ({"resolution": None}, "resolution: required key is missing"),
    ({"origin": "[0.0, 0.0]"}, "origin: expected [x, y, yaw]"),
    ({"origin": "[0.0, x, 0.0]"}, "origin[1]: expected a finite number"),
    ({"origin": "[0.0, 0.0, 0.3]"}, "origin[2]: a yaw of 0.3 rad is not supported"),
    ({"origin": "[1.0e+308, 0.0, 0.0]"}, "origin[0]: 1e+308 is too far out"),
    ({"origin": "[0.0, -1.0e+300, 0.0]"}, "origin[1]: -1e+300 is too far out"),
    ({"negate": 2}, "negate: expected 0, 1, false or true"),
    ({"negate": "maybe"}, "negate: expected 0, 1, false or true"),
    ({"negate": None}, "negate: required key is missing"),
    ({"occupied_thresh": 1.5}, "occupied_thresh: must be between 0 and 1"),
    ({"free_thresh": 0.7}, "free_thresh: must be below occupied_thresh (0.65)"),
    ({"free_thresh": None}, "free_thresh: required key is missing"),
    ({"mode": "binary"}, "mode: expected trinary, scale or raw"),
    ({"image": "''"}, "image: expected a file name"),
    ({"image": None}, "image: required key is missing"),
    ({"image": "gone.pgm"}, "image: "),
    ({"elevation_image": "e.pgm"}, "elevation_image: unknown key"),
]


@pytest.mark.parametrize(("fields", "message"), BAD_FIELDS)
def test_every_bad_field_is_one_error_naming_the_file_and_the_field(tmp_path, fields, message):
    write_pgm(tmp_path / "m.pgm", IMG)
    path = _yaml(tmp_path, **fields)
    with pytest.raises(ScenarioError) as err:
        load_map(path)
    assert str(err.value).startswith(f"{path}: {message}")
    assert "\n" not in str(err.value)


BAD_IMAGES = [
    (b"P5\n3 2\n255\n\x00\x00", "truncated: 3 x 2 pixels need 6 bytes of pixel data"),
    (b"P5\n3 2\n255\n" + bytes(6) + b"more", "4 bytes after the pixel data"),
    (b"P2\n3 2\n255\n0 0 0 0 0\n", "3 x 2 pixels declared, 5 values given"),
    (b"P2\n3 2\n255\n0 0 0 0 0 256\n", "a pixel value (256) is above maxval 255"),
    (b"P2\n3 2\n255\n0 0 0 0 0 x\n", "a pixel value is not a number"),
    (b"P5\n3 2\n0\n" + bytes(6), "PGM maxval must be 1..65535"),
    (b"P5\n0 2\n255\n", "has no pixels (0 x 2)"),
    (b"P5\nthree 2\n255\n", "not a valid PGM header"),
    (b"\x89PNG\r\n\x1a\nnot really", "cannot be read as an image"),
    (b"just text", "cannot be read as an image (not a PGM, PNG or other format Pillow"),
]


@pytest.mark.parametrize(("data", "message"), BAD_IMAGES)
def test_an_unreadable_or_mismatched_image_names_the_image(tmp_path, data, message):
    (tmp_path / "m.pgm").write_bytes(data)
    path = _yaml(tmp_path)
    with pytest.raises(ScenarioError) as err:
        load_map(path)
    assert str(err.value).startswith(f"{path}: image: {tmp_path / 'm.pgm'}: ")
    assert message in str(err.value)


def test_sizes_are_bounded_by_the_limits(tmp_path, monkeypatch):
    # the defaults hold a 5,000 m^2 floor at 5 cm (2 million cells) well within them
    assert occupancy.MAX_MAP_CELLS >= 4 * 2_000_000
    assert occupancy.MAX_IMAGE_BYTES >= 4 * 2_000_000 * 4  # a P2 writes up to 4 bytes a pixel
    write_pgm(tmp_path / "m.pgm", np.zeros((40, 50), dtype=np.uint8))
    path = _yaml(tmp_path)
    monkeypatch.setattr(occupancy, "MAX_MAP_CELLS", 1999)
    with pytest.raises(ScenarioError, match=r"image: .*50 x 40 = 2,000 cells, more than the "
                                            r"limit of 1,999 \(MAX_MAP_CELLS\)"):
        load_map(path)
    monkeypatch.setattr(occupancy, "MAX_MAP_CELLS", 2000)
    monkeypatch.setattr(occupancy, "MAX_IMAGE_BYTES", 1000)
    with pytest.raises(ScenarioError, match="image: .*larger than the limit of 1000 bytes"):
        load_map(path)


def test_a_yaml_that_is_not_a_mapping_or_not_yaml(tmp_path):
    (tmp_path / "m.yaml").write_text("- a list\n")
    with pytest.raises(ScenarioError, match=r"m.yaml: <root>: expected a mapping"):
        load_map(tmp_path / "m.yaml")
    (tmp_path / "m.yaml").write_text("image: [\n")
    with pytest.raises(ScenarioError, match=r"m.yaml: <yaml>: not valid YAML"):
        load_map(tmp_path / "m.yaml")
    with pytest.raises(ScenarioError, match=r"gone.yaml: file: no such file"):
        load_map(tmp_path / "gone.yaml")


# --- tracing -----------------------------------------------------------------------------------


def _grid(occupied, unknown=None, res=0.05, unknown_as="occupied"):
    unknown = np.zeros_like(occupied) if unknown is None else unknown
    values = np.where(occupied, 100, np.where(unknown, -1, 0)).astype(np.int8)
    occ = occupied | (unknown if unknown_as == "occupied" else False)
    return occupancy.OccupancyMap(values=values, occupied=occ, unknown=unknown, resolution=res,
                                  origin=(0.0, 0.0, 0.0), unknown_as=unknown_as)


def _components(mask):
    """4-connected components of ``mask`` (label array, count)."""
    ndimage = pytest.importorskip("scipy.ndimage")
    return ndimage.label(mask)


@pytest.mark.parametrize("unknown_as", ["occupied", "free"])
def test_fidelity_cell_by_cell_on_a_hard_building(unknown_as):
    occupied, unknown = building()
    occ = _grid(occupied, unknown, unknown_as=unknown_as)
    polygons = trace_obstacles(occ, min_obstacle_area=0.0)
    uncovered, covered = fidelity(occ, polygons)
    assert len(uncovered) == 0 and len(covered) == 0
    for i, v in enumerate(polygons):
        check_polygon(v.tolist(), f"obstacles[{i}]")  # the scenario's polygon checks
        assert not Polygon(v).interiors


def test_fidelity_fails_on_polygons_that_break_it():
    """The check itself: a polygon grown 2 cells into free space, or one left out, is caught."""
    occ = _grid(raster((40, 60), 0.05, box(1.0, 0.5, 2.0, 1.5)))
    good = trace_obstacles(occ)
    assert [len(x) for x in fidelity(occ, good)] == [0, 0]
    grown = [np.asarray(Polygon(good[0]).buffer(0.1, join_style="mitre").exterior.coords)[:-1]]
    uncovered, covered = fidelity(occ, grown)
    assert len(uncovered) == 0 and len(covered) > 0  # the ring of cells 2 cells out
    uncovered, covered = fidelity(occ, [])
    assert len(uncovered) == occ.occupied.sum() == 400 and len(covered) == 0


def test_specks_below_the_minimum_area_are_dropped_and_nothing_else():
    occupied, unknown = building(speckle=0.004)
    occ = _grid(occupied, unknown)
    polygons = trace_obstacles(occ)  # default: specks below 0.01 m^2
    uncovered, covered = fidelity(occ, polygons)
    assert len(covered) == 0
    labels, _ = _components(occ.occupied)
    sizes = np.bincount(labels.ravel())
    # every cell left uncovered is in a speck: a component of at most 5 cells (its outline, the
    # corners cut, below 0.01 m^2 at 5 cm)
    assert len(uncovered) > 100
    assert sizes[labels[uncovered[:, 0], uncovered[:, 1]]].max() <= 5
    assert len(polygons) < len(trace_obstacles(occ, min_obstacle_area=0.0)) - 100


def test_an_askew_wall_comes_out_as_a_few_straight_edges():
    # a wall 0.2 m thick, 8 m long, 4 degrees askew: a staircase of 14 steps in the grid
    from shapely import affinity

    wall = affinity.rotate(box(1.0, 2.0, 9.0, 2.2), 4, origin=(5.0, 2.1))
    occ = _grid(raster((80, 200), 0.05, wall))
    (stairs,) = trace_obstacles(occ, simplify=0.0)
    (simple,) = trace_obstacles(occ)
    assert len(stairs) >= 40
    assert len(simple) <= 8
    assert [len(x) for x in fidelity(occ, [simple])] == [0, 0]
    # its long edges follow the wall within a cell: the wall's own direction, 4 degrees
    edges = np.diff(np.vstack([simple, simple[:1]]), axis=0)
    longest = edges[np.argsort(-np.hypot(*edges.T))[:2]]
    angles = np.degrees(np.arctan2(longest[:, 1], longest[:, 0])) % 180
    assert np.allclose(angles, 4.0, atol=0.5)


def test_rooms_with_doors_are_cut_into_simple_pieces():
    # a 10 x 8 m floor of four rooms: the wall region has 4 holes, each door 1 m
    walls = box(0, 0, 10, 8).difference(box(0.2, 0.2, 9.8, 7.8))
    inner = box(4.9, 0, 5.1, 8).union(box(0, 3.9, 10, 4.1))
    doors = [box(4.8, 1.5, 5.2, 2.5), box(4.8, 5.5, 5.2, 6.5), box(2.0, 3.8, 3.0, 4.2)]
    shape = walls.union(inner).difference(box(7.0, 3.8, 8.0, 4.2))
    for d in doors:
        shape = shape.difference(d)
    occ = _grid(raster((160, 200), 0.05, shape))
    polygons = trace_obstacles(occ)
    assert len(polygons) >= 2
    assert all(not Polygon(v).interiors for v in polygons)
    assert [len(x) for x in fidelity(occ, polygons)] == [0, 0]
    total = sum(Polygon(v).area for v in polygons)
    assert total == pytest.approx(occ.occupied.sum() * 0.05**2, rel=0.02)


def test_image_to_polygons_through_a_file(tmp_path):
    occupied, unknown = building()
    path = write_map(tmp_path, image_of(occupied, unknown), fmt="pgm")
    occ = load_map(path)
    assert np.array_equal(occ.occupied, occupied | unknown)
    assert np.array_equal(occ.unknown, unknown)
    assert [len(x) for x in fidelity(occ, trace_obstacles(occ, min_obstacle_area=0.0))] == [0, 0]


def test_trace_options_are_checked():
    occ = _grid(raster((20, 20), 0.05, box(0.2, 0.2, 0.8, 0.8)))
    with pytest.raises(ScenarioError, match=r"simplify: 0.1 m is more than one cell \(0.05 m\)"):
        trace_obstacles(occ, simplify=0.1)
    with pytest.raises(ScenarioError, match="min_obstacle_area: expected a number >= 0"):
        trace_obstacles(occ, min_obstacle_area=-1)
    assert trace_obstacles(_grid(np.zeros((5, 5), dtype=bool))) == []


def test_a_wall_one_cell_thick_drawn_diagonally_stays_one_wall():
    # 8-connected lines as a scanner leaves them: cells that touch only at corners, 45 and 20
    # degrees; each is one obstacle (not a row of dropped specks) and keeps its thickness
    g = np.zeros((70, 70), dtype=bool)
    for k in range(30):
        g[3 + k, 3 + k] = True
    for k in range(55):
        g[40 + round(k * np.tan(np.radians(20))), 5 + k] = True
    occ = _grid(g)
    polygons = trace_obstacles(occ)
    assert len(polygons) == 2
    assert [len(x) for x in fidelity(occ, polygons)] == [0, 0]
    areas = sorted(Polygon(v).area / 0.05**2 for v in polygons)  # in cells
    assert areas[0] > 0.9 * 30 and areas[1] > 0.9 * 55  # not collapsed into a wedge


def test_a_slam_map_inside_unknown_space():
    # as SLAM leaves a floor: unknown all around an irregular outline of walls two cells thick,
    # rooms inside; with unknown counted occupied the exterior and the walls are one region
    # whose holes are the rooms, cut into simple pieces
    from shapely import affinity

    outline = affinity.rotate(box(1.0, 1.0, 13.0, 8.0), 2.5).union(box(9.0, 6.0, 14.0, 9.5))
    inside = outline.buffer(-0.1)
    walls = outline.difference(inside).union(box(6.0, 0.0, 6.1, 10.0).intersection(outline))
    walls = walls.difference(box(5.5, 3.0, 6.5, 4.0))  # a door in the inner wall
    rows, cols = 200, 300
    occupied = raster((rows, cols), 0.05, walls)
    unknown = ~raster((rows, cols), 0.05, outline) & ~occupied
    for unknown_as in ("occupied", "free"):
        occ = _grid(occupied, unknown, unknown_as=unknown_as)
        polygons = trace_obstacles(occ)
        assert all(not Polygon(v).interiors for v in polygons)
        assert [len(x) for x in fidelity(occ, polygons)] == [0, 0]
        if unknown_as == "occupied":  # the exterior: covered whole, cut around the rooms
            assert len(polygons) >= 2
        inside_map = np.all([(v >= 0).all() and (v[:, 0] <= 15).all() and (v[:, 1] <= 10).all()
                             for v in polygons])
        assert inside_map  # within the map's extent, the arena
