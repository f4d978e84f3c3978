"""The four fuzzy rules' output directions (paper, Section 4.2: equations 13-16).

All functions are vectorised over a leading axis of points; ``alpha`` is an
obstacle's outward unit normal at each point (so the obstacle gradient of
eq. 7 is ``-alpha / sigma``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["R_MINUS_90", "unit", "avoid_direction", "attract_direction", "drift_direction",
           "shift_direction"]

R_MINUS_90 = np.array([[0.0, 1.0], [-1.0, 0.0]])
"""The rotation of eq. 15, ``[[0, 1], [-1, 0]]`` (clockwise by 90 degrees)."""


def unit(v: np.ndarray) -> np.ndarray:
    """Row-wise unit vectors; zero rows stay zero."""
    v = np.asarray(v, dtype=float)
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return v * np.where(n > 1e-12, 1.0 / np.maximum(n, 1e-12), 0.0)


def avoid_direction(alpha: np.ndarray) -> np.ndarray:
    """Rule I, eq. 13: ``n_k = -grad Ob_k / |grad Ob_k|``, i.e. the outward normal ``alpha``."""
    return unit(np.asarray(alpha, dtype=float))


def attract_direction(points: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Rule II, eq. 14: ``n_g = (P_g - P) / |P_g - P|`` (zero at the goal itself)."""
    return unit(np.asarray(goal, dtype=float) - np.asarray(points, dtype=float))


def drift_direction(alpha_i: np.ndarray, alpha_j: np.ndarray, sigma: float) -> np.ndarray:
    """Rule III, eq. 15: ``n_ij = R_-90 grad(Ob_i - Ob_j) / |grad(Ob_i - Ob_j)|``.

    With the gradients of eq. 7, ``grad(Ob_i - Ob_j) = (alpha_j - alpha_i) / sigma``;
    moving along ``n_ij`` keeps obstacle ``i`` on the left-hand side.
    """
    grad = (np.asarray(alpha_j) - np.asarray(alpha_i)) / sigma
    return unit(grad @ R_MINUS_90.T)


def shift_direction(n_goal: np.ndarray, alpha_k: np.ndarray, sigma_goal: float, sigma: float) -> np.ndarray:
    """Rule IV, eq. 16: ``n_gk = grad(Goal - Ob_k) / |grad(Goal - Ob_k)|``.

    With eqs. 7 and 10, ``grad(Goal - Ob_k) = n_g / sigma_goal + alpha_k / sigma``.
    """
    return unit(np.asarray(n_goal) / sigma_goal + np.asarray(alpha_k) / sigma)
