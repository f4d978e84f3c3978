"""The Voronoi diagram behind the crisp graph: the compiled Delaunay triangulation gives GEOS's
triangles corner for corner and in order; the local update's zone tests say what shapely says."""

import numpy as np
import pytest
import shapely

from fuzzy_gym import generate_scenario
from fuzzy_gym.fuzzy.crisp_graph import sample_boundaries, unique_points, voronoi_edges
from fuzzy_gym.fuzzy.delaunay import GEOS_VERSION, delaunay_triangles

_SAME_GEOS = tuple(shapely.geos_version[:2]) == GEOS_VERSION


def _geos(points: np.ndarray) -> np.ndarray:
    """``(T, 3, 2)``: shapely's triangles' corners, in its order."""
    tri = shapely.delaunay_triangles(shapely.linestrings(points))
    return shapely.get_coordinates(tri).reshape(-1, 4, 2)[:, :3]


def _sites(kind: str) -> np.ndarray:
    rng = np.random.default_rng(3)
    if kind == "grid":  # every square cocircular: GEOS's diagonals depend on its insertion order
        g = np.arange(12) * 0.25
        return np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    if kind == "circle":  # every site on one circle, and its centre
        t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        return np.r_[np.c_[np.cos(t), np.sin(t)], [[0.0, 0.0]]]
    if kind == "random":
        return rng.uniform(-5, 5, (500, 2))
    if kind == "collinear":  # on one line in exact arithmetic, rounded off it: slivers
        x = np.linspace(0, 1, 30)
        return np.c_[x, 0.3 * x + 0.1]
    if kind == "flat":  # exactly on one horizontal line: no triangle at all
        return np.c_[np.linspace(0, 1, 30), np.zeros(30)]
    if kind == "near_repeats":  # a fifth of the sites again, 1e-12 away
        p = rng.uniform(0, 1, (200, 2))
        return np.r_[p, p[:40] + rng.choice([-1e-12, 1e-12], (40, 2))]
    if kind == "far_and_fine":  # a grid 1e-6 apart, 1e6 m from the origin
        g = np.arange(8) * 1e-6 + 1e6
        return np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    if kind == "rotated_l":  # the samples of a rotated L-shaped obstacle, without the walls
        t = 0.7
        rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        ell = np.array([[0, 0], [2, 0], [2, 0.5], [0.5, 0.5], [0.5, 2], [0, 2.0]]) @ rot.T + 4
        return sample_boundaries([ell], (0, 0, 10, 10), 0.07, walls=False)
    sc = generate_scenario(int(kind), n_obstacles=12)  # boundary samples of a map
    return sample_boundaries([np.asarray(o) for o in sc.obstacles], sc.arena, 0.1)


@pytest.mark.skipif(not _SAME_GEOS, reason="another GEOS release: shapely's triangles are used")
@pytest.mark.parametrize("kind", ["grid", "circle", "random", "collinear", "flat", "near_repeats",
                                  "far_and_fine", "rotated_l", "4", "17"])
def test_triangles_are_geos_corner_for_corner(kind):
    sites = unique_points(_sites(kind))[0]
    ids = delaunay_triangles(sites)
    assert ids is not None
    expected = _geos(sites)
    assert ids.shape == (len(expected), 3)
    np.testing.assert_array_equal(sites[ids], expected)


def _hard_sites(kind: str) -> np.ndarray:
    """Sites whose in-circle and orientation tests are ties or near ties in doubles."""
    g = np.arange(9) * 0.07
    grid = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    if kind == "rotated_grid":  # cocircular squares, rounded off their circles
        t = np.pi / 6
        return grid @ np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]).T
    if kind == "hex":  # every site on six neighbours' circles
        return np.array([[i * 0.1 + (j % 2) * 0.05, j * 0.1 * np.sqrt(3) / 2]
                         for i in range(12) for j in range(12)])
    if kind == "rings":  # three circles of 100 sites, one centre, and an offset copy
        t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
        c = np.c_[np.cos(t), np.sin(t)]
        return np.r_[c, 0.5 * c, c + 3.0]
    if kind == "two_lines":  # two parallel rows of sites, staggered
        x = np.linspace(0, 1, 40)
        return np.r_[np.c_[x, np.zeros(40)], np.c_[x + 0.0125, np.full(40, 1e-3)]]
    if kind == "nested_walls":  # a box's wall samples around a smaller box's
        outer = shapely.segmentize(shapely.box(0, 0, 6, 6).exterior, 0.0667)
        inner = shapely.segmentize(shapely.box(1.8, 1.8, 3.6, 3.0).exterior, 0.0667)
        return np.r_[shapely.get_coordinates(outer), shapely.get_coordinates(inner)]
    return np.random.default_rng(5).uniform(0, 1, (300, 2)) * 1e-150  # tiny: no underflow


