"""What construction builds, as the flat arrays the compiled field reads.

The planner builds its surfaces, candidate grid, crisp graph and branch index
with shapely, networkx and numpy (:mod:`~fuzzy_gym.fuzzy.surfaces`,
:mod:`~fuzzy_gym.fuzzy.crisp_graph`, :mod:`~fuzzy_gym.fuzzy.branch_index`). The
field of eq. 17 is evaluated by compiled per-point code (:mod:`~fuzzy_gym.fuzzy.field`,
:mod:`~fuzzy_gym.fuzzy.rules`) that reads them as the containers below: plain arrays
(compressed rows where a list per cell or per key is ragged) and the parameters as numbers.
Nothing here
is mutated after :func:`field_tables` returns.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.experimental import structref

from fuzzy_gym.fuzzy.structs import StructType
from fuzzy_gym.fuzzy.surfaces import surface_beyond, surface_distance

__all__ = ["FieldParams", "SurfaceGrid", "BranchArrays", "FieldTables", "Scratch",
           "SCRATCH_FIELDS", "field_tables", "candidate_lists", "pruned_and_sight", "SIGHT",
           "TOP", "RIVALS"]

TOP = 4  # surfaces per point that compete in eq. 12 (a fifth is below Gr's reach in practice)
RIVALS = TOP + 2  # surfaces ranked before the rival tests drop some (a wall seen through a wall)
# fractions of the way to a rival's nearest point probed for sight
SIGHT = np.linspace(0.05, 0.95, 8)
SIGHT.flags.writeable = False


class FieldParams(NamedTuple):
    """Numbers of the field, in the units the kernel uses (see :class:`~fuzzy_gym.FuzzyParams`)."""

    sigma: float  # m, obstacle width (eq. 1)
    sigma_goal: float  # m, goal width (eq. 8)
    # Eq's triangle (Fig. 7), in units of the generalized surfaces (eq_width / sigma)
    eq_width: float
    eq_tail_width: float  # reach of Eq's tail, same units (edge_width / sigma)
    eq_tail: float  # height of Eq's tail
    gr_width: float  # Gr's "almost" (Fig. 7), in surface units (gr_width / sigma)
    gr_width_m: float  # the same in metres (Rule III's Gr along the crisp graph)
    spacing: float  # m, boundary sampling of the crisp graph
    radius: float  # m, robot radius
    branch_reach: float  # m, the map-wide reach: the largest local reach (branches.reach)
    simplify: float  # m, tolerance of the simplified branch lines
    v_rep: float  # m/s, Rule I
    v_att: float  # m/s, Rules II and IV
    v_drift: float  # m/s, Rule III
    slow_radius: float  # m, speeds scale by min(1, d_goal / slow_radius)
    goal_x: float
    goal_y: float
    product_tnorm: bool  # eq. 12's t-norm: product (else min)
    exponential_reference: bool  # Rule I's reference function: exp(-r) (else triangular, eq. 4)
    gate_goal_region: bool  # Rule II acts in the goal's region only (Rule I faded there)
    guide_floor: float  # m/s, the least speed toward the cost-to-go guide (0: no floor)
    sight_slack: float  # m, how far a sight line may come inside the inflated obstacles


class SurfaceGrid(NamedTuple):
    """Per cell of a uniform grid, the surfaces that can matter there (ascending ids)."""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    start: np.ndarray  # (nx * ny + 1,) int64: cell c lists items[start[c]:start[c + 1]]
    items: np.ndarray  # int64 surface ids


@structref.register
class BranchArraysType(StructType):
    pass


class BranchArrays(structref.StructRefProxy):
    """The directed crisp graph as Rule III reads it (see
    :class:`~fuzzy_gym.fuzzy.branch_index.BranchIndex`).

    Per (grid cell, surface) key, sorted: the segments of the branches that bound the
    surface's Voronoi cell within reach of the cell, in runs of one branch each. Fields::

        x0: float
        y0: float
        cell: float
        nx: int
        ny: int
        n_surfaces: int
        keys: np.ndarray  # (n_keys,) int64 sorted: cell * n_surfaces + surface
        # (nx * ny + 1,) int64: cell c's keys are keys[cell_start[c]:cell_start[c + 1]]
        cell_start: np.ndarray
        key_start: np.ndarray  # (n_keys,) int64: first entry in segs
        key_count: np.ndarray  # (n_keys,) int64
        segs: np.ndarray  # int32 segment ids (the largest table of a big map), by key then branch
        ax: np.ndarray  # (S,) segment start x
        ay: np.ndarray
        ex: np.ndarray  # (S,) segment vector
        ey: np.ndarray
        len2: np.ndarray  # (S,) max(|segment|^2, 1e-300)
        seg_branch: np.ndarray  # (S,) int64
        # (S,) the crisp graph's cost to the goal at the segment's start (inf: none)
        cost_a: np.ndarray
        cost_b: np.ndarray  # (S,) the same at its end
        # (B,) int64: the surface on the left moving along branch b (the i of eq. 15)
        left: np.ndarray
        right: np.ndarray  # (B,) int64
        # (B,) int64: the branch the way to the goal takes after b (-1: none)
        next_branch: np.ndarray
        ends: np.ndarray  # (B, m, 2): where b's directed pieces end (inf-padded)
        # the reach grid (the same origin): its cell and shape, and
        # ((reach_nx + 1) * (reach_ny + 1),) the local reach at its nodes, node (i, j) at
        # i * (reach_ny + 1) + j: how far the crisp edges a point faces lie (fuzzy_gym.fuzzy.reach)
        reach_cell: float
        reach_nx: int
        reach_ny: int
        reach: np.ndarray
    """


structref.define_proxy(BranchArrays, BranchArraysType,
                       ['x0', 'y0', 'cell', 'nx', 'ny', 'n_surfaces', 'keys', 'cell_start',
                        'key_start', 'key_count', 'segs', 'ax', 'ay', 'ex', 'ey', 'len2',
                        'seg_branch', 'cost_a', 'cost_b', 'left', 'right', 'next_branch', 'ends',
                        'reach_cell', 'reach_nx', 'reach_ny', 'reach'])


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _new_branch_arrays(x0, y0, cell, nx, ny, n_surfaces, keys, cell_start, key_start, key_count,
                       segs, ax, ay, ex, ey, len2, seg_branch, cost_a, cost_b, left, right,
                       next_branch, ends, reach_cell, reach_nx, reach_ny, reach):
    return BranchArrays(x0=x0, y0=y0, cell=cell, nx=nx, ny=ny, n_surfaces=n_surfaces, keys=keys,
                        cell_start=cell_start, key_start=key_start, key_count=key_count,
                        segs=segs, ax=ax, ay=ay, ex=ex, ey=ey, len2=len2, seg_branch=seg_branch,
                        cost_a=cost_a, cost_b=cost_b, left=left, right=right,
                        next_branch=next_branch, ends=ends, reach_cell=reach_cell,
                        reach_nx=reach_nx, reach_ny=reach_ny, reach=reach)


@structref.register
class FieldTablesType(StructType):
    pass


class FieldTables(structref.StructRefProxy):
    """Everything the compiled field reads, behind one reference.

    A numba StructRef rather than a tuple: a call into the kernel then unboxes one pointer
    (under 1 us) instead of some forty arrays (about 7 us). Fields: ``surfaces``
    (:class:`~fuzzy_gym.fuzzy.surfaces.SurfaceArrays`), ``grid`` (:class:`SurfaceGrid`),
    ``sight`` (the same cells listing only the obstacle parts a sight line through the cell can
    come within the robot radius of, :func:`pruned_and_sight`), ``branches``
    (:class:`BranchArrays`), ``params`` (:class:`FieldParams`),
    ``max_candidates`` (the longest candidate list of a grid cell), ``per_key`` (the most
    segments the branch index lists under one (cell, surface) key, at least 1) and
    ``max_entries`` (room for Rule III's candidate edges of one point, from ``per_key``).
    Built by :func:`field_tables`; read in compiled code only.
    """


structref.define_proxy(FieldTables, FieldTablesType,
                       ["surfaces", "grid", "sight", "branches", "params", "max_candidates",
                        "per_key", "max_entries"])


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _new_field_tables(surfaces, grid, sight, branches, params, max_candidates, per_key,
                      max_entries):
    return FieldTables(surfaces=surfaces, grid=grid, sight=sight, branches=branches,
                       params=params, max_candidates=max_candidates, per_key=per_key,
                       max_entries=max_entries)


@structref.register
class ScratchType(StructType):
    pass


class Scratch(structref.StructRefProxy):
    """Per-point working arrays, allocated once per batch (per thread) in compiled code by
    :func:`fuzzy_gym.fuzzy.field.new_scratch`, which names each field (:data:`SCRATCH_FIELDS`).
    Fields, with their lengths (C: the longest candidate list, M: ``max_entries``, G: the
    guide's candidates, K: the surfaces)::

        cand_id: np.ndarray  # (C,) int64 surfaces near the point, ascending
        cand_r: np.ndarray  # (C,) distance to each (eq. 2)
        cand_ax: np.ndarray  # (C,) outward normal
        cand_ay: np.ndarray
        cand_s: np.ndarray  # (C,) generalized surface (eq. 5)
        cand_key: np.ndarray  # (C,) cand_s rounded to 1e-9 (the ranking's key)
        absorbed: np.ndarray  # (C,) bool: adds no Rule I repulsion (a seam of a stronger part)
        top: np.ndarray  # (RIVALS,) int64 positions in the candidate arrays, strongest first
        hidden: np.ndarray  # (RIVALS,) bool
        seen: np.ndarray  # (RIVALS * RIVALS,) int64 surfaces seen only through another one
        branch: np.ndarray  # (M,) int64 Rule III's candidate edges: branch id
        dist: np.ndarray  # (M,) distance from the point to the branch (m)
        mu: np.ndarray  # (M,) firing strength
        nx: np.ndarray  # (M,) drift direction (eq. 15)
        ny: np.ndarray
        keep: np.ndarray  # (M,) bool
        pair: np.ndarray  # (M,) int64: a surface pair's key (one_edge_per_pair)
        best: np.ndarray  # (M,) int64: the entry kept for each pair (one_edge_per_pair)
        next_of: np.ndarray  # (M,) int64: the branch each edge leads into (hand_over_head_on)
        # (ACC_SIZE,) eq. 17's sums and what the field adds after eq. 17: the slots ACC_NUM_X,
        # ACC_NUM_Y, ACC_DEN, ACC_FAMILY + family, ACC_GUIDE_X, ACC_GUIDE_Y, ACC_LIFT
        # (fuzzy_gym.fuzzy.control_law)
        acc: np.ndarray
        guide_f: np.ndarray  # (G,) the guide's candidate nodes: distance + cost to go
        guide_x: np.ndarray  # (G,)
        guide_y: np.ndarray
        # (GUIDE_SURFACES,) int64: the surfaces whose cell borders the guide listed, and their keys
        guide_surface: np.ndarray
        guide_key: np.ndarray
        # (G,) int64: 2 segment + (1 if toward its start), the end whose stops are still to
        # list (-1: none)
        guide_end: np.ndarray
        # (G,) the candidate's and the foot's t on that segment (0: the other end, 1: that end)
        guide_t_far: np.ndarray
        guide_t_foot: np.ndarray
        guide_blocker: np.ndarray  # (MAX_SIGHT_TESTS,) int64: the parts that blocked a sight line
        stamp: np.ndarray  # (K,) int64: the last sight test that looked at each surface
        sight: np.ndarray  # (1,) int64: sight tests so far
    """


SCRATCH_FIELDS = ("cand_id", "cand_r", "cand_ax", "cand_ay", "cand_s", "cand_key", "absorbed",
                  "top", "hidden", "seen", "branch", "dist", "mu", "nx", "ny", "keep", "pair",
                  "best", "next_of", "acc", "guide_f", "guide_x", "guide_y", "guide_surface",
                  "guide_key", "guide_end", "guide_t_far", "guide_t_foot", "guide_blocker",
                  "stamp", "sight")
"""The fields of :class:`Scratch`; its constructor takes each by name."""

structref.define_proxy(Scratch, ScratchType, list(SCRATCH_FIELDS))


@njit(cache=True, inline="always")
def _kth_smallest(values: np.ndarray, n: int, k: int) -> float:
    """The ``k``-th smallest of ``values[:n]`` (``1 <= k <= n``): ``np.sort(values[:n])[k - 1]``,
    keeping the ``k`` smallest so far in order (``k`` is small: the ranked surfaces)."""
    best = np.empty(k)
    best[:] = np.inf
    for i in range(n):
        v = values[i]
        if v < best[k - 1]:
            pos = k - 1
            while pos > 0 and best[pos - 1] > v:
                best[pos] = best[pos - 1]
                pos -= 1
            best[pos] = v
    return best[k - 1]


@njit(cache=True, inline="always")
def _renumbered(start: np.ndarray, items: np.ndarray, c: int, first: int, added: int,
                out: np.ndarray, k: int) -> int:
    """Cell ``c``'s list ``items[start[c]:start[c + 1]]`` into ``out`` from ``k``, the ids from
    ``first`` on ``added`` higher; returns where it ends."""
    for e in range(start[c], start[c + 1]):
        out[k] = items[e] + added if items[e] >= first else items[e]
        k += 1
    return k


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def pruned_and_sight(surf, start: np.ndarray, items: np.ndarray, x0: float, y0: float,
                     cell: float, ny: int, rank: int, within: float, prune: bool,
                     redo: np.ndarray, old: tuple, first: int, added: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(start, items, sight_start, sight_items)``: per cell of the lists ``start, items``, the
    listed surfaces that can matter at some point of the cell (all of them where not
    ``prune``), and of those the obstacle parts that come within the robot radius of it, in one
    pass (each listed surface's distance from the cell's centre computed once for both).

    Pruning: the field ranks a point's ``rank`` nearest listed surfaces and gives Rule I weight
    only within ``within`` metres (sigma plus the robot radius, triangular reference). With
    ``c`` the cell's centre, ``h`` its half diagonal and ``d_rank`` the distance from ``c`` to
    its ``rank``-th nearest listed surface, every point of the cell has ``rank`` listed
    surfaces within ``d_rank + h``; a surface farther than ``max(d_rank + h, within)`` from
    every point of the cell (its distance from ``c`` minus ``h``) is never ranked and weighs
    nothing there, so it is dropped: the same field with shorter lists where the map's largest
    clearance set a wide reach (big, open maps).

    Sight lists: a sight line (:func:`fuzzy_gym.fuzzy.guide.in_sight`) is blocked only by a part
    within the radius of one of its points, which lies in a cell it crosses: the parts whose
    distance from the cell's centre, less ``h``, is at most the radius, in the same order.

    A cell that lists ``rank`` surfaces or fewer ranks none away (nor does any without
    ``prune``): there only the obstacle parts that :func:`~fuzzy_gym.fuzzy.surfaces.surface_beyond`
    cannot place beyond the radius are measured, for the sight lists.

    Only the cells ``redo`` are made so; the others take the lists ``old`` (the four arrays
    made before ``added`` surfaces were inserted at id ``first``), their ids from ``first`` on
    ``added`` higher: the lists they would get (their surfaces are the same)."""
    old_start, old_items, old_sight_start, old_sight_items = old
    h = cell * math.sqrt(0.5)
    n_cells = len(start) - 1
    new_start = np.zeros(n_cells + 1, np.int64)
    sight_start = np.zeros(n_cells + 1, np.int64)
    new_items = np.empty(len(items) + len(old_items), np.int64)
    sight_items = np.empty(len(items) + len(old_items), np.int64)
    longest = 1
    for c in range(n_cells):
        longest = max(longest, start[c + 1] - start[c])
    dist = np.empty(longest)
    r = np.empty(longest)
    k = m = 0
    for c in range(n_cells):
        lo, hi = start[c], start[c + 1]
        if not redo[c]:
            k = _renumbered(old_start, old_items, c, first, added, new_items, k)
            m = _renumbered(old_sight_start, old_sight_items, c, first, added, sight_items, m)
            lo = hi  # nothing to make
        cx, cy = x0 + (c // ny + 0.5) * cell, y0 + (c % ny + 0.5) * cell
        ranked = prune and hi - lo > rank
        for e in range(lo, hi):
            s = items[e]
            if ranked or (surf.is_polygon[s] and not surface_beyond(surf, s, cx, cy, h + 1e-9)):
                r[e - lo] = surface_distance(surf, s, cx, cy)[0]
            else:  # kept unranked, and surely farther than a sight-list part: not measured
                r[e - lo] = math.inf
            dist[e - lo] = max(r[e - lo] + surf.radius, 0.0)
        bound = math.inf
        if ranked:
            # margin: an excluded surface's generalized value differs from the rank-th one's by
            # more than the ranking's rounding (1e-9 in units of sigma <= within)
            bound = max(_kth_smallest(dist, hi - lo, rank) + h, within) + 1e-6 * max(1.0, within)
        for e in range(lo, hi):
            if not prune or dist[e - lo] - h <= bound:
                s = items[e]
                new_items[k] = s
                k += 1
                if surf.is_polygon[s] and r[e - lo] - h <= 1e-9:  # a sight-list part
                    sight_items[m] = s
                    m += 1
        new_start[c + 1] = k
        sight_start[c + 1] = m
    if len(old_items):  # room was made for both: the lists alone
        return new_start, new_items[:k].copy(), sight_start, sight_items[:m].copy()
    return new_start, new_items[:k], sight_start, sight_items[:m]


def candidate_lists(surfaces, grid, params: FieldParams, previous: tuple | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(start, items, sight_start, sight_items)``: the candidate lists of the surface ``grid``
    (a :class:`~fuzzy_gym.fuzzy.surfaces.CandidateGrid`) as the field reads them (pruned, but
    with the exponential reference) and the sight lists, both made by
    :func:`pruned_and_sight`. ``previous``: those of the
    grid this one was extended from (its ``grown``: the new surfaces' first id, their number
    and the cells that list them), of which only those cells' lists are made again."""
    x0, y0, ny = float(grid.origin[0]), float(grid.origin[1]), int(grid.shape[1])
    start = np.zeros(len(grid.counts) + 1, np.int64)
    np.cumsum(grid.counts, out=start[1:])
    # the table lists each cell's ids ascending, padded with -1
    items = np.ascontiguousarray(grid.table[grid.table >= 0], dtype=np.int64)
    grown = getattr(grid, "grown", None) if previous is not None else None
    if grown is None:
        redo, first, added = np.ones(len(grid.counts), np.bool_), 0, 0
        old = (np.zeros(1, np.int64), np.zeros(0, np.int64)) * 2  # no lists before
    else:
        first, added, touched = grown
        redo = np.zeros(len(grid.counts), np.bool_)
        redo[touched] = True
        old = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in previous)
    # exp(-r) weighs every listed surface: the exponential reference keeps them all
    return pruned_and_sight(surfaces.arrays, start, items, x0, y0, grid.cell, ny, RIVALS,
                            params.sigma + params.radius, not params.exponential_reference, redo,
                            old, int(first), int(added))


def field_tables(surfaces, grid, branch_index, crisp, branch_ends: np.ndarray,
                 next_branch: np.ndarray, params: FieldParams,
                 lists: tuple | None = None) -> FieldTables:
    """Pack the planner's construction products into :class:`FieldTables`.

    ``grid`` is the :class:`~fuzzy_gym.fuzzy.surfaces.CandidateGrid` of the surfaces,
    ``branch_index`` the :class:`~fuzzy_gym.fuzzy.branch_index.BranchIndex`, ``crisp`` the
    :class:`~fuzzy_gym.fuzzy.crisp_graph.CrispGraph`; ``branch_ends (B, m, 2)`` and
    ``next_branch (B,)`` as from the planner's downstream-end table; ``lists``: the grid's
    :func:`candidate_lists`, where already made.
    """
    start, items, sight_start, sight_items = (
        candidate_lists(surfaces, grid, params) if lists is None else lists)
    counts = np.diff(start)
    surface_grid = SurfaceGrid(float(grid.origin[0]), float(grid.origin[1]), grid.cell,
                               int(grid.shape[0]), int(grid.shape[1]), start, items)
    sight_grid = surface_grid._replace(start=sight_start, items=sight_items)
    bi = branch_index
    if len(bi.a) >= 2**31:
        raise ValueError(f"crisp graph: {len(bi.a)} branch segments, more than the field's tables "
                         f"hold (2**31)")
    e = bi.b - bi.a
    i64 = lambda x: np.ascontiguousarray(x, dtype=np.int64)  # noqa: E731
    f64 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
    n_cells = bi.shape[0] * bi.shape[1]
    branches = _new_branch_arrays(
        x0=float(bi.origin[0]), y0=float(bi.origin[1]), cell=bi.cell, nx=int(bi.shape[0]),
        ny=int(bi.shape[1]), n_surfaces=bi.n_surfaces, keys=i64(bi.keys),
        cell_start=i64(np.searchsorted(bi.keys, np.arange(n_cells + 1) * bi.n_surfaces)),
        key_start=i64(bi.starts), key_count=i64(bi.counts),
        segs=np.ascontiguousarray(bi.segs, dtype=np.int32),
        ax=f64(bi.a[:, 0]), ay=f64(bi.a[:, 1]), ex=f64(e[:, 0]), ey=f64(e[:, 1]),
        len2=f64(np.maximum(e[:, 0] ** 2 + e[:, 1] ** 2, 1e-300)), seg_branch=i64(bi.branch),
        cost_a=f64(bi.cost_a), cost_b=f64(bi.cost_b), left=i64(crisp.left),
        right=i64(crisp.right), next_branch=i64(next_branch), ends=f64(branch_ends),
        reach_cell=bi.reach_cell, reach_nx=int(bi.reach_shape[0]),
        reach_ny=int(bi.reach_shape[1]), reach=f64(bi.node_reach),
    )
    per_key = max(int(bi.counts.max()) if len(bi.counts) else 0, 1)
    # Rule III lists each branch once per query: the nearest surface's, then up to TOP - 1
    # junction queries, then one hand-over edge per entry at most
    max_entries = 2 * TOP * per_key + 8
    return _new_field_tables(surfaces=surfaces.arrays, grid=surface_grid, sight=sight_grid,
                             branches=branches, params=params,
                             max_candidates=max(int(counts.max(initial=0)), 1), per_key=per_key,
                             max_entries=max_entries)
