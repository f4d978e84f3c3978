"""The four fuzzy rules (paper, Section 4.2: equations 13-16).

Two forms of the same equations:

- the rules' output directions vectorised over a leading axis of points
  (``avoid_direction`` ... ``shift_direction``), for plots and tests;
- the rules as compiled per-point functions, in the paper's order, that the
  field kernel (:mod:`fuzzy_gym.fuzzy.field`) calls: :func:`avoid_obstacles`
  (Rule I), :func:`attract_to_goal` (Rule II), :func:`drift_along_edges`
  (Rule III, with its edge selection in named stages) and :func:`shift_to_goal`
  (Rule IV). Each adds its fired instances to the sums of eq. 17
  (:func:`fuzzy_gym.fuzzy.control_law.add_rule`).

``alpha`` is an obstacle's outward unit normal at a point (so the obstacle
gradient of eq. 7 is ``-alpha / sigma``). The per-point functions read the
point's surfaces from a :class:`~fuzzy_gym.fuzzy.tables.Scratch` that
:func:`fuzzy_gym.fuzzy.field.near_surfaces` filled: ``cand_*`` are the surfaces
near the point, ``top[:n_top]`` the strongest of them (positions in ``cand_*``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fuzzy_gym.fuzzy.control_law import AVOID, DRIFT, GOAL, SHIFT, add_rule
from fuzzy_gym.fuzzy.fuzzy_graph import edge_membership_at, gr_at, t_norm_at
from fuzzy_gym.fuzzy.membership import (
    generalized_surface_at,
    goal_membership_at,
    obstacle_membership_at,
)
from fuzzy_gym.fuzzy.primitives import grid_cell, segment_offset_len2
from fuzzy_gym.fuzzy.reach import reach_at
from fuzzy_gym.fuzzy.surfaces import surface_distance_at

__all__ = ["R_MINUS_90", "unit", "avoid_direction", "attract_direction", "drift_direction",
           "shift_direction", "unit_at", "drift_direction_at", "avoid_obstacles", "attract_to_goal",
           "drift_along_edges", "shift_to_goal"]

R_MINUS_90 = np.array([[0.0, 1.0], [-1.0, 0.0]])
"""The rotation of eq. 15, ``[[0, 1], [-1, 0]]`` (clockwise by 90 degrees)."""
R_MINUS_90.flags.writeable = False

# Thresholds of the compiled rules (each is the value the field was built and recorded with)
SHIFT_SURFACES = 3  # Rule IV's surfaces k per point: the strongest three of the TOP ranked
MIN_DIRECTION2 = 0.25  # squared length above which a unit_at result is a direction: it is a
# unit vector or zero (eq. 15 is undefined where alpha_i = alpha_j), so any value in (0, 1) splits
OPPOSING_COS = -0.5  # cos 120 degrees: two drifts this far apart or more oppose each other
AHEAD_COS = 1e-9  # drop_opposing keeps a drift whose cos with the strongest one is above this
# (ahead of perpendicular, up to rounding)
PASSAGE_FADE = 0.5  # of the robot radius: a crisp edge's weight rises from 0 to full as the free
# space between its two surfaces (passage) rises from 0 to this; the robot's scale, not the
# boundary sampling's (field.TOUCH_GAP)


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


def shift_direction(n_goal: np.ndarray, alpha_k: np.ndarray, sigma: float) -> np.ndarray:
    """Rule IV, eq. 16: ``n_gk = grad(Goal - Ob_k) / |grad(Goal - Ob_k)|``.

    With eqs. 7 and 10, ``grad(Goal - Ob_k) = n_g / sigma + alpha_k / sigma``: the goal surface
    of eq. 9 on the obstacles' scale ``sigma``, the same surface that decides the goal's region
    (Goal^G above every obstacle surface, eq. 11). Project's extension: the paper has one
    sigma; here the goal's own width ``sigma_goal`` (:class:`~fuzzy_gym.FuzzyParams`) sets
    Rule II's membership (eq. 8) only, so Rule IV's direction does not depend on it. As the
    kernel computes it (:func:`shift_to_goal`).
    """
    return unit(np.asarray(n_goal, dtype=float) / sigma + np.asarray(alpha_k, dtype=float) / sigma)


# --- the rules at one point (compiled) ----------------------------------------------------------


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def unit_at(x: float, y: float) -> tuple[float, float]:
    """``(x, y) / |(x, y)|``; the zero vector stays zero."""
    n = math.sqrt(x * x + y * y)
    s = 1.0 / max(n, 1e-12) if n > 1e-12 else 0.0
    return x * s, y * s


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def drift_direction_at(alx: float, aly: float, arx: float, ary: float,
                       sigma: float) -> tuple[float, float]:
    """Eq. 15 at one point: ``R_-90 (alpha_j - alpha_i) / sigma``, normalised
    (:func:`drift_direction`)."""
    gx, gy = (arx - alx) / sigma, (ary - aly) / sigma
    return unit_at(gy, -gx)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def avoid_obstacles(sc, n_cand: int, in_goal_region: float, prm) -> None:
    """Rule I, eq. 13, for every surface near the point: weight ``Ob_k`` (eqs. 1-2, 4), speed
    ``v_rep``, direction ``n_k = alpha_k``.

    Project's extensions: with ``gate_goal_region`` the weight fades by ``1 - in_goal_region``
    (in the goal's region Rules II and IV lead); a convex part whose nearest point shares no
    free space with a stronger part's (``absorbed``: a seam, a shared vertex, the next part of
    a wall, of any obstacle in the free space: :func:`fuzzy_gym.fuzzy.field.drop_hidden_rivals`,
    :func:`fuzzy_gym.fuzzy.field.absorb_touching`) adds no second repulsion.
    """
    for c in range(n_cand):
        if sc.absorbed[c]:
            continue
        ob = obstacle_membership_at(sc.cand_r[c], prm.sigma, prm.exponential_reference)
        if prm.gate_goal_region:
            ob = ob * (1.0 - in_goal_region)
        if ob > 0.0:
            ux, uy = unit_at(sc.cand_ax[c], sc.cand_ay[c])
            add_rule(sc.acc, AVOID, ob, prm.v_rep, ux, uy)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def attract_to_goal(sc, d_goal: float, in_goal_region: float, ngx: float, ngy: float, prm) -> None:
    """Rule II, eq. 14: weight ``Goal`` (eq. 8), speed ``v_att``, direction ``n_g`` to the goal.

    Project's extension: with ``gate_goal_region`` the weight is ``Goal ∩ in_goal_region``
    (the paper's "when it is close to the goal"; everywhere, it would pull the robot into a
    trap whose back faces the goal).
    """
    w = goal_membership_at(d_goal, prm.sigma_goal)
    if prm.gate_goal_region:
        w = t_norm_at(w, in_goal_region, prm.product_tnorm)
    add_rule(sc.acc, GOAL, w, prm.v_att, ngx, ngy)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def shift_to_goal(sc, n_top: int, goal_surface: float, ngx: float, ngy: float, prm) -> None:
    """Rule IV, eq. 16, for the ``SHIFT_SURFACES`` strongest surfaces ``k``: weight ``Edge_gk``
    (eq. 12 between the goal surface of eq. 9 and surface ``k``, the strongest other surface as
    the rest), speed ``v_att``, direction ``n_gk = grad(Goal - Ob_k)`` normalised (eqs. 7, 10).

    The goal surface is on the obstacles' scale: ``goal_surface = 1 - d_goal / sigma`` and
    ``grad(Goal - Ob_k) = (n_g + alpha_k) / sigma`` (:func:`shift_direction`, the same
    direction over arrays). Project's extension: the paper has one sigma; the goal's own width
    ``sigma_goal`` sets Rule II's membership only.
    """
    s_top = sc.cand_s[sc.top[0]]
    s_second = sc.cand_s[sc.top[1]] if n_top > 1 else -math.inf
    for j in range(min(SHIFT_SURFACES, n_top)):
        c = sc.top[j]
        s_k, s_other = sc.cand_s[c], (s_second if j == 0 else s_top)
        mu = edge_membership_at(goal_surface, s_k, gr_at(goal_surface - s_other, prm.gr_width),
                                gr_at(s_k - s_other, prm.gr_width), prm.eq_width, prm.eq_tail_width,
                                prm.eq_tail, prm.product_tnorm)
        if mu > 0.0:
            ux, uy = unit_at(ngx / prm.sigma + sc.cand_ax[c] / prm.sigma,
                             ngy / prm.sigma + sc.cand_ay[c] / prm.sigma)
            add_rule(sc.acc, SHIFT, mu, prm.v_att, ux, uy)


# Rule III's edge selection, stage by stage. Its candidate edges live in sc.branch/dist/mu/nx/ny
# [0:n]; each stage returns the new n.


@njit(cache=True, inline="always")
def surface_at(sc, n_cand: int, surf, k: int, x: float, y: float) -> tuple[float, float, float]:
    """``(r, alpha_x, alpha_y)`` of surface ``k`` at the point: from the point's candidate list
    when it is there, else computed."""
    for c in range(n_cand):
        if sc.cand_id[c] == k:
            return sc.cand_r[c], sc.cand_ax[c], sc.cand_ay[c]
    return surface_distance_at(surf, k, x, y)


@njit(cache=True, inline="always")
def branch_segment2(x: float, y: float, br, s: int) -> float:
    """Squared distance from ``(x, y)`` to segment ``s`` of the branch index."""
    dx, dy = segment_offset_len2(x - br.ax[s], y - br.ay[s], br.ex[s], br.ey[s], br.len2[s])
    return dx * dx + dy * dy


@njit(cache=True, inline="always")
def edges_of_cell(sc, n: int, br, x: float, y: float, surface: int) -> int:
    """The crisp edges bounding ``surface``'s Voronoi cell near the point (the cell's border is
    made of the branches with ``surface`` on one side), each once, with the distance to it."""
    if surface < 0:
        return n
    cell = grid_cell(br, x, y)
    lo, hi = br.cell_start[cell], br.cell_start[cell + 1]  # the cell's keys are contiguous
    key = cell * br.n_surfaces + surface
    pos = lo
    while pos < hi and br.keys[pos] < key:  # few keys per cell
        pos += 1
    if pos >= hi or br.keys[pos] != key:
        return n
    first = br.key_start[pos]
    last = first + br.key_count[pos]
    segs, seg_branch, branch, dist = br.segs, br.seg_branch, sc.branch, sc.dist  # local views
    for e in range(first, last):  # runs of one branch: keep each run's nearest segment
        s = segs[e]
        d2 = branch_segment2(x, y, br, s)
        if e == first or seg_branch[s] != branch[n - 1]:
            if e > first:
                dist[n - 1] = math.sqrt(dist[n - 1])
            branch[n], dist[n] = seg_branch[s], d2
            n += 1
        elif d2 < dist[n - 1]:
            dist[n - 1] = d2
    dist[n - 1] = math.sqrt(dist[n - 1])
    return n


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def junction_edges(sc, n: int, n_top: int, br, x: float, y: float, prm) -> int:
    """Near a junction of three or more cells, the crisp edge between two surfaces that are both
    almost as near as the nearest one (Gr > 0 for both, eq. 12), but not the nearest itself.

    Project's extension (the paper fires Rule III on each fuzzy edge; the kernel lists the
    crisp edges bounding the nearest surface's cell, :func:`edges_of_cell`): near a junction
    those edges may all lead into it and hold the point there. Such an edge counts within
    ``gr_width`` of the point and where the point is not beyond its downstream end (there
    eq. 15 would lead on, away from the junction).
    """
    s_top = sc.cand_s[sc.top[0]]
    close = 0
    for j in range(1, n_top):
        close += sc.cand_s[sc.top[j]] >= s_top - prm.gr_width
    if close < 2:
        return n
    for j in range(1, n_top):
        c = sc.top[j]
        if not sc.cand_s[c] >= s_top - prm.gr_width:
            continue
        first = n
        last = edges_of_cell(sc, n, br, x, y, sc.cand_id[c])
        for e in range(first, last):
            b = sc.branch[e]
            other = br.right[b] if br.left[b] == sc.cand_id[c] else br.left[b]
            other_close = False
            for jj in range(1, n_top):
                cc = sc.top[jj]
                other_close |= sc.cand_id[cc] == other and sc.cand_s[cc] >= s_top - prm.gr_width
            d_end = math.inf
            for m in range(br.ends.shape[1]):
                dx, dy = x - br.ends[b, m, 0], y - br.ends[b, m, 1]
                d_end = min(d_end, math.sqrt(dx * dx + dy * dy))
            if other_close and sc.dist[e] <= prm.gr_width_m and sc.dist[e] < d_end - prm.simplify:
                sc.branch[n], sc.dist[n] = b, sc.dist[e]
                n += 1
    return n


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def reachable_edges(sc, n: int, n_seen: int, br, reach: float) -> int:
    """Keep the edges within ``reach`` (the point's local reach, :mod:`fuzzy_gym.fuzzy.reach`)
    whose surfaces the point sees: an edge with a surface seen only through another one (a
    pocket behind a wall) is no passage from here."""
    kept = 0
    for e in range(n):
        ok = sc.dist[e] <= reach
        for s in range(n_seen):
            ok &= br.left[sc.branch[e]] != sc.seen[s] and br.right[sc.branch[e]] != sc.seen[s]
        if ok:
            sc.branch[kept], sc.dist[kept] = sc.branch[e], sc.dist[e]
            kept += 1
    return kept


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def one_edge_per_pair(sc, n: int, br) -> int:
    """Two surfaces can meet along several branches: the nearest one counts (first among ties).

    One pass over the entries, with the distinct pairs seen so far in ``sc.pair`` and the best
    entry of each in ``sc.best`` (a point faces a few pairs, along many short branches where
    two walls meet)."""
    n_pairs = 0
    best = sc.best
    for e in range(n):
        b = sc.branch[e]
        key = min(br.left[b], br.right[b]) * br.n_surfaces + max(br.left[b], br.right[b])
        sc.keep[e] = False
        for q in range(n_pairs + 1):
            if q == n_pairs:  # a new pair
                sc.pair[q], best[q] = key, e
                sc.keep[e] = True
                n_pairs += 1
                break
            if sc.pair[q] == key:
                if sc.dist[e] < sc.dist[best[q]]:
                    sc.keep[best[q]], sc.keep[e] = False, True
                    best[q] = e
                break
    kept = 0
    for e in range(n):
        if sc.keep[e]:
            sc.branch[kept], sc.dist[kept] = sc.branch[e], sc.dist[e]
            kept += 1
    return kept


@njit(cache=True, inline="always")
def passage(surf, x: float, y: float, k_i: int, r_i: float, aix: float, aiy: float, k_j: int,
            r_j: float, ajx: float, ajy: float, bound: float) -> float:
    """The free space between surfaces i and j at the point: the clearance (m) at the midpoint of
    their nearest points (``inf`` where it is certainly above ``bound``).

    On a decomposition seam, at a shared vertex or between two stretches of one straight line
    that midpoint lies on an obstacle: the locus of eq. 11 there is no path. A convex surface
    seen from outside lies behind the line through its nearest point ``q`` normal to ``alpha``,
    so ``(x - q) . alpha`` bounds the distance from ``x`` to it below: the midpoint is evaluated
    only where the bounds leave the test open.
    """
    rad = surf.radius
    qix, qiy = x - (r_i + rad) * aix, y - (r_i + rad) * aiy
    qjx, qjy = x - (r_j + rad) * ajx, y - (r_j + rad) * ajy
    mx, my = 0.5 * (qix + qjx), 0.5 * (qiy + qjy)
    lb_i = (mx - qix) * aix + (my - qiy) * aiy if r_i + rad > 1e-12 else -math.inf
    lb_j = (mx - qjx) * ajx + (my - qjy) * ajy if r_j + rad > 1e-12 else -math.inf
    if not min(lb_i, lb_j) < bound + 1e-9:
        return math.inf
    # compiled calls, not inlined copies: the test is rarely open, and the copies cost compile time
    return min(surface_distance_at(surf, k_i, mx, my)[0],
               surface_distance_at(surf, k_j, mx, my)[0]) + rad


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def edge_strengths(sc, n: int, n_cand: int, surf, br, x: float, y: float, in_goal_region: float,
                   prm) -> int:
    """Eq. 12 for each candidate edge, and its eq. 15 direction; keeps the fired ones.

    ``Eq`` of the edge's two surfaces at the point; its ``Gr`` part ("both above the others")
    is measured along the crisp graph: the nearest edge that passes the passage test has
    ``Gr = 1``, others fade within ``gr_width`` metres. Faded out in the goal's region (Rules
    II and IV lead there). Eq. 15 is undefined where ``alpha_i = alpha_j``: no drift.
    """
    rad = surf.radius
    d_min = math.inf
    for e in range(n):
        k_l, k_r = br.left[sc.branch[e]], br.right[sc.branch[e]]
        r_l, alx, aly = surface_at(sc, n_cand, surf, k_l, x, y)
        r_r, arx, ary = surface_at(sc, n_cand, surf, k_r, x, y)
        gap = passage(surf, x, y, k_l, r_l, alx, aly, k_r, r_r, arx, ary, PASSAGE_FADE * rad)
        # eq. 5
        s_l, s_r = generalized_surface_at(r_l, prm.sigma), generalized_surface_at(r_r, prm.sigma)
        sc.mu[e] = edge_membership_at(s_l, s_r, min(max(gap / (PASSAGE_FADE * rad), 0.0), 1.0),
                                      1.0 - in_goal_region, prm.eq_width, prm.eq_tail_width,
                                      prm.eq_tail, prm.product_tnorm)
        sc.nx[e], sc.ny[e] = drift_direction_at(alx, aly, arx, ary, prm.sigma)
        if sc.mu[e] > 0.0:
            d_min = min(d_min, sc.dist[e])
    kept = 0
    for e in range(n):
        mu = t_norm_at(sc.mu[e], gr_at(-(sc.dist[e] - d_min), prm.gr_width_m), prm.product_tnorm)
        if mu > 0.0 and sc.nx[e] * sc.nx[e] + sc.ny[e] * sc.ny[e] > MIN_DIRECTION2:
            sc.branch[kept], sc.dist[kept], sc.mu[kept] = sc.branch[e], sc.dist[e], mu
            sc.nx[kept], sc.ny[kept] = sc.nx[e], sc.ny[e]
            kept += 1
    return kept


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def round9(x: float) -> float:
    """``np.round(x, 9)``: firing strengths equal up to rounding count as a tie."""
    return np.rint(x * 1e9) / 1e9


@njit(cache=True, inline="always")
def stronger(sc, e: int, f: int) -> bool:
    """Whether drift ``e`` ranks before drift ``f``: a larger (rounded) weight, then the lower
    branch index, then the earlier entry."""
    me, mf = round9(sc.mu[e]), round9(sc.mu[f])
    if me != mf:
        return me > mf
    if sc.branch[e] != sc.branch[f]:
        return sc.branch[e] < sc.branch[f]
    return e < f


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def hand_over_head_on(sc, n: int, n_cand: int, surf, br, x: float, y: float, prm) -> int:
    """Two edges that lead head-on into one junction (the point between them, in front of a gap
    or a channel) hand over to the junction's outgoing edge.

    Project's extension (not in the paper): their own eq. 15 directions there run across the
    way to the junction and cancel along it. Drifts are grouped by the branch they lead into
    (``sc.next_of``); a group whose members oppose its strongest one (cos below
    ``OPPOSING_COS``) is replaced by one drift along that branch, of the strongest's weight.
    (If that branch is itself a candidate here, it is kept as well.)
    """
    # local views of the scratch
    branch, nx_, ny_, keep, nxt_of = sc.branch, sc.nx, sc.ny, sc.keep, sc.next_of
    n_out = n
    for e in range(n):
        keep[e] = True
        nxt_of[e] = br.next_branch[branch[e]]
    for e in range(n):
        nxt = nxt_of[e]
        if nxt < 0:
            continue
        head = e
        for f in range(n):
            if nxt_of[f] == nxt and stronger(sc, f, head):
                head = f
        if head != e:
            continue  # each group is handled once, by its strongest member
        clash = False
        for f in range(n):
            if nxt_of[f] == nxt:
                clash |= nx_[f] * nx_[head] + ny_[f] * ny_[head] < OPPOSING_COS
        if not clash:
            continue
        _, alx, aly = surface_at(sc, n_cand, surf, br.left[nxt], x, y)
        _, arx, ary = surface_at(sc, n_cand, surf, br.right[nxt], x, y)
        ux, uy = drift_direction_at(alx, aly, arx, ary, prm.sigma)
        if ux * ux + uy * uy <= MIN_DIRECTION2:
            continue
        for f in range(n):
            if nxt_of[f] == nxt:
                keep[f] = False
        branch[n_out], sc.dist[n_out], sc.mu[n_out] = nxt, sc.dist[head], sc.mu[head]
        nx_[n_out], ny_[n_out], keep[n_out] = ux, uy, True
        n_out += 1
    kept = 0
    for e in range(n_out):
        if keep[e]:
            branch[kept], sc.dist[kept], sc.mu[kept] = branch[e], sc.dist[e], sc.mu[e]
            nx_[kept], ny_[kept] = nx_[e], ny_[e]
            kept += 1
    return kept


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def drop_opposing(sc, n: int, br) -> int:
    """A drift that opposes the point's strongest one, or runs perpendicular to it (cos at most
    ``AHEAD_COS``), is dropped, except the edge the strongest leads into while it is less than
    120 degrees off (cos above ``OPPOSING_COS``: its continuation past the junction ahead; at a
    45-degree junction it is perpendicular).

    Project's extension (the paper blends every fired drift): where two routes round an
    obstacle cost the same the point lies on a saddle of the field; blended, the two drifts
    would cancel along the mirror line and hold the robot on it.
    """
    if n == 0:
        return 0
    lead = 0
    for e in range(1, n):
        if stronger(sc, e, lead):
            lead = e
    lx, ly = sc.nx[lead], sc.ny[lead]
    ahead = br.next_branch[sc.branch[lead]]
    kept = 0
    for e in range(n):
        cos = sc.nx[e] * lx + sc.ny[e] * ly
        if cos > AHEAD_COS or (sc.branch[e] == ahead and cos > OPPOSING_COS):
            sc.branch[kept], sc.mu[kept], sc.nx[kept], sc.ny[kept] = (sc.branch[e], sc.mu[e],
                                                                      sc.nx[e], sc.ny[e])
            kept += 1
    return kept


@njit(cache=True, inline="always")
def drift_along_edges(sc, n_cand: int, n_top: int, n_seen: int, surf, br, x: float, y: float,
                      in_goal_region: float, prm) -> None:
    """Rule III, eq. 15: drift along the directed crisp edges near the point, speed ``v_drift``.

    The candidate edges are those bounding the nearest surface's Voronoi cell (the point lies
    in it) plus the junction edges (:func:`junction_edges`); then :func:`reachable_edges`
    (within the point's local reach),
    :func:`one_edge_per_pair`, the firing strengths of eq. 12 (:func:`edge_strengths`), the
    hand-over at head-on junctions (:func:`hand_over_head_on`) and :func:`drop_opposing`.
    The junction edges, the hand-over and the dropping of opposed drifts are the project's
    extensions of the paper's Rule III (each says why in its docstring).
    """
    if n_top == 0:
        return
    # an int64 zero, not the literal 0: numba would compile the stages once for each type
    n = edges_of_cell(sc, np.int64(0), br, x, y, sc.cand_id[sc.top[0]])
    n = junction_edges(sc, n, n_top, br, x, y, prm)
    n = reachable_edges(sc, n, n_seen, br, reach_at(br, x, y))
    n = one_edge_per_pair(sc, n, br)
    n = edge_strengths(sc, n, n_cand, surf, br, x, y, in_goal_region, prm)
    n = hand_over_head_on(sc, n, n_cand, surf, br, x, y, prm)
    n = drop_opposing(sc, n, br)
    for e in range(n):
        add_rule(sc.acc, DRIFT, sc.mu[e], prm.v_drift, sc.nx[e], sc.ny[e])
