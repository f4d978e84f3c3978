"""The compiled parts of the planner: their scalar equations, their tables and their threads."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from agents.bench.planner import free_square
from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.fuzzy import fuzzy_graph as fg
from fuzzy_gym.fuzzy import membership, primitives, rules
from fuzzy_gym.fuzzy.control_law import (
    ACC_DEN,
    ACC_FAMILY,
    ACC_GUIDE_X,
    ACC_GUIDE_Y,
    ACC_LIFT,
    ACC_SIZE,
    AVOID,
    DRIFT,
    GOAL,
    SHIFT,
)
from fuzzy_gym.fuzzy.field import OUT_COLUMNS, new_scratch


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
    assert [fg.eq_at(x, 1.0, 2.5, 0.1) for x in X] == list(fg.eq_membership(X, 1.0, 2.5, 0.1))
    assert [fg.eq_at(x, 1.0, 2.5, 0.0) for x in X] == list(fg.eq_membership(X, 1.0))
    assert [fg.gr_at(x, 0.5) for x in X] == list(fg.gr_membership(X, 0.5))
    # values the paper gives: Eq = 1 at equal surfaces, Gr = 1 above, 0 at -width
    assert (fg.eq_at(0.0, 1.0, 2.5, 0.1) == 1.0 and fg.gr_at(-0.5, 0.5) == 0.0
            and fg.gr_at(0.2, 0.5) == 1.0)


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


def _lists(p, within: float, prune: bool = True):
    """The planner's surface grid's cell lists and :func:`pruned_and_sight` of them, every
    cell made anew: ``(g, start, items, (new_start, new_items, sight_start, sight_items))``."""
    from fuzzy_gym.fuzzy.tables import RIVALS, pruned_and_sight

    g = p._surface_grid
    start = np.r_[0, np.cumsum(g.counts)].astype(np.int64)
    items = g.table[g.table >= 0].astype(np.int64)
    none = (np.zeros(1, np.int64), np.zeros(0, np.int64)) * 2  # no lists before
    out = pruned_and_sight(p.surfaces.arrays, start, items, float(g.origin[0]),
                           float(g.origin[1]), g.cell, g.shape[1], RIVALS, within, prune,
                           np.ones(len(start) - 1, np.bool_), none, 0, 0)
    return g, start, items, out


@pytest.mark.parametrize("sigma", [1.0, 3.0])
def test_pruned_candidates_keep_every_surface_that_can_matter(sigma):
    """At any point of a cell, its six nearest listed surfaces and every surface within sigma
    stay in the cell's pruned list (the rest can neither be ranked nor weigh in Rule I);
    without pruning the lists are the grid's own."""
    from fuzzy_gym.fuzzy.tables import RIVALS

    s = generate_scenario(2, n_obstacles=300, arena=(0.0, 0.0, 63.0, 63.0))
    p = FuzzyPlanner.from_scenario(s, sigma=sigma)
    g, start, items, (new_start, new_items, _, _) = _lists(p, sigma + p.robot_radius)
    assert len(new_items) < 0.9 * len(items)  # it does prune on a big open map
    _, _, _, (all_start, all_items, _, _) = _lists(p, sigma + p.robot_radius, prune=False)
    np.testing.assert_array_equal(all_start, start)
    np.testing.assert_array_equal(all_items, items)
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
    are, and the lists are much shorter than the pruned candidate lists they are cut from (in
    their order)."""
    s = generate_scenario(3, n_obstacles=60)
    p = FuzzyPlanner.from_scenario(s)
    g, _, _, (start, items, s_start, s_items) = _lists(p, p.params.sigma + p.robot_radius)
    assert len(s_items) < 0.5 * len(items)
    polygon = np.asarray(p.surfaces.is_polygon)
    assert polygon[s_items].all()
    for c in range(len(start) - 1):  # a subset of the cell's candidates, in their order
        cand = items[start[c]:start[c + 1]].tolist()
        sight = s_items[s_start[c]:s_start[c + 1]].tolist()
        assert [e for e in cand if e in set(sight)] == sight
    x0, y0 = float(g.origin[0]), float(g.origin[1])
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


def test_the_planners_lists_are_the_ones_made_anew():
    """The lists a planner holds (its candidate and sight tables, after an added obstacle too,
    where the cells it does not touch are renumbered from the lists before) are those
    :func:`pruned_and_sight` makes of every cell at once."""
    s = generate_scenario(4, n_obstacles=30)
    p = FuzzyPlanner.from_scenario(s)
    for _ in range(2):
        _, _, _, want = _lists(p, p.params.sigma + p.robot_radius)
        assert len(want[3]) > 100
        for w, o in zip(want, p._lists, strict=True):
            np.testing.assert_array_equal(o, w)
        p.add_obstacle(free_square(s, side=0.6, seed=1))


@njit
def _shift_alone(t, s_k, alpha, goal_surface, n_g):
    """Rule IV of the kernel at points with one surface near them (value ``s_k``, normal
    ``alpha``): the accumulator after :func:`rules.shift_to_goal`, per point."""
    sc = new_scratch(t)
    out = np.empty((len(s_k), ACC_SIZE))
    for i in range(len(s_k)):
        sc.acc[:] = 0.0
        sc.cand_s[0], sc.cand_ax[0], sc.cand_ay[0] = s_k[i], alpha[i, 0], alpha[i, 1]
        sc.top[0] = 0
        rules.shift_to_goal(sc, 1, goal_surface[i], n_g[i, 0], n_g[i, 1], t.params)
        out[i] = sc.acc
    return out


def test_rule4_direction_uses_the_obstacles_scale_at_any_goal_width():
    """Eq. 16 with the goal surface on the obstacles' scale: the kernel's direction is the numpy
    twin's, ``(n_g + alpha) / sigma`` normalised, also where sigma_goal differs from sigma (the
    paper's single sigma would give ``n_g / sigma_goal + alpha / sigma``, another direction)."""
    sigma, sigma_goal = 0.8, 3.0
    p = FuzzyPlanner.from_scenario("u_trap", sigma=sigma, sigma_goal=sigma_goal)
    prm = p._field_params()
    assert (prm.sigma, prm.sigma_goal) == (sigma, sigma_goal)
    rng = np.random.default_rng(4)
    alpha, n_g = rng.normal(size=(300, 2)), rng.normal(size=(300, 2))
    alpha /= np.linalg.norm(alpha, axis=1, keepdims=True)
    n_g /= np.linalg.norm(n_g, axis=1, keepdims=True)
    s_k = rng.uniform(-0.5, 1.0, size=300)
    # the goal surface equal to surface k's, and no third surface: Edge_gk = Eq(0) = 1
    acc = _shift_alone(p._tables, s_k, alpha, s_k.copy(), n_g)
    np.testing.assert_array_equal(acc[:, ACC_FAMILY + SHIFT], 1.0)
    np.testing.assert_array_equal(acc[:, ACC_DEN], 1.0)
    got = acc[:, :2] / prm.v_att
    np.testing.assert_allclose(got, rules.shift_direction(n_g, alpha, sigma), rtol=0, atol=1e-15)
    paper_two_widths = rules.unit(n_g / sigma_goal + alpha / sigma)
    assert np.abs(got - paper_two_widths).max() > 0.3


