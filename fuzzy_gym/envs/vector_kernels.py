"""The vector env's compiled step: free-flight physics, lidar, observations and rewards of every
robot whose step cannot touch anything, in one call.

A robot in free flight (nothing within its step's travel plus :data:`FREE_MARGIN` of its
centre's disc, the joints' impulses zero, no contact on its last physics steps) moves in
Chipmunk exactly as :func:`free_flight` moves it: the disc keeps the control body's velocity
(damping 1, no force, joints at rest), ``p += v h`` and ``angle += w h`` each physics step.
The arithmetic is the single env's, operation for operation (``Physics.drive``, ``_sense``,
``VectorObservation._fill``, ``FuzzyNavEnv._reward``), so results are equal bit for bit;
:func:`py_hypot` is CPython's ``math.hypot``. Every other robot is left to its own env.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["FREE_MARGIN", "py_hypot", "scan", "vector_step", "gather", "STATE", "PARAMS"]

#: metres of clearance beyond a step's travel below which a robot's step runs in pymunk
FREE_MARGIN = 1e-3

#: columns of the state array: disc pose, control body pose, disc velocity, motor state,
#: clearance (robot edge to the nearest segment, clipped at 0), distance to the goal, steps,
#: reached (0/1)
STATE = ("x", "y", "angle", "cx", "cy", "cangle", "vx", "vy", "va", "v", "w", "clearance",
         "distance", "steps", "reached")
#: columns of the parameter array (one row per sub-env, set at each reset)
PARAMS = ("max_speed", "max_turn_rate", "dv", "dw", "dt", "h", "n_sub", "radius", "goal_x",
          "goal_y", "tol2", "inv_diag", "goal32_x", "goal32_y", "max_steps")
(X, Y, ANG, CX, CY, CANG, VX, VY, VA, V, W, CLEAR, DIST, STEPS, REACHED) = range(len(STATE))
(MAXV, MAXW, DV, DW, DT, H, NSUB, RADIUS, GX, GY, TOL2, INVD, G32X, G32Y,
 MAXSTEPS) = range(len(PARAMS))


@njit(inline="always")
def _split(x):
    t = x * 134217729.0  # Veltkamp's constant, 2 ** 27 + 1
    hi = t - (t - x)
    return hi, x - hi


@njit(inline="always")
def _mul(x, y):
    """``x y`` as an exact sum ``hi + lo`` (Dekker's product)."""
    xh, xl = _split(x)
    yh, yl = _split(y)
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit(cache=True)
def py_hypot(a: float, b: float) -> float:
    """CPython's ``math.hypot(a, b)`` bit for bit (its ``vector_norm``: scaled, compensated
    sum of squares, one differential correction); libm's ``hypot`` differs in the last bit."""
    a, b = abs(a), abs(b)
    m = max(a, b)
    if m == 0.0 or math.isinf(m):
        return m
    if math.isnan(a) or math.isnan(b):
        return math.nan
    e = math.frexp(m)[1]
    if e < -1023:  # subnormal: not a distance this env meets
        return math.hypot(a, b)
    scale = math.ldexp(1.0, -e)
    csum, f1, f2 = 1.0, 0.0, 0.0
    for x in (a, b):
        x *= scale
        hi, lo = _mul(x, x)
        s = csum + hi
        f2 += hi - (s - csum)
        csum = s
        f1 += lo
    h = math.sqrt(csum - 1.0 + (f1 + f2))
    hi, lo = _mul(-h, h)
    s = csum + hi
    f2 += hi - (s - csum)
    csum = s
    f1 += lo
    h += (csum - 1.0 + (f1 + f2)) / (2.0 * h)
    return h / scale


@njit(cache=True)
def scan(segments, x, y, heading, beam_cos, beam_sin, max_range, ranges, hits, ux, uy):
    """:func:`~fuzzy_gym.geometry.scan_segments` with the same arithmetic (so the same
    ranges, hits and nearest distance bit for bit), each beam's direction computed once
    (``ux``, ``uy``: scratch ``(n,)``) rather than once per segment."""
    c, s = math.cos(heading), math.sin(heading)
    n = len(beam_cos)
    for b in range(n):
        ranges[b] = max_range
        hits[b] = -1
        ux[b] = c * beam_cos[b] - s * beam_sin[b]
        uy[b] = s * beam_cos[b] + c * beam_sin[b]
    nearest2 = math.inf
    r2 = max_range * max_range
    for k in range(len(segments)):
        ax, ay = segments[k, 0] - x, segments[k, 1] - y  # A - o
        ex, ey = segments[k, 2] - segments[k, 0], segments[k, 3] - segments[k, 1]
        t = min(max(-(ax * ex + ay * ey) / max(ex * ex + ey * ey, 1e-300), 0.0), 1.0)
        dx, dy = ax + t * ex, ay + t * ey
        d2 = dx * dx + dy * dy
        nearest2 = min(nearest2, d2)
        front = ex * ay - ey * ax
        if front <= 0.0 or d2 > r2:
            continue
        for b in range(n):
            denom = ux[b] * ey - uy[b] * ex
            cross_u = ax * uy[b] - ay * ux[b]
            if denom < 0.0 and denom <= cross_u <= 0.0:
                r = -front / denom
                if r < ranges[b]:
                    ranges[b], hits[b] = r, k
    return math.sqrt(nearest2)


@njit(inline="always")
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True)
def free_flight(s, p, a0, a1) -> bool:
    """``Physics.drive`` of the clipped command ``a0, a1`` for a robot in free flight (state
    row ``s``, parameter row ``p``), or False (nothing changed) where its step could touch an
    obstacle: the clearance must exceed the step's travel by :data:`FREE_MARGIN`."""
    v, w = s[V], s[W]
    v += _clip(a0 * p[MAXV] - v, -p[DV], p[DV])
    w += _clip(a1 * p[MAXW] - w, -p[DW], p[DW])
    dt = p[DT]
    half = 0.5 * w * dt
    speed = v * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
    if s[CLEAR] <= abs(speed) * dt * (1.0 + 1e-9) + FREE_MARGIN:
        return False
    mid = s[ANG] + half
    vx, vy = speed * math.cos(mid), speed * math.sin(mid)
    h = p[H]
    x, y, ang, cx, cy, cang = s[X], s[Y], s[ANG], s[CX], s[CY], s[CANG]
    for _ in range(int(p[NSUB])):
        # cpBodyUpdatePosition: p + (v + v_bias) dt, a + (w + w_bias) dt, biases zero
        x += vx * h
        y += vy * h
        ang += w * h
        cx += vx * h
        cy += vy * h
        cang += w * h
    s[X], s[Y], s[ANG], s[CX], s[CY], s[CANG] = x, y, ang, cx, cy, cang
    s[VX], s[VY], s[VA], s[V], s[W] = vx, vy, w, v, w
    return True


