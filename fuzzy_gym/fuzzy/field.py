"""The reference velocity of eq. 17 at a batch of points: one compiled kernel.

Per point, in the paper's order: the surfaces near the point and their
generalized values (eqs. 2, 5), the surfaces that compete in eq. 12 (ranked,
rivals that no free space separates dropped), the goal surface (eq. 9) and the
goal's region, Rules I-IV (:mod:`fuzzy_gym.fuzzy.rules`), the centre of
gravity (eq. 17), the floor of the crisp graph's cost to go
(:mod:`fuzzy_gym.fuzzy.guide`), the contact band and the slow-down near the goal (Section 4.4).

The kernel reads :class:`~fuzzy_gym.fuzzy.tables.FieldTables` (built once by the
planner) and writes, per point, the :data:`OUT_COLUMNS`: the velocity, eq. 17's
denominator, each rule family's weight, the guide direction and the floor's lift.

Compilation: every function is ``@njit(cache=True)``; the small helpers called in
loops are also ``inline="always"`` (a call's arguments cost reference counting;
inlined, most of it is pruned), and so are the per-point field and the batch loop
(one compiled function fewer in the chain that numba links and optimises again at each
level). The rules and the stages of Rule III and of the guide, once per point, are
compiled calls of their own: inlined, they made one function that took minutes to
compile. The containers passed between functions are StructRefs
(:mod:`fuzzy_gym.fuzzy.structs`). ``import fuzzy_gym`` compiles nothing; the first
call compiles and writes numba's on-disk cache (:mod:`fuzzy_gym.kernels` says where),
which later processes load. numba invalidates a cached function when *its own* file
changes, not when a function it calls in another file does: after editing a
kernel module, delete the ``*.nbi``/``*.nbc`` files under ``fuzzy_gym/fuzzy``
(``find fuzzy_gym -name '*.nb[ic]' -delete``).

Threads: :func:`field_batch` runs in the calling thread and starts no thread
pool, so processes (SB3's ``SubprocVecEnv`` workers, the evaluation pool) never
oversubscribe the cores; :func:`field_batch_parallel` splits a batch over
numba's threads and is used only when a caller asks for ``threads > 1``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fuzzy_gym.fuzzy.control_law import (
    ACC_DEN,
    ACC_GUIDE_X,
    ACC_GUIDE_Y,
    ACC_LIFT,
    ACC_SIZE,
    center_of_gravity_at,
)
from fuzzy_gym.fuzzy.fuzzy_graph import gr_at
from fuzzy_gym.fuzzy.guide import (
    GUIDE_SURFACES,
    MAX_SIGHT_TESTS,
    STOPS,
    guide_target,
    progress_floor,
)
from fuzzy_gym.fuzzy.membership import generalized_surface_at, obstacle_membership_at
from fuzzy_gym.fuzzy.primitives import grid_cell
from fuzzy_gym.fuzzy.rules import (
    attract_to_goal,
    avoid_obstacles,
    drift_along_edges,
    passage,
    round9,
    shift_to_goal,
    unit_at,
)
from fuzzy_gym.fuzzy.surfaces import surface_distance
from fuzzy_gym.fuzzy.tables import RIVALS, SIGHT, TOP, FieldTables, Scratch

__all__ = ["field_batch", "field_batch_parallel", "point_field", "new_scratch", "OUT_COLUMNS"]

OUT_COLUMNS = ("v_x", "v_y", "den", "avoid", "goal", "drift", "shift", "guide_x", "guide_y", "lift")
"""Per point: the velocity, eq. 17's denominator, each rule family's weight, the guide direction
(:mod:`fuzzy_gym.fuzzy.guide`; zero where there is none) and the speed the floor added along it.
From ``den`` on, column ``c`` is the accumulator's slot ``c``
(:data:`~fuzzy_gym.fuzzy.control_law.ACC_DEN` ... ``ACC_LIFT``)."""

# Thresholds of the rival tests and the contact band, in units of the parameter named
SIGHT_DEPTH = 0.25  # of the spacing: a sight probe this deep inside surface i is behind it
TOUCH_GAP = 0.5  # of the spacing: two surfaces with less free space between them touch (no
# passage: a seam, a shared vertex); the sampling's resolution, not the robot's (rules.PASSAGE_FADE)
CONTACT_BAND = 0.25  # of sigma: the band along the nearest surfaces where the inward part fades
CONTACT_SURFACES = 2  # the nearest surfaces the contact band acts on


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def new_scratch(t: FieldTables) -> Scratch:
    """Working arrays for one point at a time, sized for the map's longest lists
    (:class:`~fuzzy_gym.fuzzy.tables.Scratch`, each field by name)."""
    c, m = t.max_candidates, t.max_entries
    # the guide's candidates: per searched surface, per segment listed for it, both ends' stops
    g = GUIDE_SURFACES * 2 * STOPS * t.per_key + 8
    return Scratch(
        cand_id=np.empty(c, np.int64), cand_r=np.empty(c), cand_ax=np.empty(c),
        cand_ay=np.empty(c), cand_s=np.empty(c), cand_key=np.empty(c),
        absorbed=np.empty(c, np.bool_),
        top=np.empty(RIVALS, np.int64), hidden=np.empty(RIVALS, np.bool_),
        seen=np.empty(RIVALS * RIVALS, np.int64),
        branch=np.empty(m, np.int64), dist=np.empty(m), mu=np.empty(m), nx=np.empty(m),
        ny=np.empty(m), keep=np.empty(m, np.bool_), pair=np.empty(m, np.int64),
        best=np.empty(m, np.int64), next_of=np.empty(m, np.int64),
        acc=np.zeros(ACC_SIZE),
        guide_f=np.empty(g), guide_x=np.empty(g), guide_y=np.empty(g),
        guide_surface=np.empty(GUIDE_SURFACES, np.int64),
        guide_key=np.empty(GUIDE_SURFACES, np.int64), guide_end=np.empty(g, np.int64),
        guide_t_far=np.empty(g), guide_t_foot=np.empty(g),
        guide_blocker=np.empty(MAX_SIGHT_TESTS, np.int64),
        stamp=np.zeros(len(t.surfaces.owner), np.int64), sight=np.zeros(1, np.int64),
    )


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def near_surfaces(g, surf, sigma: float, sc: Scratch, x: float, y: float) -> int:
    """The surfaces listed in the point's grid cell, with ``r`` and ``alpha`` (eq. 2) and the
    generalized surface (eq. 5) of each; returns how many."""
    cell = grid_cell(g, x, y)
    cand_id, cand_r, cand_ax, cand_ay, cand_s, cand_key = (sc.cand_id, sc.cand_r, sc.cand_ax,
                                                           sc.cand_ay, sc.cand_s, sc.cand_key)
    n = 0
    for e in range(g.start[cell], g.start[cell + 1]):
        k = g.items[e]
        r, ax, ay = surface_distance(surf, k, x, y)
        cand_id[n], cand_r[n], cand_ax[n], cand_ay[n] = k, r, ax, ay
        cand_s[n] = generalized_surface_at(r, sigma)
        cand_key[n] = round9(cand_s[n])
        sc.absorbed[n] = False
        n += 1
    return n


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def rank_surfaces(sc: Scratch, n_cand: int) -> int:
    """The ``RIVALS`` strongest surfaces into ``sc.top``, by decreasing value (equal up to
    rounding: the lower id first, as in the crisp graph, so both name a ridge's surfaces alike)."""
    n_top = 0
    for c in range(n_cand):  # ids ascending: among equal values the earlier stays ahead
        key = sc.cand_key[c]
        pos = n_top
        while pos > 0 and sc.cand_key[sc.top[pos - 1]] < key:
            pos -= 1
        if pos >= RIVALS:
            continue
        for q in range(min(n_top, RIVALS - 1), pos, -1):
            sc.top[q] = sc.top[q - 1]
        sc.top[pos] = c
        n_top = min(n_top + 1, RIVALS)
    return n_top


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def seen_only_through(surf, spacing: float, x: float, y: float, k_i: int, qjx: float,
                      qjy: float) -> bool:
    """Whether the way from the point to ``q_j`` (a rival's nearest point) crosses surface ``i``."""
    for f in SIGHT:
        r, _, _ = surface_distance(surf, k_i, x + f * (qjx - x), y + f * (qjy - y))
        if r + surf.radius < -SIGHT_DEPTH * spacing:
            return True
    return False


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def drop_hidden_rivals(surf, spacing: float, sc: Scratch, n_top: int, x: float,
                       y: float) -> tuple[int, int]:
    """Drop from the ranking the surfaces that are no rival of a stronger one in eq. 12.

    A surface is no rival when the midpoint of the two surfaces' nearest points lies on an
    obstacle (a shared vertex, a decomposition seam, two stretches of one straight line: no
    free space separates them, so the locus of eq. 11 between them is not a path), or when
    it is a part of the same obstacle seen only through the stronger one (a pocket behind a
    wall; it is listed in ``sc.seen`` for Rule III). A part of the same obstacle that touches
    a stronger part is ``absorbed``: Rule I counts one stretch of boundary once. Keeps the
    ``TOP`` strongest; returns ``(n_top, n_seen)``.
    """
    rad, owner = surf.radius, surf.owner
    top, hidden, cand_id, cand_r, cand_ax, cand_ay = (sc.top, sc.hidden, sc.cand_id, sc.cand_r,
                                                      sc.cand_ax, sc.cand_ay)
    n_seen = 0
    for b in range(n_top):
        hidden[b] = False
    hidden_before = 0  # among the surfaces ranked above b
    # column by column: a pair's outcome for b is known before b's rank is
    for b in range(1, n_top):
        ranked = b - hidden_before < TOP  # b stays among the TOP strongest unless hidden itself
        for a in range(b):
            ci, cj = top[a], top[b]
            k_i, k_j = cand_id[ci], cand_id[cj]
            same = owner[k_i] == owner[k_j] and owner[k_i] >= 0
            if not same and (hidden[b] or not ranked):
                continue  # such a pair can only hide b, which changes nothing here
            r_i, aix, aiy = cand_r[ci], cand_ax[ci], cand_ay[ci]
            r_j, ajx, ajy = cand_r[cj], cand_ax[cj], cand_ay[cj]
            gap = passage(surf, x, y, k_i, r_i, aix, aiy, k_j, r_j, ajx, ajy, TOUCH_GAP * spacing)
            behind = False
            if same:
                qix, qiy = x - (r_i + rad) * aix, y - (r_i + rad) * aiy
                qjx, qjy = x - (r_j + rad) * ajx, y - (r_j + rad) * ajy
                # q_j behind the line through q_i normal to alpha_i: the sight line may cross i
                lb = (qjx - qix) * aix + (qjy - qiy) * aiy if r_i + rad > 1e-12 else -math.inf
                if lb < 1e-9:
                    behind = seen_only_through(surf, spacing, x, y, k_i, qjx, qjy)
            touching = gap < TOUCH_GAP * spacing
            if touching or behind:
                hidden[b] = True
            if behind:
                sc.seen[n_seen] = k_j
                n_seen += 1
            if touching and same:
                sc.absorbed[cj] = True
        hidden_before += hidden[b]
    kept = 0
    for b in range(n_top):
        if not hidden[b] and kept < TOP:
            top[kept] = top[b]
            kept += 1
    return kept, n_seen


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def absorb_touching(surf, spacing: float, sc: Scratch, n_cand: int, x: float, y: float,
                    prm) -> None:
    """Mark ``absorbed`` every surface near the point whose nearest point shares no free space
    with a stronger surface's (the touching test of :func:`drop_hidden_rivals`; stronger in
    :func:`rank_surfaces`' order), of any obstacle: Rule I counts one stretch of boundary
    once, through its strongest part.

    Project's extension: an obstacle is many convex parts (a traced wall dozens, and the
    pieces of a traced region with holes share their cut edges), and each part within
    ``sigma`` would add a repulsion of its own to eq. 17. Summed, a ragged wall's parts
    outweigh the one part of a small obstacle nearer the point and push the point into it,
    where the contact band holds it at zero clearance and the drift along their crisp edge,
    which has no part across it, leaves it. Touching is tested pairwise, so a stretch is
    absorbed part by part along its chain of neighbours (each touches a stronger one). Only
    the surfaces Rule I fires on are tested, and only in the free space: a point inside a
    part's inflation is in contact, where every part counts as before.
    """
    bound = TOUCH_GAP * spacing
    for c in range(n_cand):
        if sc.cand_r[c] <= 0.0:
            return  # in contact (inside a part's inflation): every part in contact pushes
    for c in range(n_cand):
        r_c = sc.cand_r[c]
        if sc.absorbed[c] or obstacle_membership_at(r_c, prm.sigma,
                                                    prm.exponential_reference) <= 0.0:
            continue
        key_c = sc.cand_key[c]
        for d in range(n_cand):
            if not (sc.cand_key[d] > key_c or (sc.cand_key[d] == key_c and d < c)):
                continue  # not stronger in the ranking's order (rank_surfaces)
            gap = passage(surf, x, y, sc.cand_id[d], sc.cand_r[d], sc.cand_ax[d], sc.cand_ay[d],
                          sc.cand_id[c], r_c, sc.cand_ax[c], sc.cand_ay[c], bound)
            if gap < bound:
                sc.absorbed[c] = True
                break


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def contact_band(sc: Scratch, n_top: int, vx: float, vy: float,
                 sigma: float) -> tuple[float, float]:
    """Rule I's rationale, enforced: close to the ``CONTACT_SURFACES`` nearest surfaces the
    velocity keeps no part that points into them.

    Off a ridge, eq. 15's level curves can bend into a near obstacle, and several weaker
    repulsions can add up to more than the nearest one's; within a band of ``CONTACT_BAND``
    sigma the inward part is removed progressively, all of it at contact (the nearest last:
    it is exact there). Project's extension: not one of the paper's rules.
    """
    for j in range(min(CONTACT_SURFACES, n_top) - 1, -1, -1):
        c = sc.top[j]
        ax, ay = sc.cand_ax[c], sc.cand_ay[c]
        inward = min(vx * ax + vy * ay, 0.0)
        f = min(max(1.0 - sc.cand_r[c] / (CONTACT_BAND * sigma), 0.0), 1.0) * inward
        vx, vy = vx - f * ax, vy - f * ay
    return vx, vy


@njit(cache=True, inline="always")
def point_field(surf, grid, sight, branches, prm, sc: Scratch, x: float,
                y: float) -> tuple[float, float]:
    """Eq. 17 at one point, with the guide's floor (:mod:`fuzzy_gym.fuzzy.guide`), the contact
    band and the slow-down near the goal; the sums of eq. 17 (denominator, the weight of each
    rule family), the guide direction and the floor's lift are left in ``sc.acc``, at the slots
    of :mod:`fuzzy_gym.fuzzy.control_law` (``ACC_DEN`` ... ``ACC_LIFT``)."""
    sc.acc[:] = 0.0
    n_cand = near_surfaces(grid, surf, prm.sigma, sc, x, y)
    n_top = rank_surfaces(sc, n_cand)
    n_top, n_seen = drop_hidden_rivals(surf, prm.spacing, sc, n_top, x, y)
    absorb_touching(surf, prm.spacing, sc, n_cand, x, y, prm)
    # the goal surface (eq. 9) on the obstacles' scale, so the goal's region (Goal^G above every
    # obstacle surface, eq. 11) is its Voronoi cell
    gx, gy = prm.goal_x - x, prm.goal_y - y
    d_goal = math.sqrt(gx * gx + gy * gy)
    goal_surface = 1.0 - d_goal / prm.sigma
    s_top = sc.cand_s[sc.top[0]] if n_top > 0 else -math.inf
    in_goal_region = gr_at(goal_surface - s_top, prm.gr_width)
    ngx, ngy = unit_at(gx, gy)  # eq. 14's n_g
    avoid_obstacles(sc, n_cand, in_goal_region, prm)  # Rule I
    attract_to_goal(sc, d_goal, in_goal_region, ngx, ngy, prm)  # Rule II
    # Rule III
    drift_along_edges(sc, n_cand, n_top, n_seen, surf, branches, x, y, in_goal_region, prm)
    shift_to_goal(sc, n_top, goal_surface, ngx, ngy, prm)  # Rule IV
    vx, vy = center_of_gravity_at(sc.acc)  # eq. 17
    if prm.guide_floor > 0.0:  # the crisp graph's cost to go leads on where the rules cancel
        ux, uy, found = guide_target(sc, n_cand, n_top, surf, sight, branches, x, y, prm)
        if found:
            vx, vy, sc.acc[ACC_LIFT] = progress_floor(vx, vy, ux, uy, prm.guide_floor)
            sc.acc[ACC_GUIDE_X], sc.acc[ACC_GUIDE_Y] = ux, uy
    vx, vy = contact_band(sc, n_top, vx, vy, prm.sigma)
    # Section 4.4: all speeds converge to zero at the goal
    slow = min(1.0, d_goal / prm.slow_radius)
    return vx * slow, vy * slow


@njit(cache=True, inline="always")
def _points_range(t: FieldTables, points: np.ndarray, out: np.ndarray, lo: int, hi: int) -> None:
    sc = new_scratch(t)
    # the tables' parts read off the reference once per batch: each read increfs every array in them
    surf, grid, sight, branches, prm = t.surfaces, t.grid, t.sight, t.branches, t.params
    for i in range(lo, hi):
        out[i, 0], out[i, 1] = point_field(surf, grid, sight, branches, prm, sc, points[i, 0],
                                           points[i, 1])
        for c in range(ACC_DEN, ACC_SIZE):  # OUT_COLUMNS from "den" on (a loop: a slice
            out[i, c] = sc.acc[c]  # assignment compiles numba's shape-mismatch error path)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def field_batch(t: FieldTables, points: np.ndarray, out: np.ndarray) -> None:
    """The field at ``points (n, 2)`` into ``out (n, 10)`` (:data:`OUT_COLUMNS`), in this thread."""
    _points_range(t, points, out, 0, len(points))


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _field_range(t: FieldTables, points: np.ndarray, out: np.ndarray, lo: int, hi: int) -> None:
    # a call of its own, not inlined into the parallel loop: each range allocates its own
    # scratch (inlined, numba's parallel pass may share one among the threads)
    _points_range(t, points, out, lo, hi)


@njit(cache=True, parallel=True, no_cfunc_wrapper=True, error_model="numpy")
def field_batch_parallel(t: FieldTables, points: np.ndarray, out: np.ndarray, chunks: int) -> None:
    """:func:`field_batch` split into ``chunks`` ranges over numba's threads
    (``numba.set_num_threads`` bounds how many run at once)."""
    n = len(points)
    for c in prange(chunks):
        _field_range(t, points, out, c * n // chunks, (c + 1) * n // chunks)
