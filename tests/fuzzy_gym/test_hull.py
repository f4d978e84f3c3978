"""The compiled convex hull gives shapely's ring vertex for vertex, or says it cannot."""

import numpy as np
import pytest
import shapely

from fuzzy_gym.hull import hull_ring


def _shapely_ring(points: np.ndarray) -> np.ndarray:
    return shapely.get_coordinates(shapely.convex_hull(shapely.multipoints(points)))


@pytest.mark.parametrize("kind", ["float", "grid", "mm"])
def test_hull_ring_is_shapely_ring(kind):
    rng = np.random.default_rng(0)
    answered = 0
    for _ in range(2000):
        k = int(rng.integers(3, 12))
        if kind == "float":
            pts = rng.uniform(-5.0, 5.0, (k, 2))
        elif kind == "grid":  # repeated and collinear points on a 4 x 4 grid
            pts = rng.integers(0, 4, (k, 2)).astype(float)
        else:
            pts = np.round(rng.uniform(0.0, 20.0, (k, 2)), 3)
        ring = hull_ring(pts)
        if ring is None:  # an exactly collinear turn: GEOS decides it in extended precision
            continue
        answered += 1
        np.testing.assert_array_equal(ring, _shapely_ring(pts))
    # random points are answered but for a few; on the grid, most collinear turns are left
    assert answered >= (1990 if kind != "grid" else 300)


def test_hull_ring_of_a_square_with_inner_and_repeated_points():
    pts = np.array([(1, 1.1), (0, 0), (2, 0), (0.5, 0.7), (2, 2), (0, 2), (2, 2), (1.3, 0.4)],
                   float)
    square = [(0, 0), (0, 2), (2, 2), (2, 0), (0, 0)]  # lowest-leftmost first, clockwise, closed
    np.testing.assert_array_equal(hull_ring(pts), square)
    # a point on the bottom edge (exactly collinear, decided exactly): dropped, as shapely does
    np.testing.assert_array_equal(hull_ring(np.r_[pts, [(1.0, 0.0)]]), square)
    # on the diagonal of the square (the filter cannot decide it): left to shapely
    assert hull_ring(np.r_[pts, [(1.0, 1.0)]]) is None


def test_hull_ring_refuses_what_is_no_polygon():
    assert hull_ring(np.array([(0, 0), (1, 1), (2, 2)], float)) is None  # a line
    assert hull_ring(np.array([(0, 0), (0, 0), (1, 0)], float)) is None  # two distinct points
    assert hull_ring(np.random.default_rng(1).uniform(0, 1, (60, 2))) is None  # GEOS reduces it
