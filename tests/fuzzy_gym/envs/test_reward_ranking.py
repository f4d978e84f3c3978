"""Rewards that rank outcomes right: success > timeout > collision for every episode length an
env allows (dense), success above any failure (sparse), with the worst-case sums."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from fuzzy_gym.envs import env_ids

from .conftest import world

DENSE_IDS = [i for i in env_ids() if gym.spec(i).kwargs.get("reward_type", "dense") == "dense"]
SPARSE_IDS = [i for i in env_ids() if gym.spec(i).kwargs.get("reward_type") == "sparse"]


def _bounds(u) -> dict[str, float]:
    """The extreme returns of each outcome, less ``PROGRESS_COEF * d0`` (the start's distance
    to the goal, common to the episodes compared), over every episode length ``1 .. T``.

    The progress terms sum to ``PROGRESS_COEF * (d0 - d_end)`` (potential-based: they
    telescope), with ``0 <= d_end <= diagonal``; a success ends within the goal tolerance, a
    timeout or a collision outside it. Every step pays ``TIME_PENALTY``."""
    T, c, tol = u.max_steps, u.PROGRESS_COEF, u.scenario.goal_tolerance
    x0, y0, x1, y1 = u.scenario.arena
    diag = math.hypot(x1 - x0, y1 - y0)
    return {
        # arrives on the last allowed step, at the rim of the tolerance
        "worst_success": -c * tol + u.SUCCESS_BONUS + u.TIME_PENALTY * T,
        # the whole limit, ending just outside the tolerance / as far as the arena allows
        "best_timeout": -c * tol + u.TIME_PENALTY * T,
        "worst_timeout": -c * diag + u.TIME_PENALTY * T,
        # a crash on the first step, just outside the tolerance
        "best_collision": -c * tol + u.collision_penalty + u.TIME_PENALTY,
    }


@pytest.mark.parametrize("env_id", DENSE_IDS)
def test_dense_ranks_success_over_timeout_over_collision(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    x0, y0, x1, y1 = u.scenario.arena
    # the collision term from the limit and the arena's diagonal, not read from the env
    crash = -10.0 - 0.01 * u.max_steps - math.hypot(x1 - x0, y1 - y0)
    assert u.collision_penalty == pytest.approx(crash)
    tol, T = u.scenario.goal_tolerance, u.max_steps
    worst_success = -tol + 10.0 - 0.01 * T
    best_timeout, worst_timeout = -tol - 0.01 * T, -math.hypot(x1 - x0, y1 - y0) - 0.01 * T
    best_collision = -tol + crash - 0.01
    assert worst_success > best_timeout > worst_timeout > best_collision


def test_the_numbers_for_the_longest_limit():
    # FuzzyNav-NestedTrap-v0: 4000 steps in a 20 x 20 m arena (diagonal 28.28 m), tolerance 0.3
    env = gym.make("FuzzyNav-NestedTrap-v0")
    env.reset(seed=0)
    u = env.unwrapped
    assert u.max_steps == 4000 == max(gym.make(i).unwrapped.max_steps for i in DENSE_IDS)
    b = _bounds(u)
    assert u.collision_penalty == pytest.approx(-10 - 0.01 * 4000 - math.hypot(20, 20))  # -78.28
    assert b["worst_success"] == pytest.approx(-0.3 + 10 - 40)  # -30.3
    assert b["best_timeout"] == pytest.approx(-0.3 - 40)  # -40.3
    assert b["worst_timeout"] == pytest.approx(-28.284 - 40, abs=1e-3)  # -68.28
    assert b["best_collision"] == pytest.approx(-0.3 - 78.284 - 0.01, abs=1e-3)  # -78.59
    # a constant -10 for a crash would pay better than the timeout (3000 x -0.01 = -30)
    assert u.COLLISION_PENALTY > u.TIME_PENALTY * 3000


@pytest.mark.parametrize("max_steps", [100, 3000])
def test_real_episodes_rank_as_the_bounds_say(max_steps):
    """From one start: reversing into the obstacle behind, standing still to the time limit,
    driving to the goal; their returns in the order of the bounds, within them."""
    scenario = world([[[1, 3], [1.4, 3], [1.4, 7], [1, 7]]], start=(2, 5, 0), goal=(8, 5),
                     max_steps=max_steps)
    env = gym.make("FuzzyNav-v0", scenario=scenario)

    def run(policy):
        env.reset(seed=0)
        total, steps = 0.0, 0
        while True:
            _, r, terminated, truncated, info = env.step(policy(env.unwrapped))
            total, steps = total + r, steps + 1
            if terminated or truncated:
                return total, info, steps

    d0 = 6.0
    c = env.unwrapped.PROGRESS_COEF

    crash, info_c, _ = run(lambda u: np.array([-1.0, 0.0], np.float32))
    assert info_c["collision"] and not info_c["is_success"]
    timeout, info_t, steps_t = run(lambda u: np.zeros(2, np.float32))
    assert steps_t == max_steps and not info_t["is_success"]
    success, info_s, _ = run(lambda u: np.array([1.0, 0.0], np.float32))
    assert info_s["is_success"]
    b = _bounds(env.unwrapped)
    assert success > timeout > crash
    assert success - c * d0 >= b["worst_success"]
    assert b["worst_timeout"] <= timeout - c * d0 <= b["best_timeout"]
    assert crash - c * d0 <= b["best_collision"]


@pytest.mark.parametrize("env_id", SPARSE_IDS)
def test_sparse_ranks_success_above_any_failure(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    T = u.max_steps
    worst_success = -(T - 1)  # -1 for every step but the one that arrives
    best_timeout = -T
    assert u.collision == "penalize"  # the goal ids: contact ends nothing, so nothing beats -T
    assert worst_success > best_timeout


def test_sparse_with_terminating_contact_ranks_a_crash_last():
    scenario = world([[[3, 1], [3.4, 1], [3.4, 9], [3, 9]]], start=(2, 5, 0), goal=(8, 5),
                     max_steps=50)
    env = gym.make("FuzzyNav-v0", scenario=scenario, reward_type="sparse")
    env.reset(seed=0)
    assert env.unwrapped.collision_penalty == -50.0
    total, steps = 0.0, 0
    while True:
        _, r, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        total, steps = total + r, steps + 1
        if terminated or truncated:
            break
    assert info["collision"] and terminated
    assert info["rewards"] == {"sparse": -1.0, "collision": -50.0}
    # -1 a step then the limit's worth: below a timeout (-50), below any success (>= -49)
    assert total == -steps - 50 < -50 < -49
