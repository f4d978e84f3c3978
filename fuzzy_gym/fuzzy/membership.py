"""Fuzzy obstacles and the fuzzy goal (paper, Section 2: equations 1-10).

Distances ``r`` are to the obstacle *inflated by the robot radius* (the
paper's note: the robot is a point once its size is added to obstacles);
``r <= 0`` means inside. ``alpha`` is the outward unit normal, the unit
vector from the nearest obstacle point towards the robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

__all__ = [
    "triangular",
    "exponential",
    "check_reference_function",
    "obstacle_membership",
    "obstacle_membership_gradient",
    "generalized_surface",
    "triangular_obstacle_membership",
    "generalized_gradient",
    "goal_membership",
    "generalized_goal_surface",
    "goal_gradient",
    "generalized_surface_at",
    "obstacle_membership_at",
    "goal_membership_at",
]

ReferenceFunction = Callable[[np.ndarray], np.ndarray]


def triangular(r: np.ndarray) -> np.ndarray:
    """Triangular reference function, eq. 4: ``1 - r`` on ``[0, 1]``, 0 beyond."""
    r = np.asarray(r, dtype=float)
    return np.minimum(np.maximum(1.0 - r, 0.0), 1.0)


def exponential(r: np.ndarray) -> np.ndarray:
    """The reference function ``exp(-r)`` the paper mentions beside eq. 4."""
    return np.exp(-np.maximum(np.asarray(r, dtype=float), 0.0))


def check_reference_function(f: ReferenceFunction, r_max: float = 10.0,
                             n: int = 2001) -> ReferenceFunction:
    """Check Definition 2 on a grid: ``f(0) = 1``, values in ``[0, 1]``, non-increasing, continuous.

    Raises ``ValueError`` naming the property that fails. Continuity is
    checked as the absence of a jump larger than 0.05 between neighbouring
    grid points (of spacing ``r_max / (n - 1)``).
    """
    r = np.linspace(0.0, r_max, n)
    try:
        v = np.asarray(f(r), dtype=float)
    except Exception as exc:  # a user callable: report what it did
        raise ValueError(f"reference_function: cannot be evaluated on an array ({exc})") from exc
    if v.shape != r.shape or not np.all(np.isfinite(v)):
        raise ValueError("reference_function: must return finite values of the input's shape")
    if abs(v[0] - 1.0) > 1e-9:
        raise ValueError(f"reference_function: f(0) must be 1 (Definition 2), got {v[0]:g}")
    if v.min() < -1e-12 or v.max() > 1 + 1e-12:
        raise ValueError("reference_function: values must lie in [0, 1] (Definition 2)")
    if np.any(np.diff(v) > 1e-12):
        raise ValueError("reference_function: must be non-increasing (Definition 2)")
    if np.any(np.abs(np.diff(v)) > 0.05):
        raise ValueError("reference_function: must be continuous (Definition 2): found a jump")
    return f


def obstacle_membership(r: np.ndarray, sigma: float,
                        f: ReferenceFunction = triangular) -> np.ndarray:
    """Fuzzy obstacle membership, eqs. 1-2: 1 inside, ``f(r / sigma)`` outside."""
    r = np.asarray(r, dtype=float)
    return np.where(r <= 0.0, 1.0, f(np.maximum(r, 0.0) / sigma))


def obstacle_membership_gradient(
    r: np.ndarray, alpha: np.ndarray, sigma: float, f: ReferenceFunction = triangular,
    eps: float = 1e-6
) -> np.ndarray:
    """Gradient of the membership, eq. 3: ``d f(r/sigma)/dr * alpha`` outside, 0 inside.

    The derivative is taken numerically (central difference) so any
    reference function works. ``alpha`` has shape ``r.shape + (2,)``.
    """
    r = np.asarray(r, dtype=float)
    rp = np.maximum(r, 0.0)
    dfdr = (f((rp + eps) / sigma) - f(np.maximum(rp - eps, 0.0) / sigma)) / (
        (rp + eps) - np.maximum(rp - eps, 0.0)
    )
    return np.where((r > 0.0)[..., None], dfdr[..., None] * alpha, 0.0)


def generalized_surface(r: np.ndarray, sigma: float) -> np.ndarray:
    """Generalized obstacle surface, eq. 5: ``1 - r/sigma`` outside (may be negative), 1 inside."""
    r = np.asarray(r, dtype=float)
    return np.where(r <= 0.0, 1.0, 1.0 - r / sigma)


def triangular_obstacle_membership(r: np.ndarray, sigma: float) -> np.ndarray:
    """Triangular fuzzy obstacle, eq. 6: ``Ob = Ob^G * u(Ob^G)``."""
    g = generalized_surface(r, sigma)
    return g * (g >= 0.0)


def generalized_gradient(r: np.ndarray, alpha: np.ndarray, sigma: float) -> np.ndarray:
    """Obstacle gradient, eq. 7: ``-(1/sigma) alpha`` outside, 0 inside."""
    r = np.asarray(r, dtype=float)
    return np.where((r > 0.0)[..., None], -np.asarray(alpha) / sigma, 0.0)


def goal_membership(r: np.ndarray, sigma: float) -> np.ndarray:
    """Fuzzy goal, eq. 8: the cone ``(1 - r/sigma) u(1 - r/sigma)``, ``r = |P - P_G|``."""
    return np.minimum(np.maximum(1.0 - np.asarray(r, dtype=float) / sigma, 0.0), 1.0)


def generalized_goal_surface(r: np.ndarray, sigma: float) -> np.ndarray:
    """Generalized goal surface, eq. 9: ``1 - r/sigma``."""
    return 1.0 - np.asarray(r, dtype=float) / sigma


def goal_gradient(points: np.ndarray, goal: np.ndarray, sigma: float) -> np.ndarray:
    """Goal gradient, eq. 10: ``(1/sigma) n_g`` with ``n_g`` the unit vector to the goal (0 at
    the goal)."""
    diff = np.asarray(goal, dtype=float) - np.asarray(points, dtype=float)
    n = np.linalg.norm(diff, axis=-1, keepdims=True)
    return np.divide(diff, n * sigma, out=np.zeros_like(diff), where=n > 1e-12)


# --- the same memberships at one point, for the compiled field (fuzzy_gym.fuzzy.field) ---------


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def generalized_surface_at(r: float, sigma: float) -> float:
    """Generalized obstacle surface, eq. 5, at one distance ``r``: ``1 - r/sigma`` outside,
    1 inside."""
    return 1.0 if r <= 0.0 else 1.0 - r / sigma


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def obstacle_membership_at(r: float, sigma: float, exponential: bool) -> float:
    """Fuzzy obstacle membership, eqs. 1-2, at one distance: 1 inside, ``f(r / sigma)`` outside,
    with the triangular reference function of eq. 4 or ``exp(-r)``."""
    if r <= 0.0:
        return 1.0
    x = r / sigma
    return math.exp(-x) if exponential else min(max(1.0 - x, 0.0), 1.0)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def goal_membership_at(d: float, sigma_goal: float) -> float:
    """Fuzzy goal, eq. 8, at distance ``d`` from the goal: ``(1 - d/sigma) u(1 - d/sigma)``."""
    return min(max(1.0 - d / sigma_goal, 0.0), 1.0)
