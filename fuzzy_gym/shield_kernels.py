"""The braking envelope (:mod:`fuzzy_gym.shield`) as compiled kernels: the motor model, the
braking path, its clearance from the known surfaces and the search for the command sent, on
plain floats and flat arrays, so that one call does the envelope of one step.

The arithmetic is :mod:`fuzzy_gym.shield`'s, operation for operation (the same float64
operations in the same order, and the commands searched in float32 as numpy computes them), so
the command sent is the same. Every function here is ``@njit(cache=True)``; they call one
another and can be called from other kernels. :func:`envelope_command` is the entry a caller
that holds the robot's state as numbers uses (``fuzzy_gym.follower``);
:func:`fuzzy_gym.shield.shield` is the checked public form.

The dynamics ``dyn`` is the tuple ``(max_speed, max_turn_rate, max_accel, max_angular_accel,
dt, radius)`` of floats (``dataclasses.astuple`` of :class:`fuzzy_gym.shield.Dynamics`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["motor_state", "braking_path", "segment_distance2", "chords_cross", "path_clearance",
           "reach_filter", "braking_clearance", "command_safe", "search_command",
           "envelope_command", "CHUNK", "HALVINGS", "ROUNDING"]

#: m: "no closer than now" tolerates this much rounding (a robot already within the margin)
ROUNDING = 1e-9
#: halvings of the forward command (then of the turn) in the search for a safe command
HALVINGS = 10
#: chords of a braking path measured before the search may stop (:func:`path_clearance`)
CHUNK = 256


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def motor_state(v: float, w: float, c0: float, c1: float, dyn) -> tuple[float, float]:
    """The motor state ``(v, w)`` after one step of the command ``(c0, c1)``: each moves
    toward the commanded speed and turn rate by at most ``max_accel dt`` and
    ``max_angular_accel dt`` (the env's motor model)."""
    max_speed, max_turn_rate, max_accel, max_angular_accel, dt, _ = dyn
    c0 = min(max(c0, -1.0), 1.0)
    c1 = min(max(c1, -1.0), 1.0)
    dv, dw = max_accel * dt, max_angular_accel * dt
    v += min(max(c0 * max_speed - v, -dv), dv)
    w += min(max(c1 * max_turn_rate - w, -dw), dw)
    return v, w


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _approach(start: float, target: float, step: float, k: int) -> float:
    """``start`` moved toward ``target`` by at most ``step`` per step, after ``k`` steps."""
    gap = target - start
    return start + math.copysign(1.0, gap) * min(k * step, abs(gap))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _sinc(half: float) -> float:
    """``sin(half) / half`` computed as ``numpy.sinc(half / pi)`` computes it (1 at 0)."""
    y = np.pi * (half / np.pi)
    if y == 0.0:
        y = 2.220446049250313e-16  # numpy's stand-in for 0: the float64 epsilon
    return math.sin(y) / y


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def braking_path(x: float, y: float, theta: float, v: float, w: float, c0: float, c1: float,
                 dyn) -> np.ndarray:
    """The robot centre's path ``(k + 1, 2)`` from the pose ``(x, y, theta)`` at the motor
    state ``(v, w)``: one step of ``(c0, c1)``, then braking with its turn held (``(0, c1)``
    until the speed is 0); the pose, then each step's end on the chord of its unicycle arc."""
    _, max_turn_rate, max_accel, max_angular_accel, dt, _ = dyn
    v1, w1 = motor_state(v, w, c0, c1, dyn)
    dv = max_accel * dt
    n = 1 + int(math.ceil(abs(v1) / dv)) if v1 != 0.0 else 1  # the steps that can still move
    turn = min(max(c1, -1.0), 1.0) * max_turn_rate
    moving = np.int64(0)  # the steps at a speed other than 0 come first (the speed only falls)
    while moving < n and _approach(v1, 0.0, dv, moving) != 0.0:
        moving += 1
    path = np.empty((moving + 1, 2))
    path[0, 0], path[0, 1] = x, y
    heading, sx, sy = 0.0, 0.0, 0.0  # the turn so far, the sum of the steps
    for k in range(moving):
        vk = _approach(v1, 0.0, dv, k)
        wk = _approach(w1, turn, max_angular_accel * dt, k)
        half = 0.5 * wk * dt
        start = theta + heading
        chord = vk * dt * _sinc(half)  # the arc's chord: v dt sin(h) / h
        mid = start + half
        sx += chord * math.cos(mid)
        sy += chord * math.sin(mid)
        path[k + 1, 0], path[k + 1, 1] = x + sx, y + sy
        heading += wk * dt
    return path


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def segment_distance2(px: float, py: float, ax: float, ay: float, bx: float,
                      by: float) -> float:
    """The squared distance from the point ``p`` to the segment ``a b``."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    t = (apx * abx + apy * aby) / max(abx * abx + aby * aby, 1e-300)
    t = min(max(t, 0.0), 1.0)
    dx, dy = apx - t * abx, apy - t * aby
    return dx * dx + dy * dy


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _side(ox: float, oy: float, px: float, py: float, qx: float, qy: float) -> float:
    """The cross product ``(p - o) x (q - o)``: > 0 where ``q`` is left of ``o -> p``."""
    return (px - ox) * (qy - oy) - (py - oy) * (qx - ox)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def chords_cross(px: float, py: float, qx: float, qy: float, ax: float, ay: float, bx: float,
                 by: float) -> bool:
    """Whether the segments ``p q`` and ``a b`` cross properly (each one's ends strictly on
    either side of the other)."""
    return (_side(px, py, qx, qy, ax, ay) * _side(px, py, qx, qy, bx, by) < 0.0
            and _side(ax, ay, bx, by, px, py) * _side(ax, ay, bx, by, qx, qy) < 0.0)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def path_clearance(path: np.ndarray, segments: np.ndarray, floor: float) -> float:
    """The least distance (m) between the polyline ``path (k, 2)`` and ``segments (m, 4)``: 0
    where a chord crosses one, ``inf`` without segments (or points). The chords are taken
    :data:`CHUNK` at a time from the start, and the search stops after the first run that
    brings it below ``floor`` (the least distance so far is returned)."""
    m, k = segments.shape[0], path.shape[0]
    if m == 0 or k == 0:
        return math.inf
    best = math.inf  # squared
    for j in range(m):
        best = min(best, segment_distance2(path[0, 0], path[0, 1], segments[j, 0],
                                           segments[j, 1], segments[j, 2], segments[j, 3]))
    for i in range(k - 1):
        px, py, qx, qy = path[i, 0], path[i, 1], path[i + 1, 0], path[i + 1, 1]
        for j in range(m):
            ax, ay, bx, by = segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3]
            if chords_cross(px, py, qx, qy, ax, ay, bx, by):
                return 0.0
            best = min(best, segment_distance2(qx, qy, ax, ay, bx, by),
                       segment_distance2(ax, ay, px, py, qx, qy),
                       segment_distance2(bx, by, px, py, qx, qy))
        if (i + 1) % CHUNK == 0 and math.sqrt(best) < floor:
            break
    return math.sqrt(best)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def reach_filter(x: float, y: float, v: float, segments: np.ndarray, dyn,
                 margin: float) -> tuple[np.ndarray, float]:
    """The surfaces any command's path can come near, and the clearance required of it.

    ``required`` is ``radius + margin``, or the clearance now less :data:`ROUNDING` where the
    robot is closer than that already. The farthest a path can go is one step at the top
    speed reachable, then braking; the segments ``(m', 4)`` kept are those nearer than that
    plus ``required`` (plus 1e-6)."""
    max_speed, _, max_accel, _, dt, radius = dyn
    m = segments.shape[0]
    here = np.empty(m)
    now = math.inf
    for j in range(m):
        here[j] = math.sqrt(segment_distance2(x, y, segments[j, 0], segments[j, 1],
                                              segments[j, 2], segments[j, 3]))
        now = min(now, here[j])
    required = min(radius + margin, now - ROUNDING)
    top = min(abs(v) + max_accel * dt, max_speed)
    n = int(math.ceil(top / (max_accel * dt)))
    reach = dt * (top * n - 0.5 * n * (n - 1) * max_accel * dt)  # speeds > 0
    keep = here < reach + required + 1e-6
    return segments[keep], required


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def braking_clearance(x: float, y: float, theta: float, v: float, w: float, c0: float,
                      c1: float, dyn, segments: np.ndarray, floor: float) -> float:
    """:func:`path_clearance` of the :func:`braking_path` that the command ``(c0, c1)`` starts
    (``inf`` without segments)."""
    if segments.shape[0] == 0:
        return math.inf
    return path_clearance(braking_path(x, y, theta, v, w, c0, c1, dyn), segments, floor)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def command_safe(x: float, y: float, theta: float, v: float, w: float, c0: float, c1: float,
                 dyn, segments: np.ndarray, required: float) -> bool:
    """Whether the braking path the command starts keeps ``required`` clear of ``segments``
    (the surfaces :func:`reach_filter` kept)."""
    if segments.shape[0] == 0:
        return True
    return braking_clearance(x, y, theta, v, w, c0, c1, dyn, segments, required) >= required


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def search_command(x: float, y: float, theta: float, v: float, w: float, s0: np.float32,
                   s1: np.float32, u0: np.float32, u1: np.float32, dyn, segments: np.ndarray,
                   required: float) -> tuple[np.float32, np.float32]:
    """The command closest to ``u`` on the line from ``s`` (safe) to ``u`` found safe in
    :data:`HALVINGS` halvings; the points of the line in float32 (``s + f (u - s)``)."""
    lo, hi = 0.0, 1.0  # the share of the way from s to u: lo is safe, hi is not
    for _ in range(HALVINGS):
        mid = 0.5 * (lo + hi)
        f = np.float32(mid)
        c0, c1 = s0 + f * (u0 - s0), s1 + f * (u1 - s1)
        if command_safe(x, y, theta, v, w, np.float64(c0), np.float64(c1), dyn, segments, required):
            lo = mid
        else:
            hi = mid
    f = np.float32(lo)
    return s0 + f * (u0 - s0), s1 + f * (u1 - s1)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def envelope_command(a0: float, a1: float, x: float, y: float, theta: float, v: float,
                     w: float, dyn, held_turn: float, segments: np.ndarray,
                     margin: float) -> tuple[np.float32, np.float32, bool, bool]:
    """The command sent for ``(a0, a1)`` (rounded to float32) at the pose ``(x, y, theta)``
    with the motor state ``(v, w)`` against ``segments (m, 4)`` (float64, C order): the
    command, ``bound`` (it differs from the one asked for) and ``late`` (none was safe).

    In order, the first safe one: ``a``; ``(f a0, a1)`` with the largest ``f`` found by
    halving; ``(0, t)`` with ``t`` from ``held_turn`` (float32) toward ``a1``; else the
    braking command among ``(0, held_turn)``, ``(0, a1)``, ``(0, 0)``, ``(0, -1)``, ``(0, 1)``
    that keeps the most clearance (the first of equals)."""
    near, required = reach_filter(x, y, v, segments, dyn, margin)
    c0, c1 = np.float32(a0), np.float32(a1)
    zero = np.float32(0.0)
    if command_safe(x, y, theta, v, w, np.float64(c0), np.float64(c1), dyn, near, required):
        return c0, c1, False, False
    if command_safe(x, y, theta, v, w, 0.0, np.float64(c1), dyn, near, required):
        s0, s1 = search_command(x, y, theta, v, w, zero, c1, c0, c1, dyn, near, required)
        return s0, s1, True, False
    held = np.float32(held_turn)
    if command_safe(x, y, theta, v, w, 0.0, np.float64(held), dyn, near, required):
        s0, s1 = search_command(x, y, theta, v, w, zero, held, zero, c1, dyn, near, required)
        return s0, s1, True, False
    options = (held, c1, np.float32(0.0), np.float32(-1.0), np.float32(1.0))
    best_turn, most = held, -math.inf
    for t in options:
        d = braking_clearance(x, y, theta, v, w, 0.0, np.float64(t), dyn, near, -math.inf)
        if d > most:
            best_turn, most = t, d
    return zero, best_turn, True, True
