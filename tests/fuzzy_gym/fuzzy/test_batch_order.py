"""A large batch of points is evaluated in the order of its cells: every row the same, bit for
bit, as the point alone gives, in the caller's order."""

import numpy as np
import pytest

from fuzzy_gym.fuzzy import planner as planner_module
from fuzzy_gym.fuzzy.planner import FuzzyPlanner


@pytest.fixture(scope="module")
def planner():
    return FuzzyPlanner.from_scenario("default")


def _scattered(planner, n, seed=0):
    xmin, ymin, xmax, ymax = planner.arena
    rng = np.random.default_rng(seed)
    return rng.uniform((xmin + 0.3, ymin + 0.3), (xmax - 0.3, ymax - 0.3), size=(n, 2))


def test_a_reordered_batch_gives_each_point_its_own_field(planner, monkeypatch):
    # the default map and this batch are small: ordered all the same
    monkeypatch.setattr(planner_module, "ORDER_MIN_CELLS", 1)
    monkeypatch.setattr(planner_module, "ORDER_MIN_POINTS", 2)
    pts = _scattered(planner, 400)
    order = planner._cell_order(pts)
    assert order is not None and not np.array_equal(order, np.arange(len(pts)))
    v = planner.velocity(pts)
    den = planner.total_weight(pts)
    for k in range(0, len(pts), 7):
        out = planner.field_at(float(pts[k, 0]), float(pts[k, 1]), np.empty(10))
        assert np.array_equal(v[k], out[:2]) and den[k] == out[2], k
    # the same rows as the batch in the order of its cells, put back
    sorted_v = planner.velocity(pts[order])
    assert np.array_equal(v[order], sorted_v)


def test_small_batches_and_small_maps_keep_the_callers_order(planner, monkeypatch):
    pts = _scattered(planner, planner_module.ORDER_MIN_POINTS)
    assert planner._cell_order(pts) is None  # 1,600 cells: below ORDER_MIN_CELLS
    monkeypatch.setattr(planner_module, "ORDER_MIN_CELLS", 1)
    assert planner._cell_order(pts) is not None
    assert planner._cell_order(pts[:-1]) is None  # one point fewer than ORDER_MIN_POINTS
