"""The compiled parts of the planner: their scalar equations, their tables and their threads."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.fuzzy import graph, membership, rules
from fuzzy_gym.fuzzy.field import new_scratch


def test_import_compiles_nothing():
    code = ("import fuzzy_gym\nfrom fuzzy_gym.fuzzy import field, rules\n"
            "from fuzzy_gym import geometry\n"
            "assert not field.field_batch.signatures and not rules.drift_along_edges.signatures\n"
            "assert not geometry.scan_segments.signatures\nprint('clean')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "clean"


X = np.linspace(-3.0, 3.0, 601)


def test_scalar_memberships_equal_the_array_ones():
    sigma = 0.8
    assert [membership.generalized_surface_at(x, sigma) for x in X] == list(
        membership.generalized_surface(X, sigma))
    assert [membership.obstacle_membership_at(x, sigma, False) for x in X] == list(
        membership.obstacle_membership(X, sigma))
    # exp(-r): numpy's vectorised exp and libm's may differ in the last bit
    np.testing.assert_allclose([membership.obstacle_membership_at(x, sigma, True) for x in X],
                               membership.obstacle_membership(X, sigma, membership.exponential),
                               rtol=1e-14)
    assert [membership.goal_membership_at(abs(x), sigma) for x in X] == list(
        membership.goal_membership(np.abs(X), sigma))
    assert [graph.eq_at(x, 1.0, 2.5, 0.1) for x in X] == list(graph.eq_membership(X, 1.0, 2.5, 0.1))
    assert [graph.eq_at(x, 1.0, 2.5, 0.0) for x in X] == list(graph.eq_membership(X, 1.0))
    assert [graph.gr_at(x, 0.5) for x in X] == list(graph.gr_membership(X, 0.5))
    # values the paper gives: Eq = 1 at equal surfaces, Gr = 1 above, 0 at -width
    assert (graph.eq_at(0.0, 1.0, 2.5, 0.1) == 1.0 and graph.gr_at(-0.5, 0.5) == 0.0
            and graph.gr_at(0.2, 0.5) == 1.0)


def test_scalar_directions_equal_the_array_ones():
    rng = np.random.default_rng(0)
    a_i, a_j = rng.normal(size=(200, 2)), rng.normal(size=(200, 2))
    a_i /= np.linalg.norm(a_i, axis=1, keepdims=True)
    a_j /= np.linalg.norm(a_j, axis=1, keepdims=True)
    want = rules.drift_direction(a_i, a_j, 0.7)
    got = np.array([rules.drift_direction_at(*a, *b, 0.7) for a, b in zip(a_i, a_j, strict=True)])
    np.testing.assert_array_equal(got, want)
    # eq. 15 keeps surface i on the left: i below (alpha_i up), j above (alpha_j down): moving
    # along -x, the left-hand side is -y, where i is
    assert rules.drift_direction_at(0.0, 1.0, 0.0, -1.0, 1.0) == (-1.0, 0.0)
    assert (rules.unit_at(0.0, 0.0) == (0.0, 0.0)
            and rules.unit_at(3.0, 4.0) == pytest.approx((0.6, 0.8), abs=1e-15))


@njit
def _cell_edges(t, pts, surface):
    sc = new_scratch(t)
    rows, branches, dists = [], [], []
    for i in range(len(pts)):
        n = rules.edges_of_cell(sc, 0, t.branches, pts[i, 0], pts[i, 1], surface[i])
        for e in range(n):
            rows.append(i)
            branches.append(sc.branch[e])
            dists.append(sc.dist[e])
    return np.array(rows), np.array(branches), np.array(dists)


@pytest.mark.parametrize("seed", [0, 7])
def test_kernel_branch_lookup_equals_the_index(seed):
    """The kernel reads the packed branch index (cells, keys, runs) as BranchIndex.query does."""
    s = generate_scenario(seed, n_obstacles=20)
    p = FuzzyPlanner.from_scenario(s)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(s.arena[:2], s.arena[2:], size=(400, 2))
    surface = rng.integers(len(p.surfaces), size=len(pts))
    want = p._branches.query(pts, surface)
    got = _cell_edges(p._tables, pts, surface)
    assert len(want[0]) > 400  # hundreds of (point, branch) pairs: the comparison is not empty
    for w, g in zip(want, got, strict=True):
        np.testing.assert_array_equal(g, w)


def test_threads_give_the_same_field():
    p = FuzzyPlanner.from_scenario("clutter_a")
    pts = np.random.default_rng(3).uniform(p.arena[:2], p.arena[2:], size=(3000, 2))
    one = p.velocity(pts)
    np.testing.assert_array_equal(p.velocity(pts, threads=2), one)
    np.testing.assert_array_equal(p.rule_weights(pts, threads=2)["drift"],
                                  p.rule_weights(pts)["drift"])
    with pytest.raises(ValueError, match="threads: must be an integer >= 1"):
        p.velocity(pts, threads=0)
    with pytest.raises(ValueError, match="threads"):
        p.velocity(pts, threads=True)


def test_planner_pickles_and_copies_with_its_compiled_tables():
    """The compiled tables are a numba reference: a pickled or copied planner rebuilds them and
    gives the same field (FuzzyPolicy inside an env or wrapper is pickled and copied)."""
    import copy
    import pickle

    p = FuzzyPlanner.from_scenario("u_trap")
    pts = np.random.default_rng(5).uniform(p.arena[:2], p.arena[2:], size=(500, 2))
    want = p.velocity(pts)
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert q._tables is not p._tables
        np.testing.assert_array_equal(q.velocity(pts), want)


@pytest.mark.parametrize("sigma", [1.0, 3.0])
def test_pruned_candidates_keep_every_surface_that_can_matter(sigma):
    """At any point of a cell, its six nearest listed surfaces and every surface within sigma
    stay in the cell's pruned list (the rest can neither be ranked nor weigh in Rule I)."""
    from fuzzy_gym.fuzzy.tables import RIVALS, prune_candidates

    s = generate_scenario(2, n_obstacles=300, arena=(0.0, 0.0, 63.0, 63.0))
    p = FuzzyPlanner.from_scenario(s, sigma=sigma)
    g = p._surface_grid
    start = np.r_[0, np.cumsum(g.counts)].astype(np.int64)
    items = g.table[g.table >= 0].astype(np.int64)
    new_start, new_items = prune_candidates(p.surfaces.arrays, start, items, 0.0, 0.0, g.cell,
                                            g.shape[1], RIVALS, sigma + p.robot_radius)
    assert len(new_items) < 0.9 * len(items)  # it does prune on a big open map
    rng = np.random.default_rng(0)
    pts = rng.uniform(0.0, 63.0, size=(3000, 2))
    ij = np.minimum(np.floor(pts / g.cell).astype(int), np.array(g.shape) - 1)
    for (x, y), (i, j) in zip(pts, ij, strict=True):
        c = i * g.shape[1] + j
        full, kept = (items[start[c]:start[c + 1]],
                      set(new_items[new_start[c]:new_start[c + 1]].tolist()))
        r, _ = p.surfaces.evaluate(np.tile([x, y], (len(full), 1)), full)
        must = (set(full[np.argsort(r, kind="stable")[:RIVALS]].tolist())
                | set(full[r < sigma].tolist()))
        assert must <= kept


