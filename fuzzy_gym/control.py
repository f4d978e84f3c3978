"""Unicycle tracking of a reference velocity (paper, "Considering the robot dynamics").

The planners produce a reference velocity vector in the world frame (eq. 17).
A differential-drive robot cannot follow a vector that points behind it, so
it turns in place first: the forward speed is the component of the reference
along the heading (never negative: no reversing), the turn rate is
proportional to the heading error; both are saturated and returned as the
environment's normalised action in ``[-1, 1]``.

This module is the tracking alone. What a residual may add to the planner's command is
:mod:`fuzzy_gym.safety` (its rules' versions), and the braking envelope that keeps every
command stoppable short of the known surfaces is :mod:`fuzzy_gym.shield`; the safety's
functions are still importable from here under their old names.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["velocity_to_action", "unicycle_command", "wrap_angle", "HEADING_GAIN",
           "TURN_IN_PLACE"]

#: turn rate per radian of heading error (1/s): :func:`velocity_to_action`'s default
HEADING_GAIN = 3.0
#: heading error (rad) beyond which the robot stops and turns: :func:`velocity_to_action`'s default
TURN_IN_PLACE = np.pi / 2


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def velocity_to_action(
    v_ref: np.ndarray,
    pose: np.ndarray,
    max_speed: float,
    max_turn_rate: float,
    heading_gain: float = HEADING_GAIN,
    turn_in_place: float = TURN_IN_PLACE,
) -> np.ndarray:
    """Map a world-frame reference velocity to the normalised ``(speed, turn)`` action.

    Parameters
    ----------
    v_ref : (2,) reference velocity in m/s (world frame).
    pose : (3,) robot ``x, y, heading``.
    max_speed, max_turn_rate : the env's action scale (m/s, rad/s).
    heading_gain : turn rate per radian of heading error (1/s).
    turn_in_place : heading error (rad) beyond which the robot stops and turns.

    The forward speed is ``|v_ref| cos(err)``, scaled down smoothly as the error
    grows and zero beyond ``turn_in_place``; the path therefore follows the
    field's direction, and ``|v_ref|`` (V_att) only changes the trip time.
    """
    v_ref = np.asarray(v_ref, dtype=float)
    speed = float(np.hypot(v_ref[0], v_ref[1]))
    if speed < 1e-9:
        return np.zeros(2, dtype=np.float32)
    err = float(wrap_angle(np.arctan2(v_ref[1], v_ref[0]) - pose[2]))
    omega = np.clip(heading_gain * err, -max_turn_rate, max_turn_rate)
    forward = speed * max(np.cos(err), 0.0) if abs(err) < turn_in_place else 0.0
    forward = min(forward, max_speed)
    return np.array([forward / max_speed, omega / max_turn_rate], dtype=np.float32)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def unicycle_command(vx: float, vy: float, heading: float, max_speed: float,
                     max_turn_rate: float, heading_gain: float,
                     turn_in_place: float) -> tuple[float, float]:
    """:func:`velocity_to_action` for compiled callers, on floats: ``(speed, turn)`` before the
    cast to float32 (the same steps in the same order; the angle of ``v_ref`` from the C
    library's ``atan2``, which can differ from numpy's vectorised ``arctan2`` in the last bit
    of a float64, below a float32 action's resolution)."""
    speed = math.hypot(vx, vy)
    if speed < 1e-9:
        return 0.0, 0.0
    err = (math.atan2(vy, vx) - heading + np.pi) % (2 * np.pi) - np.pi
    omega = min(max(heading_gain * err, -max_turn_rate), max_turn_rate)
    forward = speed * max(math.cos(err), 0.0) if abs(err) < turn_in_place else 0.0
    forward = min(forward, max_speed)
    return forward / max_speed, omega / max_turn_rate


# the residual's safety rules lived here before they had a module of their own
from fuzzy_gym.safety import (  # noqa: E402, F401
    approach_speed,
    keep_progress,
    limit_approach,
    limit_inward,
    residual_safety,
)
