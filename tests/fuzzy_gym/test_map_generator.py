"""MapGenerator and what a drawn map skips: the same maps as generate_scenario, the far pair as
numpy computes it, the drawn scenario as the loader gives it, the free space as free_space's."""

import copy
import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import shapely

import fuzzy_gym.generate as gen
import fuzzy_gym.scenario as scenario_module
from fuzzy_gym import ScenarioError, generate_scenario
from fuzzy_gym.generate import MapGenerator
from fuzzy_gym.geometry import polygon_segments
from fuzzy_gym.scenario import drawn_scenario, free_space, load_scenario, parse_reachable

KWARGS = [{}, {"n_obstacles": 30, "concave_fraction": 1.0},
          {"n_obstacles": 60, "arena": (0.0, 0.0, 40.0, 30.0), "robot_radius": 0.3},
          {"n_obstacles": 5, "robot_radius": 0.005}, {"n_obstacles": 8, "n_events": (1, 2)}]


@pytest.mark.parametrize("kwargs", KWARGS)
def test_a_generator_draws_generate_scenarios_maps(kwargs):
    g = MapGenerator(**kwargs)
    for seed in range(3):
        drawn, made = g.draw(seed), generate_scenario(seed, **kwargs)
        assert drawn == made and drawn.to_dict() == made.to_dict()
        assert drawn == load_scenario(made.to_dict())  # every check passes


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_obstacles": -1}, "n_obstacles: must be an integer >= 0, got -1"),
    ({"concave_fraction": 2.0}, "concave_fraction: must be in [0, 1], got 2.0"),
    ({"arena": (0, 0, -1, 5)},
     "arena: expected xmin < xmax and ymin < ymax, got [0.0, 0.0, -1.0, 5.0]"),
    ({"n_events": (3, 1)}, "n_events: expected lo <= hi, got (3, 1)"),
    ({"arena": (0, 0, 0.8, 3)}, "arena: 0.8 x 3 m leaves no room for a start or a goal 0.4 m "
                                "(two robot radii) clear of its walls"),
])
def test_a_generator_refuses_its_arguments_as_generate_scenario_does(kwargs, message):
    with pytest.raises(ValueError) as made:
        generate_scenario(0, **kwargs)
    with pytest.raises(ValueError) as built:
        MapGenerator(**kwargs)
    assert str(built.value) == str(made.value) == message