def test_goal_width_changes_rule2_only():
    """sigma_goal is Rule II's width (eq. 8): Rule IV's weights, which compare the goal surface
    on the obstacles' scale with the obstacles' (eq. 12), are the same at any sigma_goal."""
    a = FuzzyPlanner.from_scenario("u_trap", sigma_goal=4.0)
    b = FuzzyPlanner.from_scenario("u_trap", sigma_goal=12.0)
    pts = np.random.default_rng(8).uniform(a.arena[:2], a.arena[2:], size=(2000, 2))
    wa, wb = a.rule_weights(pts), b.rule_weights(pts)
    assert (wa["shift"] > 0).sum() > 100  # Rule IV fires at many of the points
    np.testing.assert_array_equal(wa["shift"], wb["shift"])
    assert np.abs(wa["goal"] - wb["goal"]).max() > 0.1


def test_accumulator_slots_are_the_output_columns():
    assert len(OUT_COLUMNS) == ACC_SIZE
    assert OUT_COLUMNS[ACC_DEN] == "den"
    for name, family in (("avoid", AVOID), ("goal", GOAL), ("drift", DRIFT), ("shift", SHIFT)):
        assert OUT_COLUMNS[ACC_FAMILY + family] == name
    assert (OUT_COLUMNS[ACC_GUIDE_X], OUT_COLUMNS[ACC_GUIDE_Y], OUT_COLUMNS[ACC_LIFT]) == (
        "guide_x", "guide_y", "lift")
    # the planner reads them by those slots: its denominator is the sum of the four families
    p = FuzzyPlanner.from_scenario("u_trap")
    pts = np.random.default_rng(2).uniform(p.arena[:2], p.arena[2:], size=(500, 2))
    w = p.rule_weights(pts)
    np.testing.assert_allclose(p.total_weight(pts), w["avoid"] + w["goal"] + w["drift"]
                               + w["shift"], rtol=1e-12)
    g, lift = p.guide(pts)
    norm = np.linalg.norm(g, axis=1)
    assert np.all((np.abs(norm - 1.0) < 1e-12) | (norm == 0.0)) and (norm > 0).any()
    assert np.all(lift >= 0.0) and (lift > 0).any()


_SCRATCH = ("cand_id", "cand_r", "cand_ax", "cand_ay", "cand_s", "cand_key", "absorbed", "top",
            "hidden", "seen", "branch", "dist", "mu", "nx", "ny", "keep", "pair", "best",
            "next_of", "acc", "guide_f", "guide_x", "guide_y", "guide_surface", "guide_key",
            "guide_end", "guide_t_far", "guide_t_foot", "guide_blocker", "stamp", "sight")


