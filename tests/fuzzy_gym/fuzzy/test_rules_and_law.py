"""Rules I-IV (eqs. 13-16) and the centre-of-gravity law (eqs. 17-18) against hand computations."""

import numpy as np
import pytest

from fuzzy_gym.fuzzy import FuzzyParams, FuzzyPlanner
from fuzzy_gym.fuzzy.control_law import center_of_gravity
from fuzzy_gym.fuzzy.fuzzy_graph import eq_membership, fuzzy_edge_membership, gr_membership
from fuzzy_gym.fuzzy.rules import R_MINUS_90, attract_direction, drift_direction, shift_direction


def test_eq15_rotation_keeps_obstacle_i_on_the_left():
    np.testing.assert_array_equal(R_MINUS_90 @ [1.0, 0.0], [0.0, -1.0])  # clockwise by 90 degrees
    # obstacle i to the west (alpha_i points east, towards the robot), j to the east
    n = drift_direction(np.array([[1.0, 0.0]]), np.array([[-1.0, 0.0]]), sigma=2.0)
    np.testing.assert_allclose(n, [[0.0, 1.0]])  # north: i on the left-hand side
    n = drift_direction(np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]]), sigma=2.0)
    np.testing.assert_allclose(n, [[0.0, -1.0]])


def test_eq16_shift_and_eq14_attract():
    n_g = attract_direction(np.array([[0.0, 0.0]]), np.array([3.0, 4.0]))
    np.testing.assert_allclose(n_g, [[0.6, 0.8]])
    # goal to the north-east, obstacle to the south (alpha = +y): grad(Goal - Ob) = n_g + alpha
    # (on the obstacles' scale: the same at any sigma)
    n = shift_direction(n_g, np.array([[0.0, 1.0]]), 1.0)
    np.testing.assert_allclose(n, [[0.6, 1.8]] / np.linalg.norm([0.6, 1.8]))
    np.testing.assert_allclose(shift_direction(n_g, np.array([[0.0, 1.0]]), 2.5), n)


def test_eq12_memberships():
    assert eq_membership(np.array(0.0), 0.5) == 1.0
    assert eq_membership(np.array(0.25), 0.5) == 0.5
    assert gr_membership(np.array(0.3), 0.5) == 1.0
    assert gr_membership(np.array(-0.25), 0.5) == 0.5
    # min t-norm: Eq(0.1) = 0.8, Gr(0.2 - 0.4) = 0.6, Gr(0.1 - 0.4) = 0.4
    mu = fuzzy_edge_membership(np.array(0.2), np.array(0.1), np.array(0.4), 0.5, "min")
    assert mu == pytest.approx(0.4)
    mu = fuzzy_edge_membership(np.array(0.2), np.array(0.1), np.array(0.4), 0.5, "product")
    assert mu == pytest.approx(0.8 * 0.6 * 0.4)


def test_center_of_gravity_hand_computed():
    terms = [
        (np.array([0, 0]), np.array([0.5, 0.25]), 1.0, np.array([[1.0, 0.0], [0.0, 1.0]])),
        (np.array([0, 1]), np.array([0.25, 0.0]), 2.0, np.array([[-1.0, 0.0], [1.0, 0.0]])),
    ]
    v, den = center_of_gravity(2, terms)
    np.testing.assert_allclose(v[0], [(0.5 - 0.5) / 1.0, 0.25 / 1.0])
    np.testing.assert_allclose(v[1], [0.0, 0.0])  # zero total weight gives zero velocity
    np.testing.assert_allclose(den, [1.0, 0.0])


def test_eq18_defaults():
    p = FuzzyParams(v_att=0.4)
    assert p.rep == pytest.approx(0.4) and p.drift == pytest.approx(0.8)


@pytest.fixture(scope="module")
def corridor():
    # a 10 x 2 m corridor: the walls y = 0 and y = 2 are the two obstacles, goal far to the east
    return FuzzyPlanner([], (0, 0, 10, 2), (9.0, 1.0), 0.2,
                        FuzzyParams(v_att=0.5, sigma=1.0, eq_width=1.0, eq_tail=0.1, edge_width=2.0,
                                    gr_width=0.5))


