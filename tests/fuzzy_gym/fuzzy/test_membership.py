"""Fuzzy obstacles and goal (eqs. 1-10) on the paper's example polygon (Fig. 2)."""

import numpy as np
import pytest

from fuzzy_gym.fuzzy import membership as m
from fuzzy_gym.fuzzy.surfaces import SurfaceSet

PAPER_POLYGON = [(3, 2), (5, 4), (6, 3), (4, 2)]
SIGMA = 1.0


@pytest.fixture(scope="module")
def surf():
    # radius 0: the polygon itself (the robot's size is added elsewhere)
    return SurfaceSet.build([PAPER_POLYGON], (0, 0, 10, 10), radius=0.0)


def _r_alpha(surf, pts):
    pts = np.asarray(pts, dtype=float)
    return surf.evaluate(pts, np.zeros(len(pts), int))


def test_membership_is_one_inside_and_on_boundary(surf):
    r, _ = _r_alpha(surf, [(4.5, 2.8), (5.5, 3.5), (4.0, 2.0), (3.0, 2.0)])
    mu = m.obstacle_membership(r, SIGMA)
    np.testing.assert_allclose(mu, 1.0)
    np.testing.assert_allclose(m.triangular_obstacle_membership(r, SIGMA), 1.0)


def test_membership_decays_linearly_then_vanishes(surf):
    # below the edge (4,2)-(3,2)... the bottom edge y = 2 between x = 3 and 4: distance is 2 - y
    for dist in (0.1, 0.25, 0.6, 0.99):
        r, _ = _r_alpha(surf, [(3.5, 2.0 - dist)])
        assert r[0] == pytest.approx(dist)
        assert m.obstacle_membership(r, SIGMA)[0] == pytest.approx(1 - dist / SIGMA)
        assert m.generalized_surface(r, SIGMA)[0] == pytest.approx(1 - dist / SIGMA)
    r, _ = _r_alpha(surf, [(3.5, 0.5)])  # 1.5 m away
    assert m.obstacle_membership(r, SIGMA)[0] == 0.0
    assert m.generalized_surface(r, SIGMA)[0] == pytest.approx(-0.5)  # eq. 5 goes negative
    assert m.triangular_obstacle_membership(r, SIGMA)[0] == 0.0  # eq. 6 clips it


def test_gradient_facing_an_edge(surf):
    # edge (5,4)-(6,3) has outward normal (1,1)/sqrt(2); a point 0.5 m out from its middle
    n = np.array([1.0, 1.0]) / np.sqrt(2)
    p = np.array([5.5, 3.5]) + 0.5 * n
    r, alpha = _r_alpha(surf, [p])
    assert r[0] == pytest.approx(0.5)
    np.testing.assert_allclose(alpha[0], n, atol=1e-12)
    np.testing.assert_allclose(m.generalized_gradient(r, alpha, SIGMA)[0], -n / SIGMA, atol=1e-12)
    # eq. 3 with the triangular f: df(r/sigma)/dr = -1/sigma
    np.testing.assert_allclose(m.obstacle_membership_gradient(r, alpha, SIGMA)[0], -n / SIGMA,
                               atol=1e-6)


def test_gradient_facing_a_vertex(surf):
    # beyond vertex (6, 3), in the wedge between the normals of its two edges
    p = np.array([6.4, 2.9])
    r, alpha = _r_alpha(surf, [p])
    expected = (p - [6, 3]) / np.linalg.norm(p - [6, 3])
    assert r[0] == pytest.approx(np.linalg.norm(p - [6, 3]))
    np.testing.assert_allclose(alpha[0], expected, atol=1e-12)
    np.testing.assert_allclose(m.generalized_gradient(r, alpha, SIGMA)[0], -expected / SIGMA,
                               atol=1e-12)


def test_gradient_is_zero_inside(surf):
    r, alpha = _r_alpha(surf, [(4.5, 2.8)])
    np.testing.assert_allclose(m.generalized_gradient(r, alpha, SIGMA), 0.0)


def test_goal_cone_and_gradient():
    goal = np.array([2.0, 1.0])
    d = np.array([0.0, 0.5, 2.0, 3.0])
    np.testing.assert_allclose(m.goal_membership(d, 2.0), [1.0, 0.75, 0.0, 0.0])  # eq. 8
    np.testing.assert_allclose(m.generalized_goal_surface(d, 2.0), [1.0, 0.75, 0.0, -0.5])  # eq. 9
    g = m.goal_gradient(np.array([[5.0, 5.0], [2.0, 1.0]]), goal, 2.0)  # eq. 10
    np.testing.assert_allclose(g[0], np.array([-3.0, -4.0]) / 5.0 / 2.0)
    np.testing.assert_allclose(g[1], 0.0)


def test_reference_functions():
    r = np.array([0.0, 0.5, 1.0, 2.0])
    np.testing.assert_allclose(m.triangular(r), [1.0, 0.5, 0.0, 0.0])  # eq. 4
    np.testing.assert_allclose(m.exponential(r), np.exp(-r))
    assert m.check_reference_function(m.exponential) is m.exponential
    with pytest.raises(ValueError, match="f\\(0\\) must be 1"):
        m.check_reference_function(lambda x: 0.5 * np.ones_like(x))
    with pytest.raises(ValueError, match="non-increasing"):
        m.check_reference_function(lambda x: np.minimum(1.0, 0.5 + 0.5 * np.cos(x)))
    with pytest.raises(ValueError, match="continuous"):
        m.check_reference_function(lambda x: np.where(x < 1, 1.0, 0.0))