@njit
def _scratch_arrays(t):
    """A new scratch's arrays, in ``_SCRATCH`` order, and the tables' sizes."""
    sc = new_scratch(t)
    return ((sc.cand_id, sc.cand_r, sc.cand_ax, sc.cand_ay, sc.cand_s, sc.cand_key, sc.absorbed,
             sc.top, sc.hidden, sc.seen, sc.branch, sc.dist, sc.mu, sc.nx, sc.ny, sc.keep,
             sc.pair, sc.best, sc.next_of, sc.acc, sc.guide_f, sc.guide_x, sc.guide_y,
             sc.guide_surface, sc.guide_key, sc.guide_end, sc.guide_t_far, sc.guide_t_foot,
             sc.guide_blocker, sc.stamp, sc.sight),
            (t.max_candidates, t.per_key, t.max_entries))


def test_scratch_fields_are_separate_arrays_sized_for_the_map():
    from fuzzy_gym.fuzzy.guide import GUIDE_SURFACES, MAX_SIGHT_TESTS, STOPS
    from fuzzy_gym.fuzzy.tables import RIVALS, SCRATCH_FIELDS, TOP

    assert _SCRATCH == SCRATCH_FIELDS
    p = FuzzyPlanner.from_scenario("clutter_a")
    arrays, (max_candidates, per_key, max_entries) = _scratch_arrays(p._tables)
    arrays = dict(zip(_SCRATCH, arrays, strict=True))
    # the room for Rule III's edges and the guide's candidates both follow from the branch
    # index's longest list, stored where it is made
    assert per_key == int(p._branches.counts.max()) > 1
    assert max_entries == 2 * TOP * per_key + 8
    sizes = {name: len(a) for name, a in arrays.items()}
    g = GUIDE_SURFACES * 2 * STOPS * per_key + 8
    for name in ("branch", "dist", "mu", "nx", "ny", "keep", "pair", "best", "next_of"):
        assert sizes[name] == max_entries, name
    for name in ("guide_f", "guide_x", "guide_y", "guide_end", "guide_t_far", "guide_t_foot"):
        assert sizes[name] == g, name
    assert (sizes["cand_id"], sizes["top"], sizes["seen"], sizes["acc"], sizes["guide_blocker"],
            sizes["stamp"]) == (max_candidates, RIVALS, RIVALS * RIVALS, ACC_SIZE,
                                MAX_SIGHT_TESTS, len(p.surfaces))
    names = list(arrays)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not np.shares_memory(arrays[a], arrays[b]), (a, b)


@njit
def _cells(t, pts):
    """Per point, the cell of the branch index and of the surface grid: ``(i, j, cell)`` each."""
    out = np.empty((len(pts), 6), np.int64)
    for k in range(len(pts)):
        i, j = primitives.grid_cell_ij(t.branches, pts[k, 0], pts[k, 1])
        out[k, 0], out[k, 1], out[k, 2] = i, j, primitives.grid_cell(t.branches, pts[k, 0],
                                                                     pts[k, 1])
        i, j = primitives.grid_cell_ij(t.grid, pts[k, 0], pts[k, 1])
        out[k, 3], out[k, 4], out[k, 5] = i, j, primitives.grid_cell(t.grid, pts[k, 0],
                                                                     pts[k, 1])
    return out


@njit
def _segment_distances(pts, a, e):
    out = np.empty(len(pts))
    for k in range(len(pts)):
        l2 = e[k, 0] ** 2 + e[k, 1] ** 2
        out[k] = math.sqrt(primitives.point_segment2(pts[k, 0], pts[k, 1], a[k, 0], a[k, 1],
                                                     e[k, 0], e[k, 1],
                                                     1.0 / l2 if l2 > 0 else 0.0))
    return out


def test_shared_primitives():
    """The grid cell of a point (clamped to the grid beyond it) and the point-segment distance
    that the kernels share, against numpy's cells and shapely's distances."""
    import shapely

    p = FuzzyPlanner.from_scenario("u_trap")
    rng = np.random.default_rng(6)
    x0, y0, x1, y1 = p.arena
    pts = rng.uniform([x0 - 3, y0 - 3], [x1 + 3, y1 + 3], size=(2000, 2))  # some beyond the grid
    got = _cells(p._tables, pts)
    for index, grid in ((0, p._branches), (3, p._surface_grid)):
        ij = np.floor((pts - grid.origin) / grid.cell).astype(np.int64)
        ij = np.minimum(np.maximum(ij, 0), np.array(grid.shape) - 1)
        np.testing.assert_array_equal(got[:, index:index + 2], ij)
        np.testing.assert_array_equal(got[:, index + 2], ij[:, 0] * grid.shape[1] + ij[:, 1])
        assert (ij[:, 0] == 0).any() and (ij[:, 0] == grid.shape[0] - 1).any()
    assert p._branches.cell != p._surface_grid.cell  # two grids: the helper reads each one's
    a, e = rng.normal(size=(2000, 2)), rng.normal(size=(2000, 2))
    e[:10] = 0.0  # segments of no length: the distance to their point
    want = shapely.distance(shapely.points(pts / 10),
                            shapely.linestrings(np.stack([a, a + e], 1)))
    np.testing.assert_allclose(_segment_distances(pts / 10, a, e), want, rtol=1e-12, atol=1e-12)