def test_numpys_seed_objects_are_seeds():
    """What ``np.random.default_rng`` takes besides an integer (a ``SeedSequence``, a
    ``BitGenerator``, a ``RandomState``, a sequence of integers) seeds a map as numpy takes
    it: the map of the Generator numpy makes of each."""
    for seed in (np.random.SeedSequence(2), np.random.PCG64(5), np.random.RandomState(1),
                 [1, 2]):
        expected = generate_scenario(np.random.default_rng(copy.deepcopy(seed)), n_obstacles=4)
        drawn = generate_scenario(seed, n_obstacles=4)
        assert drawn.obstacles and len(drawn.obstacles) == len(expected.obstacles)
        for a, b in zip(drawn.obstacles, expected.obstacles, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(drawn.start, expected.start)


@pytest.mark.parametrize("rng", [-1, 1.5, True, np.True_, "3", [1, -2], [0.5]])
def test_a_seed_that_is_no_seed_is_refused_by_name(rng):
    """A seed is what numpy takes for one, less a bool; anything else names ``rng``."""
    for draw in (generate_scenario, MapGenerator().draw):
        with pytest.raises(ValueError, match=r"^rng: expected a numpy Generator, None or an "
                                             r"integer seed >= 0, got "):
            draw(rng)


def test_an_arena_too_small_for_an_empty_map_is_named():
    """No obstacle to lower: a 1 m arena whose start and goal always fall within the goal
    tolerance (0.3 m) of each other names the arena and the loader's last refusal."""
    with pytest.raises(ValueError, match=r"^arena: 1 x 1 m has no room for a map without "
                                         r"obstacles \(50 draws; the last refused: "
                                         r"goal_tolerance: "):
        generate_scenario(0, n_obstacles=0, arena=(0, 0, 1, 1))
    assert len(generate_scenario(0, n_obstacles=0, arena=(0, 0, 1.5, 1.5)).obstacles) == 0


def test_the_far_pairs_are_numpys():
    rng = np.random.default_rng(7)
    sets = [rng.uniform(0, 20, (64, 2)) for _ in range(20)]
    # repeated points and ties among distances: the order statistics around the percentile
    sets += [np.round(rng.uniform(0, 1, (int(rng.integers(2, 70)), 2)), 1) for _ in range(200)]
    for pts in sets:
        d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
        expected = np.argwhere(d >= np.quantile(d, 0.9))  # the pairs (i, j), row-major
        assert np.array_equal(gen._far_pairs(pts), expected[:, 0] * len(pts) + expected[:, 1])


def test_the_drawn_scenario_is_the_loaders():
    s = generate_scenario(3, n_obstacles=20)
    arrays = [np.asarray(o, dtype=float) for o in s.obstacles]
    # a repeated vertex and a closing one, which the loader drops
    arrays[0] = np.concatenate([arrays[0][:1], arrays[0], arrays[0][:1]])
    d = s.to_dict()
    drawn = drawn_scenario(s.name, s.arena, s.robot_radius, s.start, s.goal, arrays, s.max_steps)
    assert drawn == parse_reachable(d) == s
    assert repr(drawn.obstacles) == repr(s.obstacles)
    near = [s.goal[0] + 0.1, s.goal[1] + 0.1, 0.0]  # 0.14 m from the goal: the tolerance's
    with pytest.raises(ScenarioError) as told:
        drawn_scenario(s.name, s.arena, s.robot_radius, near, s.goal, arrays, s.max_steps)
    with pytest.raises(ScenarioError) as full:
        load_scenario({**d, "robot": {"radius": s.robot_radius, "start": near}})
    assert str(told.value) == str(full.value) and told.value.field == "goal_tolerance"


@pytest.mark.parametrize("seed", range(3))
def test_the_generators_free_space_is_free_spaces(seed):
    s = generate_scenario(seed, n_obstacles=40)
    r = 2.0 * s.robot_radius
    clear = shapely.box(*s.arena).buffer(-r, join_style="mitre")
    polygons = [shapely.polygons(np.asarray(o, dtype=float)) for o in s.obstacles]
    region = gen._free_region(clear, polygons, r)
    assert (shapely.to_wkb(shapely.normalize(region))
            == shapely.to_wkb(shapely.normalize(free_space(s.arena, s.obstacles, r))))
    parts = sorted(shapely.get_parts(region), key=lambda g: g.area, reverse=True)
    assert shapely.to_wkb(gen._largest_part(region)) == shapely.to_wkb(parts[0])
    assert gen._largest_part(shapely.Polygon()) is None


@pytest.mark.parametrize(("seed", "n", "pairs"), [(0, 10, 1), (4, 10, 2), (1, 10, 0), (0, 40, -1)])
def test_the_buffers_united_in_pairs_are_the_union_of_all(seed, n, pairs):
    # 10 obstacles: each buffer meets one other at most (pairs: those that meet), united in
    # pairs; 40: three or more meet (pairs -1), the union of all
    s = generate_scenario(seed, n_obstacles=n)
    r = 2.0 * s.robot_radius
    polys = np.array([shapely.polygons(np.asarray(o, dtype=float)) for o in s.obstacles])
    grown = shapely.buffer(polys, r, quad_segs=16)
    parts, every = gen._grown_parts(polys, grown, r), shapely.union_all(grown)
    # the same rings, vertex for vertex, once each starts at the same vertex
    assert (shapely.to_wkb(shapely.normalize(shapely.multipolygons(parts)))
            == shapely.to_wkb(shapely.normalize(shapely.multipolygons(shapely.get_parts(every)))))
    if pairs < 0:
        assert shapely.to_wkb(every) == shapely.to_wkb(shapely.multipolygons(parts))
    else:
        assert len(parts) == n - pairs
    clear = shapely.box(*s.arena).buffer(-r, join_style="mitre")
    inside = shapely.contains_properly(clear, parts)
    assert inside.any()  # holes put in alone (with the others cut from clear, if any)
    free = gen._clear_less(clear, parts)
    assert (shapely.to_wkb(shapely.normalize(free))
            == shapely.to_wkb(shapely.normalize(clear.difference(every))))


def test_polygon_segments_join_each_vertex_to_the_next():
    square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    triangle = np.array([[2.0, 0.0], [3.0, 0.0], [2.0, 1.0]])
    assert polygon_segments([square, triangle]).tolist() == [
        [0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0],
        [2, 0, 3, 0], [3, 0, 2, 1], [2, 1, 2, 0]]
    assert polygon_segments([]).shape == (0, 4)


def test_a_random_map_env_draws_by_its_map_kwargs_as_they_are_now():
    env = gym.make("FuzzyNav-Random-v0", map_kwargs={"n_obstacles": 3})
    env.reset(seed=1)
    u = env.unwrapped
    assert u.scenario == generate_scenario(u.map_seed, n_obstacles=3)
    u.map_kwargs["n_obstacles"] = 7  # a curriculum's next stage
    env.reset()
    assert len(u.scenario.obstacles) == 7
    assert u.scenario == generate_scenario(u.map_seed, n_obstacles=7)


def _numpy_convex(rng, centre, size):
    """A convex obstacle as numpy draws it: ``rng.uniform``'s angles, sorted, and radii, the
    points as numpy sums them, shapely's hull rounded to mm."""
    k = int(rng.integers(3, 8))
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radii = size * rng.uniform(0.55, 1.0, k)
    pts = centre + np.stack((radii * np.cos(angles), radii * np.sin(angles)), axis=1)
    ring = shapely.get_coordinates(shapely.convex_hull(shapely.polygons(pts)))[:-1]
    verts = np.round(ring, 3)
    return verts, verts.min(axis=0), verts.max(axis=0)


def test_a_convex_obstacle_is_numpys_and_shapelys():
    ours, theirs = np.random.default_rng(11), np.random.default_rng(11)
    for i in range(3000):
        centre, size = ours.uniform(0, 20, 2), float(ours.uniform(0.01, 3.0))
        theirs.uniform(0, 20, 2), theirs.uniform(0.01, 3.0)
        got, want = gen._random_convex(ours, centre, size), _numpy_convex(theirs, centre, size)
        for a, b in zip(got, want, strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b), i
    # collinear points: the compiled hull declines, shapely's line is what comes back
    verts, lo, hi, pts, ok = gen._convex_mm(np.zeros(2), 1.0, np.zeros(3), np.ones(3),
                                            np.zeros(3))
    assert not ok and len(verts) == 0 and np.array_equal(pts, np.full((3, 2), [0.55, 0.0]))


def test_the_drawn_vertices_are_the_loaders():
    rng = np.random.default_rng(4)
    for _ in range(500):  # small integer grids: repeated and closing vertices are frequent
        arrays = [rng.integers(0, 3, (int(rng.integers(3, 8)), 2)).astype(float)
                  for _ in range(int(rng.integers(1, 5)))]
        want = tuple(scenario_module._polygon_vertices(a.tolist(), "obstacles")
                     if len({tuple(v) for v in a.tolist()}) >= 3 else None for a in arrays)
        if None in want:
            continue
        assert scenario_module._drawn_vertices(arrays) == want


@pytest.mark.parametrize("seed", range(4))
def test_the_events_join_the_drawn_map_as_the_loader_reads_them(seed):
    g = MapGenerator(n_obstacles=8, n_events=(2, 3))
    s = g.draw(seed)
    assert len(s.events) >= 2
    plain = dataclasses.replace(s, events=())
    parsed = parse_reachable({**plain.to_dict(), "events": [e.to_dict() for e in s.events]})
    joined = scenario_module.with_drawn_events(plain, s.events)
    assert joined == parsed == s and repr(joined) == repr(parsed)
    # an event over the goal: the loader's error, word for word
    gx, gy = s.goal
    over = scenario_module.Event(((gx - 0.5, gy - 0.5), (gx + 0.5, gy - 0.5), (gx + 0.5, gy + 0.5),
                                  (gx - 0.5, gy + 0.5)), when_near=3.0)
    with pytest.raises(ScenarioError) as told:
        scenario_module.with_drawn_events(plain, (*s.events, over))
    with pytest.raises(ScenarioError) as full:
        load_scenario({**plain.to_dict(), "events": [e.to_dict() for e in (*s.events, over)]})
    assert str(told.value) == str(full.value)
