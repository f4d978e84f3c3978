"""The crisp graph's cost to go as a guide, and the floor it puts under the field (compiled).

The paper's claim is that the field "does not fall into local minima": the fuzzy
graph leads every point to the goal. The rules of eqs. 13-16 blend directions,
and a blend can cancel: Rule IV pulling toward a goal behind a wall against Rule
I's push off it, a weak Eq-tail drift against a repulsion, two drifts of a saddle.
The guide restates what the crisp graph already knows as a potential whose only
minimum is the goal:

    Phi(p) = min over the points u of the crisp graph near p, and the goal,
             that p sees within the reach R(p):   |p - u| + C(u)

- ``C(u)``: the cost to the goal along the directed crisp graph, the Dijkstra cost
  the paper's sub-optimal path is built from: 0 at the goal, exact at the ends of the
  crisp segments, and inside a segment the cheaper way through one of its ends (the
  end's cost plus the length to it). Never less than the length of the way left (an
  edge costs its length times ``1 + clearance_weight exp(-clearance / scale)``), so
  the goal, when it is in sight and in reach, is the best point.
- "Sees": the sight line ``p-u`` keeps the robot radius from every obstacle
  (:func:`in_sight`: exact, up to ``sight_slack``: 5 % of the boundary sampling, at most
  half the radius).
- The points ``u``: on the crisp segments bounding the nearest surface's Voronoi
  cell near the point (the branch index Rule III reads; the retraction from the
  nearest obstacle leads to that border), and those of the strongest three surfaces
  almost as near (Gr's ``gr_width``: across a ridge or a decomposition seam the nearest
  surface flips from point to point); per segment its best point within reach (the
  farthest toward its cheaper end) and stops back to the point nearest ``p``
  (:func:`_candidates`).
- ``R(p)``: the local reach (:mod:`fuzzy_gym.fuzzy.reach`), set by the clearance of the
  ridge discs near ``p`` (the crisp edge a free point faces lies within the clearance of a
  disc that covers it) and at most the map-wide reach; ``R`` is 1-Lipschitz.

The guide direction ``g`` points from ``p`` to the best ``u``. A step of length ``h``
toward ``u`` keeps ``u`` in reach, because ``R`` is 1-Lipschitz:
``|p' - u| = |p - u| - h <= R(p) - h <= R(p')``; and in sight, because the new sight line
is part of the old one. So ``Phi`` falls by the step's length: along ``g``, ``Phi`` has
no minimum but the goal.
The floor (:func:`progress_floor`) gives eq. 17's velocity a component of at least
``guide_floor * v_att`` along ``g`` where the rules lack it, fading out their part
across ``g`` (all of it once they lack a quarter of the floor); where the rules
already make that progress it changes nothing. The contact band and the slow-down
near the goal come after it: within a quarter of sigma of the two nearest surfaces
the part into them is removed, and within ``slow_radius`` of the goal every speed
scales down. Not proved: a velocity with a part across ``g`` can
carry the point until ``u`` passes out of sight behind a corner (``Phi`` then jumps
up to the next point's value), and the candidate set changes where the nearest
surfaces do. The stall hunter (``fuzzy-gym bench convergence --hunt``) checks the
result on adversarial maps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fuzzy_gym.fuzzy.primitives import grid_cell, grid_cell_ij, point_segment2
from fuzzy_gym.fuzzy.reach import reach_at

__all__ = ["in_sight", "guide_target", "progress_floor", "MAX_SIGHT_TESTS", "GUIDE_SURFACES"]

# cell borders searched per point: the nearest surface's and up to 3 almost as near
GUIDE_SURFACES = 4
# candidate points per end of a crisp segment at most, from its best point in reach back to its foot
STOPS = 4
STOP_SPACING = 0.5  # m between them
FADE = 0.25  # of the floor: the rules' part across g is gone once they lack this much progress
MAX_SIGHT_TESTS = 16  # sight lines tried per point, best first (a point that the obstacle part
# blocking an earlier one hides too is dropped untested: behind a wall the best are hidden)


@njit(cache=True, inline="always")
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def segment_to_edge2(px: float, py: float, ux: float, uy: float, ax: float, ay: float, ex: float,
                     ey: float, inv_len2: float) -> float:
    """Squared distance between segment ``p-u`` and edge ``a-(a+e)`` (0 where they cross)."""
    bx, by = ax + ex, ay + ey
    o1, o2 = _orient(px, py, ux, uy, ax, ay), _orient(px, py, ux, uy, bx, by)
    o3, o4 = _orient(ax, ay, bx, by, px, py), _orient(ax, ay, bx, by, ux, uy)
    if o1 * o2 < 0.0 and o3 * o4 < 0.0:
        return 0.0
    dx, dy = ux - px, uy - py
    l2 = dx * dx + dy * dy
    inv = 1.0 / l2 if l2 > 1e-300 else 0.0
    return min(point_segment2(px, py, ax, ay, ex, ey, inv_len2),
               point_segment2(ux, uy, ax, ay, ex, ey, inv_len2),
               point_segment2(ax, ay, px, py, dx, dy, inv),
               point_segment2(bx, by, px, py, dx, dy, inv))


@njit(cache=True, inline="always")
def segment_distance2(surf, k: int, px: float, py: float, ux: float, uy: float) -> float:
    """Squared distance between segment ``p-u`` and convex part ``k`` (its polygon: a segment
    that enters it crosses its border, as ``p`` lies outside)."""
    d2 = math.inf
    for e in range(surf.edge_start[k], surf.edge_start[k + 1]):
        d2 = min(d2, segment_to_edge2(px, py, ux, uy, surf.ax[e], surf.ay[e], surf.ex[e],
                                      surf.ey[e], surf.inv_len2[e]))
    return d2


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def in_sight(grid, surf, sc, px: float, py: float, ux: float, uy: float, slack: float) -> int:
    """Whether the sight line ``p-u`` keeps the robot radius, less ``slack``, from every obstacle:
    -1 if it does, else the first obstacle part found in its way.

    Walks the cells of the sight grid (``grid``: per cell, the obstacle parts within the
    robot radius of one of its points, :func:`fuzzy_gym.fuzzy.tables.pruned_and_sight`) that the
    line crosses (Amanatides-Woo) and measures each part listed there once (a lower bound
    first: the distance from the part's centroid to the line less its extent). Exact: a part
    that comes within the robot radius of a point of the line is listed in that point's cell.
    The arena walls need no test: both ends keep the radius from them, and they are straight.
    """
    sc.sight[0] += 1
    query = sc.sight[0]
    near2 = max(surf.radius - slack, 0.0) ** 2
    i, j = grid_cell_ij(grid, px, py)
    i_end, j_end = grid_cell_ij(grid, ux, uy)
    dx, dy = ux - px, uy - py
    inv = 1.0 / max(dx * dx + dy * dy, 1e-300)
    step_i = 1 if dx > 0 else -1
    step_j = 1 if dy > 0 else -1
    # the line's parameter where it crosses the next cell border in x and in y, and per cell
    t_dx = grid.cell / abs(dx) if dx != 0.0 else math.inf
    t_dy = grid.cell / abs(dy) if dy != 0.0 else math.inf
    t_x = (grid.x0 + (i + (1 if dx > 0 else 0)) * grid.cell - px) / dx if dx != 0.0 else math.inf
    t_y = (grid.y0 + (j + (1 if dy > 0 else 0)) * grid.cell - py) / dy if dy != 0.0 else math.inf
    for _ in range(grid.nx + grid.ny + 2):
        cell = i * grid.ny + j
        for e in range(grid.start[cell], grid.start[cell + 1]):
            k = grid.items[e]
            if sc.stamp[k] == query or not surf.is_polygon[k]:
                continue
            sc.stamp[k] = query
            reach = surf.extent[k] + surf.radius - slack
            if point_segment2(surf.centroid_x[k], surf.centroid_y[k], px, py, dx, dy,
                               inv) >= reach * reach:
                continue
            d2 = segment_distance2(surf, k, px, py, ux, uy)
            if d2 < near2 or d2 == 0.0:
                return k
        if i == i_end and j == j_end:
            break
        if t_x < t_y:
            t_x += t_dx
            i += step_i
        else:
            t_y += t_dy
            j += step_j
        if not (0 <= i < grid.nx and 0 <= j < grid.ny):
            break
    return -1


@njit(cache=True, inline="always")
def _add(sc, n: int, x: float, y: float, ux: float, uy: float, cost: float, end: int) -> int:
    """Append candidate ``u`` with ``|p - u| + cost``; ``end`` is the segment end whose further
    stops it stands for (:func:`_more_stops`; -1: none)."""
    d = math.sqrt((ux - x) ** 2 + (uy - y) ** 2)
    if d > 1e-9 and n < len(sc.guide_f):
        sc.guide_f[n], sc.guide_x[n], sc.guide_y[n] = d + cost, ux, uy
        sc.guide_end[n] = end
        n += 1
    return n


@njit(cache=True, inline="always")
def _segment_end(br, s: int, toward_a: int) -> tuple[float, float, float, float, float, float]:
    """Segment ``s`` run from its other end (t = 0) to the end aimed at (t = 1): that start, the
    direction, the cost at the end aimed at and at the other one."""
    if toward_a:
        return (br.ax[s] + br.ex[s], br.ay[s] + br.ey[s], -br.ex[s], -br.ey[s], br.cost_a[s],
                br.cost_b[s])
    return br.ax[s], br.ay[s], br.ex[s], br.ey[s], br.cost_b[s], br.cost_a[s]


@njit(cache=True, inline="always")
def _stop_count(t_far: float, t_foot: float, length: float) -> int:
    return min(STOPS, 1 + int((t_far - t_foot) * length / STOP_SPACING))


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _more_stops(sc, n: int, br, x: float, y: float, c: int, f_far: float) -> int:
    """Append the stops that follow candidate ``c`` (whose ``|p - u| + C(u)`` is ``f_far``) on its
    segment, back toward the point nearest to ``p`` (:func:`_candidates`); none if it has none
    or they were listed. A stop's value is at least ``f_far``: where ``p`` lies on the
    segment's line the two are equal, and rounding must not put the stop first."""
    end = sc.guide_end[c]
    if end < 0:
        return n
    sc.guide_end[c] = -1
    s, toward_a = end // 2, end % 2
    ox, oy, dx, dy, c_end, _ = _segment_end(br, s, toward_a)
    length = math.sqrt(br.len2[s])
    t_far, t_foot = sc.guide_t_far[c], sc.guide_t_foot[c]
    stops = _stop_count(t_far, t_foot, length)
    for q in range(1, stops):
        t = t_far - (t_far - t_foot) * q / max(stops - 1, 1)
        listed = _add(sc, n, x, y, ox + t * dx, oy + t * dy, c_end + (1.0 - t) * length, -1)
        if listed > n:
            sc.guide_f[n] = max(sc.guide_f[n], f_far)
        n = listed
    return n


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _key_position(br, x: float, y: float, surface: int) -> int:
    """Where the branch index lists the point's cell and ``surface`` (-1: nothing listed)."""
    if surface < 0:
        return -1
    cell = grid_cell(br, x, y)
    lo, hi = br.cell_start[cell], br.cell_start[cell + 1]
    key = cell * br.n_surfaces + surface
    pos = lo
    while pos < hi and br.keys[pos] < key:  # few keys per cell
        pos += 1
    return pos if pos < hi and br.keys[pos] == key else -1


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _listed_before(sc, br, searched: int, s: int, surface: int) -> bool:
    """Whether segment ``s``, listed for ``surface``, was listed for one of the ``searched``
    surfaces before it: the border its branch draws between ``surface`` and the surface on its
    other side, when that one was searched (the same candidates again)."""
    b = br.seg_branch[s]
    other = br.left[b] if br.right[b] == surface else br.right[b]
    for k in range(searched):
        if sc.guide_surface[k] == other:
            pos = sc.guide_key[k]
            for e in range(br.key_start[pos], br.key_start[pos] + br.key_count[pos]):
                if br.segs[e] == s:
                    return True
    return False


@njit(cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, error_model="numpy")
def _candidates(sc, n: int, br, x: float, y: float, surface: int, searched: int,
                reach: float) -> int:
    """Candidate guide points on the crisp segments listed for the point's cell and ``surface``
    (the key of ``sc.guide_key[searched]``), each with ``|p - q| + C(q)``; a segment listed
    for one of the ``searched`` surfaces before is skipped (its candidates are listed).

    On a segment, ``C(q)`` is the cost of an end plus the length from ``q`` to it (the way
    through that end; a graph edge costs at least its length): toward that end ``|p - q| + C(q)``
    never rises, so the best point within ``reach`` is the one farthest toward it. Both ends
    count where each is a shortcut from the other (a piece split in two whose halves flow
    apart); listed per end: that farthest point, and when it comes up (:func:`_more_stops`)
    stops back to the point nearest to ``p``, one every ``STOP_SPACING`` metres, ``STOPS`` at
    most (when the far one is out of sight, a nearer one may not be). Appends to the ``n``
    already listed; returns the new count.
    """
    pos = sc.guide_key[searched]
    r2 = reach * reach
    for e in range(br.key_start[pos], br.key_start[pos] + br.key_count[pos]):
        s = br.segs[e]
        if searched and _listed_before(sc, br, searched, s, surface):
            continue
        a2 = br.len2[s]
        length = math.sqrt(a2)
        for toward_a in range(2):
            # from the other end (t = 0) to the end aimed at (t = 1), whose cost is c_end
            ox, oy, dx, dy, c_end, c_other = _segment_end(br, s, toward_a)
            if not c_end < min(c_other + length, math.inf):
                continue  # no shortcut: the way from this segment goes through its other end
            wx, wy = ox - x, oy - y
            t_foot = min(max(-(wx * dx + wy * dy) / a2, 0.0), 1.0)
            fx, fy = wx + t_foot * dx, wy + t_foot * dy
            if fx * fx + fy * fy > r2:
                break  # the segment stays out of reach
            # the largest t with |w + t d| <= reach: the larger root of a2 t^2 + 2 b t + |w|^2 - r^2
            b = wx * dx + wy * dy
            t_far = min((-b + math.sqrt(max(b * b - a2 * (wx * wx + wy * wy - r2), 0.0))) / a2, 1.0)
            # the farthest point now; the stops behind it cost no less, and are listed when it
            # comes up (_more_stops)
            end = 2 * s + toward_a if _stop_count(t_far, t_foot, length) > 1 else -1
            if n < len(sc.guide_f):
                sc.guide_t_far[n], sc.guide_t_foot[n] = t_far, t_foot
            listed = _add(sc, n, x, y, ox + t_far * dx, oy + t_far * dy,
                          c_end + (1.0 - t_far) * length, end)
            if listed == n and end >= 0 and n < len(sc.guide_f):  # p is that point: its stops now
                sc.guide_end[n] = end
                listed = _more_stops(sc, n, br, x, y, n, c_end + (1.0 - t_far) * length)
            n = listed
    return n


@njit(cache=True, inline="always")
def _search(sc, n: int, br, x: float, y: float, surface: int, searched: int,
            reach: float) -> tuple[int, int]:
    """:func:`_candidates` of ``surface`` after the ``searched`` ones; returns the new count of
    candidates and of searched surfaces (one more, unless nothing is listed for it)."""
    pos = _key_position(br, x, y, surface)
    if pos < 0:
        return n, searched
    sc.guide_surface[searched], sc.guide_key[searched] = surface, pos
    return _candidates(sc, n, br, x, y, surface, searched, reach), searched + 1


@njit(cache=True, inline="always")
def _next_in_rank(sc, n_cand: int, prev: int) -> int:
    """The candidate surface after ``prev`` in the ranking's order (``cand_key`` descending, then
    the list's order, as :func:`fuzzy_gym.fuzzy.field.rank_surfaces` ranks); -1: none."""
    key_prev, best = sc.cand_key[prev], -1
    for c in range(n_cand):
        key = sc.cand_key[c]
        if key < key_prev or (key == key_prev and c > prev):  # after prev
            if best < 0 or key > sc.cand_key[best]:  # ties: the earlier stays
                best = c
    return best


@njit(cache=True, inline="always")
def _hidden(sc, surf, blockers: int, px: float, py: float, ux: float, uy: float,
            slack: float) -> bool:
    """Whether one of the first ``blockers`` parts of ``sc.guide_blocker`` (each blocked an earlier
    sight line) comes within the robot radius, less ``slack``, of the line ``p-u`` too."""
    near2 = max(surf.radius - slack, 0.0) ** 2
    for b in range(blockers):
        d2 = segment_distance2(surf, sc.guide_blocker[b], px, py, ux, uy)
        if d2 < near2 or d2 == 0.0:
            return True
    return False


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def guide_target(sc, n_cand: int, n_top: int, surf, sight, br, x: float, y: float,
                 prm) -> tuple[float, float, bool]:
    """The guide direction ``g`` at the point (module doc): toward the goal when it is within
    the point's reach (:func:`fuzzy_gym.fuzzy.reach.reach_at`) and in sight (no point of the
    graph costs less), else toward the candidate in sight of least ``|p - u| + C(u)``;
    ``found`` is False where none is in sight (no floor there).

    Candidates are tried best first, ``MAX_SIGHT_TESTS`` sight lines at most; a candidate that
    an obstacle part which blocked an earlier line hides as well is dropped untested
    (:func:`_hidden`). A segment's stops behind its farthest point are listed when that point
    comes up: they cost no less (``|p - q| + C(q)`` never rises toward the far point; where
    ``p`` lies on the segment's line it is constant, and the far point comes first).
    """
    gx, gy = prm.goal_x - x, prm.goal_y - y
    d_goal = math.sqrt(gx * gx + gy * gy)
    if d_goal <= 1e-9:
        return 0.0, 0.0, False
    reach = reach_at(br, x, y)  # the local reach, 1-Lipschitz (fuzzy_gym.fuzzy.reach)
    if d_goal <= reach and in_sight(sight, surf, sc, x, y, prm.goal_x, prm.goal_y,
                                               prm.sight_slack) < 0:
        return gx / d_goal, gy / d_goal, True
    if n_top == 0:
        return 0.0, 0.0, False
    # the nearest surface's cell border, and those of the surfaces almost as near (Gr's gr_width:
    # across a ridge or a decomposition seam the nearest surface flips from point to point)
    # counts start from an int64 zero, not the literal 0: numba compiles a function once per
    # argument type, and a literal is a type of its own
    zero = np.int64(0)
    n, listed = _search(sc, zero, br, x, y, sc.cand_id[sc.top[0]], zero, reach)
    s_top, c = sc.cand_s[sc.top[0]], sc.top[0]
    for _ in range(GUIDE_SURFACES - 1):  # the strongest of them, in the ranking's order
        c = _next_in_rank(sc, n_cand, c)
        if c < 0 or not sc.cand_s[c] >= s_top - prm.gr_width:
            break
        n, listed = _search(sc, n, br, x, y, sc.cand_id[c], listed, reach)
    failed = 0  # sight lines tried and blocked
    while failed < MAX_SIGHT_TESTS:
        pick = zero
        for c in range(1, n):
            if sc.guide_f[c] < sc.guide_f[pick]:
                pick = c
        if n == 0 or not sc.guide_f[pick] < math.inf:
            break
        ux, uy, f_pick = sc.guide_x[pick], sc.guide_y[pick], sc.guide_f[pick]
        sc.guide_f[pick] = math.inf
        n = _more_stops(sc, n, br, x, y, pick, f_pick)
        if _hidden(sc, surf, failed, x, y, ux, uy, prm.sight_slack):
            continue
        blocker = in_sight(sight, surf, sc, x, y, ux, uy, prm.sight_slack)
        if blocker < 0:
            d = math.sqrt((ux - x) ** 2 + (uy - y) ** 2)
            return (ux - x) / d, (uy - y) / d, True
        sc.guide_blocker[failed] = blocker
        failed += 1
    return 0.0, 0.0, False


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def progress_floor(vx: float, vy: float, gx: float, gy: float,
                   floor: float) -> tuple[float, float, float]:
    """Eq. 17's velocity given a component of at least ``floor`` m/s along the guide ``g``; and the
    speed added along ``g`` (0 where the rules already make that progress).

    With ``lack = floor - v . g > 0`` the velocity becomes ``floor g + (1 - lam) v_perp``, where
    ``v_perp`` is its part across ``g`` and ``lam = min(1, lack / (FADE floor))``: the part across
    is faded out as the rules' progress falls from ``floor`` to ``(1 - FADE) floor``, and below
    that the velocity is ``floor g``. (Kept, that part would carry the point sideways until
    the guide's point passes out of sight behind the obstacle it slides along.)
    """
    along = vx * gx + vy * gy
    lack = floor - along
    if lack <= 0.0:
        return vx, vy, 0.0
    keep = 1.0 - min(1.0, lack / (FADE * floor))
    px, py = vx - along * gx, vy - along * gy
    return floor * gx + keep * px, floor * gy + keep * py, lack