def test_sight_lists_hold_every_obstacle_part_within_the_radius_of_the_cell():
    """A sight line is blocked only by a part within the robot radius of one of its points: at
    any point, every obstacle part that close is in its cell's sight list, the arena walls never
    are, and the lists are much shorter than the candidate lists they are cut from."""
    from fuzzy_gym.fuzzy.tables import RIVALS, prune_candidates, sight_lists

    s = generate_scenario(3, n_obstacles=60)
    p = FuzzyPlanner.from_scenario(s)
    g = p._surface_grid
    start = np.r_[0, np.cumsum(g.counts)].astype(np.int64)
    items = g.table[g.table >= 0].astype(np.int64)
    x0, y0 = float(g.origin[0]), float(g.origin[1])
    # cut from the pruned candidate lists, as the field's tables are
    start, items = prune_candidates(p.surfaces.arrays, start, items, x0, y0, g.cell, g.shape[1],
                                    RIVALS, p.params.sigma + p.robot_radius)
    s_start, s_items = sight_lists(p.surfaces.arrays, start, items, x0, y0, g.cell, g.shape[1])
    assert len(s_items) < 0.5 * len(items)
    polygon = np.asarray(p.surfaces.is_polygon)
    assert polygon[s_items].all()
    rng = np.random.default_rng(1)
    pts = rng.uniform(p.arena[:2], p.arena[2:], size=(3000, 2))
    ij = np.minimum(np.floor((pts - [x0, y0]) / g.cell).astype(int), np.array(g.shape) - 1)
    every = np.flatnonzero(polygon)
    near = 0
    for (x, y), (i, j) in zip(pts, ij, strict=True):
        c = i * g.shape[1] + j
        r, _ = p.surfaces.evaluate(np.tile([x, y], (len(every), 1)), every)
        must = set(every[r <= 0.0].tolist())  # within the radius: r is the inflated distance
        near += len(must)
        assert must <= set(s_items[s_start[c]:s_start[c + 1]].tolist()), (x, y)
    assert near > 100  # the points do come that close to obstacles