def test_eq17_on_the_ridge_between_two_walls(corridor):
    # r = 0.8 to both walls: Ob = 0.2 each, opposite normals cancel; the edge has Eq(0) = 1 and
    # drifts east at V_drift = 1.0: V = (0.2*0.5*(+y) + 0.2*0.5*(-y) + 1*1.0*(+x)) / (0.2 + 0.2 + 1)
    np.testing.assert_allclose(corridor.velocity([3.0, 1.0]), [1.0 / 1.4, 0.0], atol=1e-9)


def test_eq17_off_the_ridge(corridor):
    # r = 0.5 to the floor (Ob = 0.5, pushes +y), 1.1 to the ceiling (Ob = 0); surfaces differ
    # by 0.6, Eq = max(1 - 0.6 / 1, 0.1 * (1 - 0.6 / 2)) = 0.4:
    # V = (0.5*0.5*(0, 1) + 0.4*1.0*(1, 0)) / (0.5 + 0.4)
    np.testing.assert_allclose(corridor.velocity([3.0, 0.7]), [0.4 / 0.9, 0.25 / 0.9], atol=1e-9)
    w = corridor.rule_weights([3.0, 0.7])
    assert w["avoid"][0] == pytest.approx(0.5) and w["drift"][0] == pytest.approx(0.4)


def test_eq_tail():
    x = np.array([0.0, 0.5, 1.5, 3.0])
    np.testing.assert_allclose(eq_membership(x, 1.0, 2.0, 0.1), [1.0, 0.5, 0.025, 0.0])


def test_speed_vanishes_at_the_goal(corridor):
    v = corridor.velocity(np.array([[9.0, 1.0], [8.9, 1.0], [8.5, 1.0]]))
    assert np.linalg.norm(v[0]) == 0.0
    assert 0 < np.linalg.norm(v[1]) < np.linalg.norm(v[2])  # converging to zero (Section 4.4)
    assert v[1, 0] > 0 and v[2, 0] > 0  # towards the goal, no overshoot


def test_params_are_validated():
    with pytest.raises(ValueError, match="sigma"):
        FuzzyParams(sigma=-1)
    with pytest.raises(ValueError, match="tnorm"):
        FuzzyParams(tnorm="max")
    with pytest.raises(ValueError, match="edge_width"):
        FuzzyParams(edge_width="wide")


def test_rule1_counts_a_ragged_wall_once_beside_a_small_obstacle():
    """A wall whose top is a sawtooth (teeth 0.1 m wide, 0.05 m high: dozens of convex parts,
    as a traced wall is) and a 0.2 x 0.2 m clump 0.75 m above it. Between them, 0.02 m off the
    clump's inflation, every wall part within sigma would add a repulsion of its own to eq. 17
    (their memberships sum to more than 5) and push the point up into the clump. Each part
    whose nearest point shares no free space with a stronger part's counts once: Rule I's
    weight is the clump's (0.98) and the wall's nearest part's (0.71), and the rules' velocity
    leads away from the clump."""
    xs = np.arange(2.0, 8.0 + 1e-9, 0.1)
    top = [(x, 1.0 + (0.05 if i % 2 else 0.0)) for i, x in enumerate(xs)]
    wall = [(2.0, 0.5), (8.0, 0.5)] + top[::-1]
    clump = [(4.9, 1.75), (5.1, 1.75), (5.1, 1.95), (4.9, 1.95)]
    s = {"name": "ragged", "arena": [0, 0, 10, 4], "robot": {"radius": 0.2, "start": [1, 2, 0.0]},
         "goal": [9, 2], "obstacles": [wall, clump]}
    p = FuzzyPlanner.from_scenario(s, guide_floor=0.0)
    x = np.array([5.0, 1.53])
    r, alpha = p.nearest_surfaces(x, k=2)
    assert r[0] == pytest.approx(0.02) and alpha[0] == pytest.approx([0.0, -1.0])
    assert p.obstacle_membership(x)[0].sum() > 5.0  # the parts' memberships, each counted
    avoid = p.rule_weights(x[None])["avoid"][0]
    assert avoid == pytest.approx((1 - 0.02) + (1 - r[1]), abs=1e-9)
    assert p.velocity(x) @ alpha[0] > 0.0  # away from the clump