@njit(cache=True)
def _observe(s, p, ranges, heading, lidar_range, goal_obs, obs, robot, achieved, desired):
    """``VectorObservation.observe`` (``goal_obs`` False) into ``obs``, else
    ``GoalObservation.observe`` into ``robot``, ``achieved``, ``desired``."""
    n = len(ranges)
    d = s[DIST]
    x, y = s[X], s[Y]
    if d > 0.0:
        gx, gy = p[GX] - x, p[GY] - y
        c, sn = math.cos(heading), math.sin(heading)
        cb, sb = (c * gx + sn * gy) / d, (c * gy - sn * gx) / d
    else:
        cb, sb = 1.0, 0.0
    fv = np.float32(_clip(s[V] / p[MAXV], -1.0, 1.0))
    fw = np.float32(_clip(s[W] / p[MAXW], -1.0, 1.0))
    if not goal_obs:
        for b in range(n):
            obs[b] = ranges[b] / lidar_range
        obs[n] = min(d * p[INVD], 1.0)
        obs[n + 1] = _clip(cb, -1.0, 1.0)
        obs[n + 2] = _clip(sb, -1.0, 1.0)
        obs[n + 3] = fv
        obs[n + 4] = fw
        return
    for b in range(n):
        robot[b] = ranges[b] / lidar_range
    robot[n] = math.cos(heading)
    robot[n + 1] = math.sin(heading)
    robot[n + 2] = fv
    robot[n + 3] = fw
    achieved[0] = x
    achieved[1] = y
    desired[0] = p[G32X]
    desired[1] = p[G32Y]


