"""The Voronoi diagram behind the crisp graph: the local update's zone tests and the ties'
distances say what shapely says."""

import numpy as np
import shapely

from fuzzy_gym import generate_scenario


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
