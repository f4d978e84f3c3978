"""Unicycle tracking of a reference velocity (paper, "Considering the robot dynamics").

The planners produce a reference velocity vector in the world frame (eq. 17).
A differential-drive robot cannot follow a vector that points behind it, so
it turns in place first: the forward speed is the component of the reference
along the heading (never negative: no reversing), the turn rate is
proportional to the heading error; both are saturated and returned as the
environment's normalised action in ``[-1, 1]``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["velocity_to_action", "wrap_angle", "limit_inward", "keep_progress", "limit_approach",
           "approach_speed", "residual_safety"]


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def velocity_to_action(
    v_ref: np.ndarray,
    pose: np.ndarray,
    max_speed: float,
    max_turn_rate: float,
    heading_gain: float = 3.0,
    turn_in_place: float = np.pi / 2,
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


def limit_inward(planner_action: np.ndarray, action: np.ndarray, heading: float, r: np.ndarray,
                 alpha: np.ndarray, band: float) -> np.ndarray:
    """The planner's contact band (``fuzzy_gym.fuzzy.field.contact_band``) applied to what a
    residual adds to the planner's command.

    Within ``band`` metres of a surface (``r`` its distance, ``alpha (k, 2)`` its outward
    normal at the robot, the two nearest), with ``f = clip(1 - r / band, 0, 1)`` the band's
    strength (1 at contact), two parts of what ``action`` adds to ``planner_action`` are scaled
    by ``1 - f``:

    - the part of the forward command that drives into the surface;
    - the part of the turn command that turns the robot's motion (forward or back, as the
      limited forward command has it) further into the surface: a residual that holds the
      heading against the planner's turn away from a wall slides the robot into it at the
      planner's own speed otherwise.

    At contact the command is the planner's own in both parts. Everything else, and an action
    equal to the planner's (a zero residual), is untouched. Returns the normalised ``(2,)``
    action.
    """
    out = np.array(action, dtype=np.float32).reshape(2)
    p_forward, p_turn = float(planner_action[0]), float(planner_action[1])
    hx, hy = np.cos(heading), np.sin(heading)
    near = [(min(max(1.0 - rj / band, 0.0), 1.0), float(ax), float(ay))
            for rj, (ax, ay) in zip(np.asarray(r, dtype=float), np.asarray(alpha, dtype=float),
                                    strict=True)]
    forward = float(out[0])
    for f, ax, ay in near:
        into = -(hx * ax + hy * ay)  # > 0: driving forward goes into the surface
        if f > 0.0 and (forward - p_forward) * into > 0.0:
            forward = p_forward + (1.0 - f) * (forward - p_forward)
    turn = float(out[1])
    for f, ax, ay in near:
        turning_in = hy * ax - hx * ay  # d(into)/d(heading): > 0, turning left goes further in
        if abs(turning_in) < 1e-9:  # head-on (or parallel): either turn is as good
            continue
        if f > 0.0 and (turn - p_turn) * forward * turning_in > 0.0:
            turn = p_turn + (1.0 - f) * (turn - p_turn)
    out[0], out[1] = forward, turn
    return out


def keep_progress(planner_action: np.ndarray, action: np.ndarray, fraction: float) -> np.ndarray:
    """Liveness: a residual may slow the planner's progress toward its reference velocity but
    not cancel it.

    The planner makes progress by driving along its heading (its forward command, ``>= 0``) or,
    where its heading is more than ``turn_in_place`` off the reference and its forward command
    is zero, by turning toward the reference. The combined ``action`` keeps at least
    ``fraction`` of the part that makes progress: ``forward >= fraction * planner forward``;
    and where the planner turns in place, ``turn * sign(planner turn) >= fraction * |planner
    turn|``. Components short of that are raised to it; everything else is the residual's (it
    may drive faster, and turn either way wherever the planner moves forward).

    The trained residuals' timeouts were fixed points where the residual cancelled the
    planner's forward command (and its turn), the robot held still for thousands of steps,
    mostly outside the contact band. ``fraction`` is the planner's own liveness share
    (``FuzzyParams.guide_floor``: the least speed its field keeps where its rules cancel, as a
    share of ``v_att``); 0 turns the rule off. An action equal to the planner's (a zero
    residual) is untouched. Returns the normalised ``(2,)`` action.
    """
    out = np.array(action, dtype=np.float32).reshape(2)
    x = float(fraction)
    if not (np.isfinite(x) and 0.0 <= x <= 1.0):
        raise ValueError(f"fraction: must be a number in [0, 1], got {fraction!r}")
    if x == 0.0:
        return out
    p_forward, p_turn = float(planner_action[0]), float(planner_action[1])
    if p_forward > 0.0:
        floor = np.float32(x * p_forward)
        if out[0] < floor:
            out[0] = floor
    elif p_turn != 0.0:  # turning in place: the turn is the planner's progress
        floor = np.float32(x * p_turn)
        if (p_turn > 0.0 and out[1] < floor) or (p_turn < 0.0 and out[1] > floor):
            out[1] = floor
    return out


def approach_speed(r: float, max_accel: float, dt: float) -> float:
    """The fastest approach (m/s) to a surface ``r`` metres away that the safety allows: half
    of what the robot can brake from within ``r`` (``sqrt(max_accel r)``, a stopping distance of
    ``r / 2``), and at most half of the gap per step (``0.5 r / dt``, which the square root
    exceeds within ``max_accel dt^2`` of the surface). 0 at contact."""
    r = max(float(r), 0.0)
    return min(float(np.sqrt(max_accel * r)), 0.5 * r / dt)


def limit_approach(action: np.ndarray, heading: float, r: np.ndarray, alpha: np.ndarray,
                   max_speed: float, max_turn_rate: float, max_accel: float, dt: float,
                   turn_rate: float | None = None,
                   max_angular_accel: float = np.inf) -> np.ndarray:
    """The combined command's own approach to the two nearest surfaces, bounded so that the
    robot can stop before contact.

    :func:`limit_inward` bounds what a residual adds; the planner's unicycle tracking
    (:func:`velocity_to_action`) drives along the heading, and a residual can turn that heading
    into a wall: the planner's own forward command then closes the gap (the residuals trained
    at ``scale=1`` touched walls so). Here the forward command (either sign) is lowered until
    its motion into each surface ``j`` (``r`` its distance, ``alpha (k, 2)`` its outward normal),
    at the step's heading and at the heading the step ends on, is at most
    :func:`approach_speed` of ``r_j``. The step's turn rate is the one the env will reach:
    the current ``turn_rate`` moved toward the commanded one by at most ``max_angular_accel *
    dt`` (the commanded one when ``turn_rate`` is None). This bounds the command: the env's
    speed follows it within ``max_accel`` per second, and the bound leaves the robot within
    half its braking distance, the margin for that lag. The turn is untouched. Returns the
    normalised ``(2,)`` action.
    """
    out = np.array(action, dtype=np.float32).reshape(2)
    forward = float(out[0])
    if forward == 0.0:
        return out
    sign = 1.0 if forward > 0.0 else -1.0
    w = float(out[1]) * max_turn_rate
    if turn_rate is not None:
        dw = max_angular_accel * dt
        w = min(max(w, turn_rate - dw), turn_rate + dw)
    headings = (heading, heading + w * dt)
    limit = abs(forward) * max_speed
    for rj, (ax, ay) in zip(np.asarray(r, dtype=float), np.asarray(alpha, dtype=float),
                            strict=True):
        into = max(-sign * (np.cos(h) * ax + np.sin(h) * ay) for h in headings)
        if into > 0.0:
            limit = min(limit, approach_speed(rj, max_accel, dt) / into)
    if limit < abs(forward) * max_speed:
        out[0] = np.float32(sign * limit / max_speed)
    return out


def residual_safety(planner_action: np.ndarray, action: np.ndarray, heading: float, r: np.ndarray,
                    alpha: np.ndarray, band: float, fraction: float, max_speed: float,
                    max_turn_rate: float, max_accel: float, dt: float,
                    turn_rate: float | None = None,
                    max_angular_accel: float = np.inf) -> np.ndarray:
    """The residual wrapper's safety: the combined ``action`` after, in turn,

    1. :func:`keep_progress` (liveness: ``fraction`` of the planner's progress kept);
    2. :func:`limit_inward` (what it adds toward the two nearest surfaces, ``r`` and ``alpha``
       as there, scaled down within ``band``; it moves each component only toward the
       planner's, so the floor of 1 still holds);
    3. :func:`limit_approach` (its own approach to them kept to what the robot can brake
       from; ``turn_rate`` and ``max_angular_accel`` as there); this one wins over the floor,
       and where it holds the forward command below ``fraction`` of the planner's, the turn
       keeps that share of the planner's turn, as where the planner turns in place (1.), so a
       residual cannot hold the heading into a wall (the bound is applied again for the new
       turn: it only lowers the forward command).

    An ``action`` equal to ``planner_action`` is returned as it is after 1 and 2 (which leave
    it unchanged): a zero residual is the planner's command bit for bit, and the approach
    bound is not applied to it (the planner's own tracking is not bounded, so the command is
    not continuous at a zero residual where the planner's command exceeds the bound).
    Returns the normalised ``(2,)`` action.
    """
    live = keep_progress(planner_action, action, fraction)
    out = limit_inward(planner_action, live, heading, r, alpha, band)
    if np.array_equal(np.asarray(action, dtype=np.float32), planner_action):
        return out  # a zero residual: the planner's command as FuzzyPolicy sends it
    dyn = (max_speed, max_turn_rate, max_accel, dt, turn_rate, max_angular_accel)
    bounded = limit_approach(out, heading, r, alpha, *dyn)
    if bounded[0] != out[0] and bounded[0] < np.float32(fraction * planner_action[0]):
        turn_only = np.array([0.0, planner_action[1]], dtype=np.float32)
        bounded = keep_progress(turn_only, bounded, fraction)  # the turn is the progress left
        bounded = limit_approach(bounded, heading, r, alpha, *dyn)  # for the new turn
    return bounded