@njit(cache=True)
def vector_step(actions, eligible, resetting, limit, state, params, segments, n_segments,
                beam_cos, beam_sin, lidar_range, goal_obs, sparse, coefs, ranges, hits, obs,
                robot, achieved, desired, terms, stepped, stale, todo, rewards, terminated,
                truncated, success, collision, cost, clearance) -> int:
    """One env step of every ``eligible`` robot in free flight but those ``resetting``;
    ``stepped[k]`` says which (and marks them ``stale``), ``todo[:m]`` lists the others to step
    in their own env, ``m`` returned (-1, nothing done: an action not finite). ``limit > 0``:
    ``max_episode_steps`` truncates too.

    ``actions (N, 2)`` float64 (clipped here as ``FuzzyNavEnv.step`` clips), ``state`` and
    ``params`` rows as :data:`STATE` and :data:`PARAMS`, ``segments[k, :n_segments[k]]`` the
    lidar scene of sub-env ``k``, ``coefs`` the env's ``PROGRESS_COEF, SUCCESS_BONUS,
    TIME_PENALTY``. Out: lidar ``ranges``/``hits`` rows, the observation rows,
    the reward ``terms (N, 4)`` (dense: progress, success, collision, time; sparse: sparse,
    collision), their sum ``rewards``, ``terminated``, ``truncated``, ``success`` and
    ``clearance``. A step without contact: collision terms 0, terminated only by success."""
    for k in range(len(actions)):
        if not (math.isfinite(actions[k, 0]) and math.isfinite(actions[k, 1])):
            return -1
    ux, uy = np.empty(len(beam_cos)), np.empty(len(beam_cos))
    m = 0
    for k in range(len(actions)):
        stepped[k] = False
        if resetting[k]:
            continue
        s, p = state[k], params[k]
        a0 = _clip(actions[k, 0], -1.0, 1.0)
        a1 = _clip(actions[k, 1], -1.0, 1.0)
        if not (eligible[k] and free_flight(s, p, a0, a1)):
            todo[m] = k
            m += 1
            continue
        stepped[k] = stale[k] = True
        collision[k] = False
        cost[k] = 0.0
        s[STEPS] += 1.0
        x, y, ang = s[X], s[Y], s[ANG]
        heading = (ang + math.pi) % (2.0 * math.pi) - math.pi
        nearest = scan(segments[k, :n_segments[k]], x, y, ang, beam_cos, beam_sin,
                       lidar_range, ranges[k], hits[k], ux, uy)
        clearance[k] = s[CLEAR] = max(nearest - p[RADIUS], 0.0)
        prev = s[DIST]
        d = py_hypot(p[GX] - x, p[GY] - y)
        s[DIST] = d
        if goal_obs:
            dx = np.float64(np.float32(x)) - p[G32X]
            dy = np.float64(np.float32(y)) - p[G32Y]
        else:
            dx, dy = x - p[GX], y - p[GY]
        ok = dx * dx + dy * dy <= p[TOL2]
        success[k] = ok
        if sparse:
            terms[k, 0] = 0.0 if ok else -1.0
            terms[k, 1] = 0.0
            rewards[k] = terms[k, 0] + terms[k, 1]
        else:
            terms[k, 0] = coefs[0] * (prev - d)
            terms[k, 1] = coefs[1] if ok and s[REACHED] == 0.0 else 0.0
            terms[k, 2] = 0.0
            terms[k, 3] = coefs[2]
            rewards[k] = terms[k, 0] + terms[k, 1] + terms[k, 2] + terms[k, 3]
        if ok:
            s[REACHED] = 1.0
        terminated[k] = ok
        truncated[k] = s[STEPS] >= p[MAXSTEPS] or (limit > 0 and s[STEPS] >= limit)
        _observe(s, p, ranges[k], heading, lidar_range, goal_obs, obs[k], robot[k],
                 achieved[k], desired[k])
    return m


@njit(cache=True)
def gather(obs, robot, achieved, desired, rewards, terminated, truncated, success, collision,
           cost, state, clearance, terms, n_terms, autoreset, rows):
    """Fresh copies of the batched outputs of a step or reset: the observation arrays,
    rewards, ends, the info's arrays (success, collision, cost, distance, clearance, the
    ``(n_terms, N)`` reward terms) and their masks ``(7 + n_terms, N)`` (``rows``: the
    sub-envs in this info; the rest zero), and ``autoreset`` set to the ends (its ``or``)."""
    n = len(rewards)
    t = np.zeros((n_terms, n))
    masks = np.zeros((7 + n_terms, n), dtype=np.bool_)
    ok, coll, cst = np.zeros(n, np.bool_), np.zeros(n, np.bool_), np.zeros(n)
    dist, clear = np.zeros(n), np.zeros(n)
    done = False
    for k in range(n):
        autoreset[k] = terminated[k] or truncated[k]
        done = done or autoreset[k]
        if not rows[k]:
            continue
        masks[:, k] = True
        ok[k], coll[k], cst[k] = success[k], collision[k], cost[k]
        dist[k], clear[k] = state[k, DIST], clearance[k]
        for i in range(n_terms):
            t[i, k] = terms[k, i]
    return (obs.copy(), robot.copy(), achieved.copy(), desired.copy(), rewards.copy(),
            terminated.copy(), truncated.copy(), ok, coll, cst, dist, clear, t, masks, done)