@pytest.mark.skipif(not _SAME_GEOS, reason="another GEOS release: shapely's triangles are used")
@pytest.mark.parametrize("kind", ["rotated_grid", "hex", "rings", "two_lines", "nested_walls",
                                  "tiny"])
def test_near_ties_are_decided_as_geos_decides_them(kind):
    sites = unique_points(_hard_sites(kind))[0]
    ids = delaunay_triangles(sites)
    assert ids is not None
    expected = _geos(sites)
    assert len(expected) > len(sites) // 2
    np.testing.assert_array_equal(sites[ids], expected)


def test_unsorted_or_repeated_sites_are_left_to_geos():
    sites = unique_points(_sites("random"))[0]
    assert (delaunay_triangles(sites) is not None) == _SAME_GEOS
    assert delaunay_triangles(sites[::-1]) is None
    assert delaunay_triangles(np.r_[sites[:1], sites]) is None
    assert delaunay_triangles(sites[:2]) is None
    # the Voronoi edges of unordered sites are still shapely's (through GEOS itself)
    a, b = voronoi_edges(sites, (-5, -5, 5, 5))
    ra, rb = voronoi_edges(sites[np.random.default_rng(0).permutation(len(sites))], (-5, -5, 5, 5))
    assert len(a) > 900
    key = lambda p, q: np.sort(np.round(np.c_[p, q], 9).view(complex), axis=1)  # noqa: E731
    assert {tuple(r) for r in key(a, b)} == {tuple(r) for r in key(ra, rb)}


@pytest.mark.parametrize("seed", [0, 3, 11])
def test_the_voronoi_edges_are_the_same_on_either_triangulation(seed, monkeypatch):
    """The Voronoi edges of a map's samples are the same to the last bit whether the compiled
    triangulation is ready (loaded or compiled here) or GEOS's is used."""
    from fuzzy_gym import compile_ahead

    sites = _sites(str(seed))
    arena = generate_scenario(seed, n_obstacles=12).arena
    monkeypatch.setattr(compile_ahead, "ready", lambda name: True)
    a, b = voronoi_edges(sites, arena)
    monkeypatch.setattr(compile_ahead, "ready", lambda name: False)
    ga, gb = voronoi_edges(sites, arena)
    assert len(a) > 1000
    assert a.tobytes() == ga.tobytes() and b.tobytes() == gb.tobytes()


def test_zone_tests_of_the_local_update_are_shapelys():
    """The local update's "within d of the new obstacle" (compiled, shapely near the bound) says
    what shapely's distance says, for segments and points, crossing, inside, near and far."""
    from fuzzy_gym.fuzzy.crisp_graph import segments_within

    rng = np.random.default_rng(7)
    ring = np.array([[2.0, 2.0], [3.0, 2.0], [3.0, 2.6], [2.4, 2.3], [2.0, 3.0], [2.0, 2.0]])
    poly = shapely.Polygon(ring)
    a = rng.uniform(0, 5, (4000, 2))
    b = a + rng.normal(0, 0.8, (4000, 2))
    # a segment exactly 0.5 from the obstacle's lower side: on the bound itself
    a[0], b[0] = [2.2, 1.5], [2.8, 1.5]
    for d in (0.0, 0.5, np.nextafter(0.5, 0), 1.3):
        for p, q in ((a, b), (a, a)):
            geoms = shapely.points(p) if p is q else shapely.linestrings(np.stack([p, q], 1))
            expected = shapely.distance(poly, geoms) <= d
            np.testing.assert_array_equal(segments_within(poly, ring, p, q, d), expected)
            assert 0 < expected.sum() < len(p)


def test_tie_distances_are_shapelys_bit_for_bit():
    """The distances that break a tie between two surfaces (a point equidistant from two walls)
    are shapely's, to the last bit, wherever the point lies clear of the polygon."""
    from fuzzy_gym import FuzzyPlanner
    from fuzzy_gym.fuzzy.crisp_graph import geos_distances

    planner = FuzzyPlanner.from_scenario(generate_scenario(5, n_obstacles=15))
    sf = planner.surfaces
    rng = np.random.default_rng(5)
    points = rng.uniform(planner.arena[0], planner.arena[2], (5000, 2))
    surface = rng.integers(0, len(sf), 5000)
    expected = shapely.distance(sf.geometries()[surface], shapely.points(points))
    d, sure = geos_distances(sf.seg_a, sf.seg_b, np.asarray(sf.is_polygon, bool), points,
                            surface)
    assert not sure  # some of the points lie inside an obstacle: shapely must answer
    clear = expected > 1e-6
    assert clear.sum() > 4000
    np.testing.assert_array_equal(d[clear], expected[clear])
    d, sure = geos_distances(sf.seg_a, sf.seg_b, np.asarray(sf.is_polygon, bool),
                            points[clear], surface[clear])
    assert sure
