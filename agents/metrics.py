"""Navigation metrics over one trajectory (pure functions, no env).

Conventions: positions are ``(T, 2)`` arrays in metres, sampled every ``dt``
seconds (the first row is the start pose, so ``T = steps + 1``); turn rates
are in rad/s; clearances in metres from the robot disc's edge to the nearest
obstacle or wall. Every function returns a Python ``float`` (or ``None`` where
the value is undefined) so results go straight into JSON without NaN.

References: SPL is Anderson et al., "On Evaluation of Embodied Navigation
Agents" (2018), eq. 1 (for one episode).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "path_length",
    "spl",
    "path_ratio",
    "min_clearance",
    "mean_abs_turn_rate",
    "jerk",
    "heading_jerk",
    "time_s",
]


def path_length(positions: np.ndarray | Sequence[Sequence[float]]) -> float:
    """Length of the polyline through ``positions`` ``(T, 2)``, metres (0 for ``T < 2``).

    >>> path_length([[0, 0], [3, 0], [3, 4]])
    7.0
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def spl(success: bool, optimal: float | None, actual: float) -> float:
    """Success weighted by path length for one episode: ``S * l / max(p, l)``.

    ``S`` is 1 for a success, else 0; ``l`` the shortest-path length
    (``optimal``) and ``p`` the length actually driven (``actual``). An
    unsuccessful episode scores 0. A success with an unknown or zero optimal
    length (start already at the goal, or no oracle path) scores 1 if the
    robot moved no more than ``l`` (both zero), else 0 when ``l`` is unknown.
    """
    if not success:
        return 0.0
    if optimal is None or not math.isfinite(optimal) or optimal < 0:
        return 0.0
    denom = max(float(actual), float(optimal))
    if denom <= 0.0:
        return 1.0
    return float(optimal) / denom


def path_ratio(actual: float | None, optimal: float | None) -> float | None:
    """``actual / optimal`` (1 is optimal; larger is a longer detour), or ``None``.

    ``None`` (JSON ``null``) when either length is unknown (``None``), not
    finite, or ``optimal <= 0`` (the start lies within the goal; the ratio is
    undefined). Never NaN or inf.
    """
    if actual is None or optimal is None:
        return None
    actual, optimal = float(actual), float(optimal)
    if not (math.isfinite(actual) and math.isfinite(optimal)) or optimal <= 0.0:
        return None
    return actual / optimal


def min_clearance(clearances: np.ndarray | Sequence[float]) -> float | None:
    """Smallest clearance over the episode in metres, ``None`` if there are none.

    Negative values (penetration) are passed through.
    """
    c = np.asarray(clearances, dtype=float).ravel()
    c = c[np.isfinite(c)]
    return float(c.min()) if c.size else None


def mean_abs_turn_rate(turn_rates: np.ndarray | Sequence[float]) -> float:
    """Mean of ``|omega|`` over the steps, rad/s (0 for an empty sequence)."""
    w = np.asarray(turn_rates, dtype=float).ravel()
    return float(np.abs(w).mean()) if w.size else 0.0


def jerk(positions: np.ndarray | Sequence[Sequence[float]], dt: float) -> float:
    """Mean squared jerk of the position, ``(m/s^3)^2``.

    The jerk is the third finite difference of the positions divided by
    ``dt**3`` (a ``(T-3, 2)`` array); the value is the mean of its squared
    norm. Smooth driving scores near 0; stop-and-turn driving scores high.
    Fewer than 4 samples: 0.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(p) < 4:
        return 0.0
    j = np.diff(p, n=3, axis=0) / float(dt) ** 3
    return float(np.einsum("ij,ij->i", j, j).mean())


def heading_jerk(headings: np.ndarray | Sequence[float], dt: float) -> float:
    """Mean squared third difference of the (unwrapped) heading per ``dt**3``, ``(rad/s^3)^2``."""
    h = np.unwrap(np.asarray(headings, dtype=float).ravel())
    if len(h) < 4:
        return 0.0
    j = np.diff(h, n=3) / float(dt) ** 3
    return float(np.mean(j * j))


def time_s(steps: int, dt: float) -> float:
    """Simulated time of an episode of ``steps`` steps of ``dt`` seconds."""
    return float(int(steps) * float(dt))
