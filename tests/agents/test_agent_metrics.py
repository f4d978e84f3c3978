"""Metric functions on hand-made trajectories with known answers."""

import math

import numpy as np
import pytest

from agents import metrics


def test_path_length_of_a_3_4_5_polyline():
    assert metrics.path_length([[0, 0], [3, 0], [3, 4]]) == pytest.approx(7.0)
    assert metrics.path_length([[0, 0], [3, 4]]) == pytest.approx(5.0)
    assert metrics.path_length([[0, 0], [3, 4], [0, 0]]) == pytest.approx(10.0)
    assert metrics.path_length([[1, 1]]) == 0.0
    assert metrics.path_length(np.zeros((0, 2))) == 0.0


def test_spl_follows_anderson_2018():
    assert metrics.spl(False, 10.0, 10.0) == 0.0
    assert metrics.spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert metrics.spl(True, 10.0, 10.0) == pytest.approx(1.0)
    # shorter than the optimum (stopped inside the goal tolerance): capped at 1
    assert metrics.spl(True, 10.0, 9.8) == pytest.approx(1.0)
    assert metrics.spl(True, None, 5.0) == 0.0
    assert metrics.spl(True, 0.0, 0.0) == 1.0


def test_path_ratio_is_none_where_undefined():
    assert metrics.path_ratio(15.0, 10.0) == pytest.approx(1.5)
    assert metrics.path_ratio(15.0, None) is None
    assert metrics.path_ratio(None, 10.0) is None
    assert metrics.path_ratio(15.0, 0.0) is None
    assert metrics.path_ratio(15.0, math.inf) is None
    assert metrics.path_ratio(math.nan, 10.0) is None


def test_min_clearance_and_turn_rate():
    assert metrics.min_clearance([0.5, 0.2, 0.3]) == pytest.approx(0.2)
    assert metrics.min_clearance([0.5, -0.01]) == pytest.approx(-0.01)
    assert metrics.min_clearance([]) is None
    assert metrics.mean_abs_turn_rate([1.0, -1.0, 0.5, -0.5]) == pytest.approx(0.75)
    assert metrics.mean_abs_turn_rate([]) == 0.0


def test_jerk_zero_for_constant_velocity_and_exact_for_a_cubic():
    dt = 0.1
    t = np.arange(20) * dt
    line = np.c_[2.0 * t, -1.0 * t]
    assert metrics.jerk(line, dt) == pytest.approx(0.0, abs=1e-9)
    cubic = np.c_[
        t**3, np.zeros_like(t)
    ]  # x''' = 6 everywhere; finite differences exact for cubics
    assert metrics.jerk(cubic, dt) == pytest.approx(36.0, rel=1e-6)
    assert metrics.jerk(line[:3], dt) == 0.0
    assert metrics.heading_jerk(np.full(10, 0.3), dt) == pytest.approx(0.0)


def test_time_s():
    assert metrics.time_s(250, 0.1) == pytest.approx(25.0)
    assert isinstance(metrics.time_s(3, 0.1), float)
