"""The residual's safety rules (:mod:`fuzzy_gym.safety`) as compiled kernels: liveness, the
contact band, the approach bound of version 1 and the whole of each version, on plain floats
and flat arrays, so that one call does the safety of one step.

The arithmetic is :mod:`fuzzy_gym.safety`'s, operation for operation: the rules work in
float64 on the float32 commands and round the command they return to float32, as there. A
command ``(c0, c1)`` comes in as two floats holding float32 values and goes out as two
``float32``. :func:`residual_command` (version 2, the braking envelope of
:mod:`fuzzy_gym.shield_kernels` included) and :func:`residual_command_v1` are the entries a
caller that holds the robot's state as numbers uses (``fuzzy_gym.follower``); the functions of
:mod:`fuzzy_gym.safety` are the checked public forms.

``r (k,)`` are the distances to the planner's nearest surfaces and ``alpha (k, 2)`` their
outward normals at the robot (float64, C order); ``dyn`` is the dynamics tuple of
:mod:`fuzzy_gym.shield_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fuzzy_gym.shield_kernels import envelope_command

__all__ = ["keep_progress", "limit_inward", "approach_speed", "limit_approach",
           "residual_command", "residual_command_v1"]


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def keep_progress(p0: float, p1: float, a0: float, a1: float,
                  fraction: float) -> tuple[np.float32, np.float32]:
    """Liveness (:func:`fuzzy_gym.safety.keep_progress`): the command ``a`` keeps at least
    ``fraction`` of the planner's forward command ``p0 > 0``, or where the planner turns in
    place (``p0 <= 0``, ``p1 != 0``) of its turn; raised to it where short."""
    c0, c1 = np.float32(a0), np.float32(a1)
    if fraction == 0.0:
        return c0, c1
    if p0 > 0.0:
        floor = np.float32(fraction * p0)
        if c0 < floor:
            c0 = floor
    elif p1 != 0.0:  # turning in place: the turn is the planner's progress
        floor = np.float32(fraction * p1)
        if (p1 > 0.0 and c1 < floor) or (p1 < 0.0 and c1 > floor):
            c1 = floor
    return c0, c1


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _band(r: float, band: float) -> float:
    """The contact band's strength ``clip(1 - r / band, 0, 1)`` (1 at contact)."""
    return min(max(1.0 - r / band, 0.0), 1.0)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def limit_inward(p0: float, p1: float, a0: float, a1: float, heading: float, r: np.ndarray,
                 alpha: np.ndarray, band: float) -> tuple[np.float32, np.float32]:
    """The contact band on what ``a`` adds to the planner's ``p``
    (:func:`fuzzy_gym.safety.limit_inward`): within ``band`` of surface ``j``, the forward part
    that drives into it and the turn part that turns the motion further in are scaled by
    ``1 - f_j``."""
    hx, hy = math.cos(heading), math.sin(heading)
    forward = float(np.float32(a0))
    for j in range(r.shape[0]):
        f, ax, ay = _band(r[j], band), alpha[j, 0], alpha[j, 1]
        into = -(hx * ax + hy * ay)  # > 0: driving forward goes into the surface
        if f > 0.0 and (forward - p0) * into > 0.0:
            forward = p0 + (1.0 - f) * (forward - p0)
    turn = float(np.float32(a1))
    for j in range(r.shape[0]):
        f, ax, ay = _band(r[j], band), alpha[j, 0], alpha[j, 1]
        turning_in = hy * ax - hx * ay  # d(into)/d(heading): > 0, turning left goes further in
        if abs(turning_in) < 1e-9:  # head-on (or parallel): either turn is as good
            continue
        if f > 0.0 and (turn - p1) * forward * turning_in > 0.0:
            turn = p1 + (1.0 - f) * (turn - p1)
    return np.float32(forward), np.float32(turn)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def approach_speed(r: float, max_accel: float, dt: float) -> float:
    """The fastest approach (m/s) to a surface ``r`` away (:func:`fuzzy_gym.safety.approach_speed`):
    ``min(sqrt(max_accel r), 0.5 r / dt)``, 0 at contact."""
    r = max(r, 0.0)
    return min(math.sqrt(max_accel * r), 0.5 * r / dt)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def limit_approach(a0: float, a1: float, heading: float, r: np.ndarray, alpha: np.ndarray,
                   max_speed: float, max_turn_rate: float, max_accel: float, dt: float,
                   has_turn_rate: bool, turn_rate: float,
                   max_angular_accel: float) -> tuple[np.float32, np.float32]:
    """Version 1's approach bound (:func:`fuzzy_gym.safety.limit_approach`): the forward
    command lowered until its motion into each surface, at the step's heading and the one it
    ends on, is at most :func:`approach_speed`. ``has_turn_rate`` False: the step's turn rate
    is the commanded one (``turn_rate`` None there)."""
    c0, c1 = np.float32(a0), np.float32(a1)
    forward = float(c0)
    if forward == 0.0:
        return c0, c1
    sign = 1.0 if forward > 0.0 else -1.0
    w = float(c1) * max_turn_rate
    if has_turn_rate:
        dw = max_angular_accel * dt
        w = min(max(w, turn_rate - dw), turn_rate + dw)
    h0, h1 = heading, heading + w * dt
    limit = abs(forward) * max_speed
    for j in range(r.shape[0]):
        ax, ay = alpha[j, 0], alpha[j, 1]
        into = max(-sign * (math.cos(h0) * ax + math.sin(h0) * ay),
                   -sign * (math.cos(h1) * ax + math.sin(h1) * ay))
        if into > 0.0:
            limit = min(limit, approach_speed(r[j], max_accel, dt) / into)
    if limit < abs(forward) * max_speed:
        c0 = np.float32(sign * limit / max_speed)
    return c0, c1


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def residual_command_v1(p0: float, p1: float, a0: float, a1: float, heading: float,
                        r: np.ndarray, alpha: np.ndarray, band: float, fraction: float,
                        lift: float, max_speed: float, max_turn_rate: float, max_accel: float,
                        dt: float, has_turn_rate: bool, turn_rate: float,
                        max_angular_accel: float) -> tuple[np.float32, np.float32]:
    """The safety rules of version 1 (:func:`fuzzy_gym.safety.residual_safety`): liveness, the
    contact band, then (for a command other than the planner's) the approach bound; where that
    holds the forward command below ``lift`` (``fraction`` of the planner's forward command,
    as the caller rounds it), the turn keeps ``fraction`` of the planner's turn and the bound
    is applied again."""
    c0, c1 = keep_progress(p0, p1, a0, a1, fraction)
    c0, c1 = limit_inward(p0, p1, np.float64(c0), np.float64(c1), heading, r, alpha, band)
    if float(np.float32(a0)) == p0 and float(np.float32(a1)) == p1:
        return c0, c1  # a zero residual: the planner's command as FuzzyPolicy sends it
    b0, b1 = limit_approach(np.float64(c0), np.float64(c1), heading, r, alpha, max_speed,
                            max_turn_rate, max_accel, dt, has_turn_rate, turn_rate,
                            max_angular_accel)
    if b0 != c0 and float(b0) < lift:
        b0, b1 = keep_progress(0.0, np.float64(np.float32(p1)), np.float64(b0), np.float64(b1),
                               fraction)
        b0, b1 = limit_approach(np.float64(b0), np.float64(b1), heading, r, alpha, max_speed,
                                max_turn_rate, max_accel, dt, has_turn_rate, turn_rate,
                                max_angular_accel)
    return b0, b1


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def residual_command(p0: float, p1: float, a0: float, a1: float, x: float, y: float,
                     theta: float, v: float, w: float, dyn, held_turn: float,
                     segments: np.ndarray, r: np.ndarray, alpha: np.ndarray, band: float,
                     fraction: float, margin: float
                     ) -> tuple[np.float32, np.float32, bool, bool]:
    """The safety rules of version 2 (:func:`fuzzy_gym.safety.residual_shield` with the
    envelope :func:`fuzzy_gym.shield_kernels.envelope_command` at the robot's state) for the
    combined command ``a`` on the planner's ``p`` (both rounded to float32): the command sent,
    ``bound`` and ``late`` (:class:`fuzzy_gym.shield.ShieldResult`).

    A command equal to the planner's goes to the envelope as it is. Otherwise liveness and
    the contact band, then the envelope; where it holds the forward command below
    ``fraction`` of the planner's (``fraction`` rounded to float32 and multiplied in float32,
    as numpy does for a Python float), the turn keeps that share of the planner's turn and
    the envelope is applied to that command instead.

    Arguments: the planner's command ``p0, p1`` and the combined one ``a0, a1``; the pose
    ``x, y, theta`` and the motor state ``v, w`` (``env.unwrapped.robot_pose``,
    ``robot_velocity``); ``dyn`` (``Dynamics.of(env).as_tuple()``); ``held_turn``, the turn
    of the command last sent (0 at a reset); ``segments (m, 4)``, the known surfaces;
    ``r, alpha`` the planner's two nearest surfaces at the robot (``nearest_surfaces``);
    ``band = 0.25 sigma``; ``fraction = guide_floor``; ``margin`` (``SHIELD_MARGIN``). Every
    number a float (an int, or an array other than float64 in C order, compiles another
    version)."""
    q0, q1 = np.float32(p0), np.float32(p1)
    c0, c1 = np.float32(a0), np.float32(a1)
    if c0 == q0 and c1 == q1:
        return envelope_command(np.float64(q0), np.float64(q1), x, y, theta, v, w, dyn, held_turn,
                                segments, margin)
    c0, c1 = keep_progress(np.float64(q0), np.float64(q1), np.float64(c0), np.float64(c1),
                           fraction)
    c0, c1 = limit_inward(np.float64(q0), np.float64(q1), np.float64(c0), np.float64(c1), theta,
                          r, alpha, band)
    s0, s1, bound, late = envelope_command(np.float64(c0), np.float64(c1), x, y, theta, v, w, dyn,
                                           held_turn, segments, margin)
    if bound and s0 < np.float32(fraction) * q0:
        f0, f1 = keep_progress(0.0, np.float64(q1), np.float64(c0), np.float64(c1), fraction)
        if f0 != c0 or f1 != c1:  # the turn is the progress left
            s0, s1, _, late = envelope_command(np.float64(f0), np.float64(f1), x, y, theta, v, w,
                                               dyn, held_turn, segments, margin)
    return s0, s1, bound, late
