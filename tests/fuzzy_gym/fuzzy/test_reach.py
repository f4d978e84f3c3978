"""The local reach of Rule III and the guide (fuzzy_gym.fuzzy.reach): 1-Lipschitz, at least
what the faced crisp edge needs, below the map-wide reach where the clearance is small, and the
branch index lists what it reaches."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from numba import njit

from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.fuzzy.reach import NEED_SCALE, piece_clearance, reach_at


@njit
def _kernel_reach(t, pts):
    out = np.empty(len(pts))
    for i in range(len(pts)):
        out[i] = reach_at(t.branches, pts[i, 0], pts[i, 1])
    return out


@pytest.fixture(scope="module")
def planner():
    # 30 obstacles in a 40 m arena: open space beside clutter, so the reach varies
    return FuzzyPlanner.from_scenario(generate_scenario(3, n_obstacles=30,
                                                        arena=(0.0, 0.0, 40.0, 40.0)))


def test_the_kernel_reads_the_reach_the_index_holds(planner):
    pts = np.random.default_rng(0).uniform(0.0, 40.0, size=(500, 2))
    np.testing.assert_allclose(_kernel_reach(planner._tables, pts),
                               planner._branches.reach(pts), rtol=0, atol=1e-12)


def test_the_reach_is_1_lipschitz(planner):
    # pairs of points a cell apart or less (where interpolation and the envelope could break it)
    # and far apart; also along a line through the whole arena
    rng = np.random.default_rng(1)
    a = rng.uniform(0.0, 40.0, size=(20000, 2))
    b = np.clip(a + rng.normal(scale=0.5, size=a.shape), 0.0, 40.0)
    c = rng.uniform(0.0, 40.0, size=(20000, 2))
    br = planner._branches
    for p, q in ((a, b), (a, c)):
        slope = np.abs(br.reach(p) - br.reach(q)) / np.maximum(np.linalg.norm(p - q, axis=1),
                                                               1e-12)
        assert slope.max() <= 1.0 + 1e-9
    line = np.c_[np.linspace(0.0, 40.0, 40001), np.full(40001, 17.3)]
    assert np.abs(np.diff(br.reach(line))).max() <= 1e-3 + 1e-12
    # not constant: the steepest steps come near the bound
    assert np.abs(np.diff(br.reach(line))).max() >= 0.3e-3


def test_the_reach_covers_the_ridge_discs(planner):
    """A free point in the disc of a ridge point (centre on a crisp piece, radius its clearance)
    has a reach of at least the map-wide formula with that clearance."""
    p = planner
    c = piece_clearance(p.surfaces, p.crisp)
    rng = np.random.default_rng(2)
    k = rng.integers(len(c), size=4000)
    mid = 0.5 * (p.crisp.pieces[k, :2] + p.crisp.pieces[k, 2:])
    ang = rng.uniform(0, 2 * np.pi, size=len(k))
    rad = c[k] * np.sqrt(rng.uniform(size=len(k)))
    pts = np.clip(mid + rad[:, None] * np.c_[np.cos(ang), np.sin(ang)], 0.0, 40.0)
    need = NEED_SCALE * c[k] + p.params.gr_width + 2 * p.spacing
    assert np.all(p._branches.reach(pts) >= np.minimum(need, p._branch_reach) - 1e-9)


def test_the_reach_is_local_and_the_lists_are_shorter(planner):
    p = planner
    pts = np.random.default_rng(4).uniform(0.0, 40.0, size=(3000, 2))
    pts = pts[p.reachable(pts)]
    reach = p._branches.reach(pts)
    assert reach.max() <= p._branch_reach + 1e-12
    # most of the free space is clutter: its reach is well below the largest hole's
    assert np.median(reach) < 0.8 * p._branch_reach
    uniform = p._branches.__class__(p.crisp, len(p.surfaces), p.arena, reach=p._branch_reach,
                                    cell=p._branches.cell, tolerance=0.05 * p.spacing)
    assert len(p._branches.segs) < 0.8 * len(uniform.segs)


def test_the_index_lists_every_segment_within_the_local_reach(planner):
    """Every branch segment within a point's local reach is listed under the point's cell and
    both of the branch's surfaces (what Rule III and the guide read there)."""
    p, br = planner, planner._branches
    pts = np.random.default_rng(5).uniform(0.0, 40.0, size=(300, 2))
    reach = br.reach(pts)
    seg_d = shapely.distance(shapely.points(pts)[:, None],
                             shapely.linestrings(np.stack([br.a, br.b], axis=1))[None, :])
    ij = np.floor((pts - br.origin) / br.cell).astype(int)
    cells = np.minimum(ij[:, 0], br.shape[0] - 1) * br.shape[1] + np.minimum(ij[:, 1],
                                                                            br.shape[1] - 1)
    checked = 0
    for i in range(len(pts)):
        for s in np.flatnonzero(seg_d[i] <= reach[i] - 1e-9):
            b = br.branch[s]
            for surface in (p.crisp.left[b], p.crisp.right[b]):
                pos = np.searchsorted(br.keys, cells[i] * br.n_surfaces + surface)
                assert br.keys[pos] == cells[i] * br.n_surfaces + surface
                assert s in br.segs[br.starts[pos]:br.starts[pos] + br.counts[pos]]
                checked += 1
    assert checked > 1000
