"""The global fuzzy planner: every part of the paper put together.

>>> import fuzzy_gym
>>> planner = fuzzy_gym.FuzzyPlanner.from_scenario(fuzzy_gym.load_scenario("u_trap"))
>>> planner.velocity([3.0, 10.0]).shape
(2,)
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading

import numba
import numpy as np
import shapely

from fuzzy_gym import compile_ahead
from fuzzy_gym.checks import is_integer
from fuzzy_gym.files import shown
from fuzzy_gym.fuzzy import membership
from fuzzy_gym.fuzzy import point as point_kernels
from fuzzy_gym.fuzzy.branch_index import BranchIndex, path_match, piece_ends
from fuzzy_gym.fuzzy.control_law import (
    ACC_DEN,
    ACC_FAMILY,
    ACC_GUIDE_X,
    ACC_GUIDE_Y,
    ACC_LIFT,
    AVOID,
    DRIFT,
    GOAL,
    SHIFT,
    FuzzyParams,
)
from fuzzy_gym.fuzzy.crisp_graph import CrispGraph, build_crisp_graph, first_equal
from fuzzy_gym.fuzzy.field import OUT_COLUMNS, field_batch, field_batch_parallel
from fuzzy_gym.fuzzy.limits import (
    GRID_CELL,
    check_grid_pairs,
    check_planner_size,
    grid_pairs_bound,
    sample_spacing,
)
from fuzzy_gym.fuzzy.reach import node_reach, piece_clearance
from fuzzy_gym.fuzzy.surfaces import CandidateGrid, SurfaceSet
from fuzzy_gym.fuzzy.tables import FieldParams, candidate_lists, field_tables
from fuzzy_gym.scenario import (
    Scenario,
    ScenarioError,
    check_inside_arena,
    check_polygon,
    connected,
    free_space,
    load_scenario,
)

__all__ = ["FuzzyPlanner"]

compile_ahead.install()  # the field's first calls wait for a child compiling them

# m: a point this close to the free space counts as in it (a robot in contact)
REACH_TOLERANCE = 1e-3
REACH_CELLS = 8  # the branch index's cell is at least 1/8 of the reach (memory bound)
# the local reach's grid: cells of at least 1/8 of the map-wide reach (part of the field)
REACH_GRID_CELLS = 8
# a batch of points is evaluated in the order of its cells (FuzzyPlanner._cell_order) from this
# many points on, on surface grids of this many cells or more (1,000 m^2): below, the tables a
# batch reads stay in the processor's caches in any order, or too few points share a cell
ORDER_MIN_POINTS = 1000
ORDER_MIN_CELLS = 4000
# branch polylines simplified within this fraction of the sample spacing (Rule III lookup)
_SIMPLIFY = 0.05
_FLOAT64 = np.dtype(np.float64)  # the dtype of a native float64 array (one instance)
# what a plain obstacle's vertices are made of (_plain_pairs)
_PAIR_TYPES, _TWO = frozenset((list, tuple)), frozenset((2,))
_NUMBER_TYPES = frozenset((int, float))


def _xy(point) -> str:
    """A point ``(x, y)`` for an error message, each coordinate to 6 significant digits."""
    return "(" + ", ".join(f"{float(c):g}" for c in point) + ")"


def _plain_pairs(vertices) -> bool:
    """Whether every one of ``vertices`` (an iterable) is a list or tuple of two Python ints or
    floats (bools and other number types are not): the types counted in C, no Python loop
    over the vertices."""
    vertices = list(vertices)
    return (set(map(type, vertices)) <= _PAIR_TYPES and set(map(len, vertices)) <= _TWO
            and set(map(type, itertools.chain.from_iterable(vertices))) <= _NUMBER_TYPES)


def _plain_vertices(obstacles) -> tuple[np.ndarray, np.ndarray] | None:
    """``(flat, sizes)``: the vertices of all the ``obstacles`` in one float array and how many
    each has, where every one is a float64 array ``(n, 2)`` or a list of ``[x, y]`` pairs of
    Python numbers (:func:`_plain_pairs`), ``n >= 1``; ``None`` otherwise. Lists are converted
    in one call for all of them."""
    sizes, arrays = [], 0
    for v in obstacles:
        if type(v) is np.ndarray and v.dtype == np.float64:
            if v.ndim != 2 or v.shape[1] != 2 or len(v) == 0:
                return None
            arrays += 1
        elif not (type(v) in (list, tuple) and len(v)):
            return None
        sizes.append(len(v))
    if not sizes:
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    if arrays == 0:  # only lists: all their vertices at once, their numbers in one flat list
        pairs = list(itertools.chain.from_iterable(obstacles))
        if not (set(map(type, pairs)) <= _PAIR_TYPES and set(map(len, pairs)) <= _TWO):
            return None
        numbers = list(itertools.chain.from_iterable(pairs))
        if not set(map(type, numbers)) <= _NUMBER_TYPES:
            return None
    elif not all(type(v) is np.ndarray or _plain_pairs(v) for v in obstacles):
        return None
    try:
        if arrays == 0:
            flat = np.array(numbers, dtype=float).reshape(-1, 2)
        else:
            flat = np.concatenate([np.array(v, dtype=float) for v in obstacles])
    except (ValueError, TypeError, OverflowError):
        return None
    return flat, np.array(sizes)


def _plain_obstacles(obstacles) -> tuple[list[np.ndarray], np.ndarray | None, tuple] | None:
    """What :func:`check_polygon` makes of each obstacle, as float arrays, their shapely
    polygons and ``(flat, sizes)``, all the arrays' vertices in one and how many each has,
    where every one is a float64 array or a list of ``[x, y]`` pairs of Python numbers and
    passes every check (the shapely tests in one call for all); ``None`` otherwise."""
    flat = _plain_vertices(obstacles)
    if flat is None:
        return None
    flat, sizes = flat
    if not len(sizes):
        return [], None, (flat, sizes)
    # the vertices of all of them in one array: each obstacle's consecutive duplicates dropped,
    # then a repeated closing vertex
    if not np.isfinite(flat).all():
        return None
    starts = np.cumsum(sizes) - sizes
    keep = np.ones(len(flat), dtype=bool)
    keep[1:] = np.any(flat[1:] != flat[:-1], axis=1)
    keep[starts] = True
    kept = np.add.reduceat(keep, starts)
    closing = (kept > 1) & np.all(flat[starts] == flat[starts + sizes - 1], axis=1)
    keep[np.flatnonzero(keep)[np.cumsum(kept)[closing] - 1]] = False  # each one's last kept
    kept = kept - closing
    if np.any(kept < 3):
        return None
    flat = flat[keep]
    ends = np.cumsum(kept).tolist()
    arrays = [flat[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True)]
    polys = shapely.polygons(shapely.linearrings(flat, indices=np.repeat(
        np.arange(len(arrays)), kept)))
    # fewer than 3 distinct vertices make a zero area
    if not (np.all(shapely.area(shapely.convex_hull(polys)) > 1e-12)
            and np.all(shapely.is_valid(polys))):
        return None
    return arrays, polys, (flat, kept)


def _checked_obstacles(obstacles) -> tuple[list[np.ndarray], np.ndarray | None, tuple]:
    """:func:`check_polygon` of each obstacle (``obstacles[i]``) as float arrays: in one pass
    over all of them (:func:`_plain_obstacles`, which gives their shapely polygons too) where
    that can tell, else one at a time, so that the first bad one is named with its reason
    (polygons ``None``); and ``(flat, sizes)``: the arrays' vertices in one, and how many
    each has."""
    obstacles = list(obstacles)
    plain = _plain_obstacles(obstacles)
    if plain is not None:
        return plain
    arrays = [np.asarray(check_polygon(v, f"obstacles[{i}]"), dtype=float)
              for i, v in enumerate(obstacles)]
    sizes = np.array([len(v) for v in arrays], dtype=np.int64)
    return arrays, None, (np.concatenate(arrays) if arrays else np.zeros((0, 2)), sizes)


def _same_vertices(checked: list[np.ndarray], given: list, parts: list) -> bool:
    """Whether the ``checked`` obstacles are the ``given`` vertices, each unchanged, and every
    one's convex ``parts`` are known: then they are the parts of the checked ones too."""
    if len(parts) != len(given) or len(checked) != len(given) or any(p is None for p in parts):
        return False
    if not given:
        return True
    if any(type(v) is not np.ndarray or c.shape != v.shape
           for c, v in zip(checked, given, strict=True)):
        return False
    return bool(np.array_equal(np.concatenate(checked), np.concatenate(given)))


def _downstream_ends(crisp: CrispGraph) -> tuple[np.ndarray, np.ndarray]:
    """``(B, m, 2)``: the points where each branch's directed pieces end without a piece of the
    same branch going on, ``inf``-padded; and ``(B,)`` the branch the way to the goal takes from
    there (-1: the goal, or none). In practice ``m`` is 1: the two halves of a piece split at
    its middle flow apart, so their (left, right) sides swap and they belong to two branches."""
    P, pb = crisp.pieces, crisp.piece_branch
    n_b = len(crisp.left)
    if len(P) == 0:
        return np.full((n_b, 1, 2), np.inf), np.full(n_b, -1)
    # a piece end is terminal when no piece of its branch starts there
    # piece ends numbered by their point (rounded to 1e-7 m): only equal numbers matter here
    node = crisp.rounded_ends()[1]
    n_node = int(node.max()) + 1
    start_key = pb * n_node + node[: len(P)]
    end_key = pb * n_node + node[len(P):]
    # np.isin(end_key, start_key): an end whose first equal key is a start's (keys < 2**53)
    keys = np.zeros((2 * len(P), 2))
    keys[: len(P), 0], keys[len(P):, 0] = start_key, end_key
    key_id = first_equal(keys)
    term = np.flatnonzero(key_id[len(P):] >= len(P))
    term = term[np.argsort(pb[term], kind="stable")]
    counts = np.bincount(pb[term], minlength=n_b)
    ends = np.full((n_b, max(int(counts.max(initial=0)), 1), 2), np.inf)
    slot = np.arange(len(term)) - np.repeat(np.cumsum(counts) - counts, counts)
    ends[pb[term], slot] = P[term, 2:]
    # the next branch: that of a piece of another branch starting where this one ends (the
    # first terminal end of a branch that flows to both ends)
    first = term[slot == 0]
    nxt = np.full(n_b, -1)
    starts_at = np.full(n_node, -1)
    other = np.arange(len(P))[::-1]  # the lowest piece index wins
    starts_at[node[: len(P)][other]] = other
    cont = starts_at[node[len(P):][first]]
    has = cont >= 0
    nxt[pb[first[has]]] = pb[cont[has]]
    nxt[nxt == np.arange(n_b)] = -1
    return ends, nxt


def _known_clearance(before: CrispGraph | None, crisp: CrispGraph, same_piece: np.ndarray | None,
                     grown: tuple[int, int] | None,
                     clearance: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """``(pieces, clearance)``: the pieces of ``crisp`` on a branch path that came back unchanged
    from the graph ``before`` (``same_piece``: :func:`~fuzzy_gym.fuzzy.branch_index.path_match`'s)
    between the same two surfaces (``grown = (first, count)``: the added parts, before which the
    walls move up), with their ``clearance`` there: the same ends and surfaces, the same
    distances."""
    if before is None or same_piece is None or grown is None or clearance is None or len(
            clearance) != len(before.pieces):
        return None
    first, count = grown
    idx = np.flatnonzero(same_piece >= 0)
    old = same_piece[idx]
    old_left, old_right = before.piece_left[old], before.piece_right[old]
    ok = ((crisp.piece_left[idx] == np.where(old_left >= first, old_left + count, old_left))
          & (crisp.piece_right[idx] == np.where(old_right >= first, old_right + count,
                                                old_right)))
    return idx[ok], clearance[old[ok]]


class FuzzyPlanner:
    """Reference velocity field of eq. 17 over a map of polygon obstacles.

    Surfaces are the convex parts of the obstacles inflated by the robot
    radius, plus the arena walls. The rules are: one Rule I per surface
    (eq. 13), Rule II for the goal (eq. 14), one Rule III per directed branch
    of the crisp graph (eq. 15) and one Rule IV per surface bordering the
    goal's region (eq. 16), combined by centre of gravity (eq. 17).

    Parameters are those of :class:`FuzzyParams`, passed as keywords. With ``start`` (a point),
    a goal that cannot be reached from it (the obstacles enclose one of them) is refused.
    """

    def __init__(self, obstacles, arena, goal, robot_radius: float,
                 params: FuzzyParams | None = None, start=None):
        self._build(obstacles, arena, goal, robot_radius, params, start)

    @classmethod
    def _with_parts(cls, parts: list, obstacles, arena, goal, robot_radius: float,
                    params: FuzzyParams | None = None) -> FuzzyPlanner:
        """The planner of ``FuzzyPlanner(obstacles, arena, goal, robot_radius, params)``, given
        ``parts``: per obstacle, its convex parts as :func:`~fuzzy_gym.geometry.convex_parts`
        gives them for its vertices (those the env holds; ``None`` for one not known). They
        are used where the checked obstacles are the vertices given, unchanged (else the
        obstacles are decomposed here): the same planner, one decomposition fewer."""
        planner = cls.__new__(cls)
        planner._build(obstacles, arena, goal, robot_radius, params, None, parts)
        return planner

    def _build(self, obstacles, arena, goal, robot_radius: float, params: FuzzyParams | None,
               start, parts: list | None = None) -> None:
        """:meth:`__init__`, with the obstacles' convex ``parts`` where known
        (:meth:`_with_parts`)."""
        if params is not None and not isinstance(params, FuzzyParams):
            raise TypeError(f"params: expected a FuzzyParams (or use "
                            f"from_scenario(..., **params)), got {shown(params)}")
        self.params = params or FuzzyParams()
        try:
            self.arena = tuple(float(x) for x in arena)
        except (TypeError, ValueError, OverflowError):
            self.arena = ()
        if len(self.arena) != 4 or not np.all(np.isfinite(self.arena)) or not (
                self.arena[0] < self.arena[2] and self.arena[1] < self.arena[3]):
            raise ValueError(f"arena: expected finite [xmin, ymin, xmax, ymax] with xmin < xmax, "
                             f"ymin < ymax, got {shown(arena)}")
        try:
            self.goal = np.asarray(goal, dtype=float).reshape(2)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"goal: must be a finite point [x, y] in the arena, "
                             f"got {shown(goal)}") from None
        if not (np.all(np.isfinite(self.goal)) and self.arena[0] <= self.goal[0] <= self.arena[2]
                and self.arena[1] <= self.goal[1] <= self.arena[3]):
            raise ValueError(f"goal: must be a finite point in the arena, got {_xy(self.goal)}")
        try:
            self.robot_radius = float(robot_radius)
        except (TypeError, ValueError, OverflowError):
            self.robot_radius = math.nan
        if not (np.isfinite(self.robot_radius) and self.robot_radius > 0):
            raise ValueError(f"robot_radius: must be a positive number, "
                             f"got {shown(robot_radius)}")
        try:
            obstacles = list(obstacles)
        except TypeError:
            raise ValueError(f"obstacles: expected a list of polygons, got "
                             f"{shown(obstacles)}") from None
        self.obstacles, polys, (flat, sizes) = _checked_obstacles(obstacles)
        if parts is not None and not _same_vertices(self.obstacles, obstacles, parts):
            parts = None
        if self.obstacles:  # the distances in one shapely call; the first too near is named
            if polys is None:
                polys = shapely.polygons(shapely.linearrings(
                    flat, indices=np.repeat(np.arange(len(self.obstacles)), sizes)))
            # an obstacle whose vertices all lie strictly within the walls lies inside the
            # arena: only the others are asked (check_inside_arena names the first outside)
            starts = np.cumsum(sizes) - sizes
            lo, hi = np.minimum.reduceat(flat, starts), np.maximum.reduceat(flat, starts)
            edge = np.flatnonzero(np.any(lo <= self.arena[:2], axis=1)
                                  | np.any(hi >= self.arena[2:], axis=1))
            if len(edge):
                check_inside_arena(polys[edge], self.arena, [f"obstacles[{i}]" for i in edge])
            near = np.flatnonzero(shapely.distance(polys, shapely.Point(
                *self.goal)) < self.robot_radius)
            if len(near):
                self._check_clear_of_goal(self.obstacles[near[0]], f"obstacles[{near[0]}]")
        wall = min(self.goal[0] - self.arena[0], self.arena[2] - self.goal[0],
                   self.goal[1] - self.arena[1], self.arena[3] - self.goal[1])
        if wall < self.robot_radius:  # as the scenario loader: the disc cannot centre there
            raise ScenarioError("goal", f"within the robot radius ({self.robot_radius:g}) of the "
                                        f"arena wall ({wall:.3g} m)")
        self.spacing = sample_spacing(self.robot_radius, self.params.spacing)
        # the obstacles' share of the samples' bound, for the next added obstacle's check
        self._samples_share = (len(self.obstacles),
                               check_planner_size(self.arena, self.obstacles, self.spacing,
                                                  flat=(flat, sizes)))
        if start is not None:
            self._check_reachable(self.obstacles, start, "start")
        self._f = (membership.triangular if self.params.reference == "triangular"
                   else membership.exponential)
        compile_ahead.start()  # an empty numba cache: the field compiles beside the build
        self.surfaces = SurfaceSet.build(self.obstacles, self.arena, self.robot_radius, parts)
        # (sigma, sigma_goal, edge_width): set by the build
        self._widths: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._rebuild_graph()

    # --- construction -----------------------------------------------------------------------
    @classmethod
    def from_scenario(cls, scenario, **params) -> FuzzyPlanner:
        """A planner for a :class:`Scenario` (or anything :func:`load_scenario` takes)."""
        s: Scenario = load_scenario(scenario)
        return cls(s.obstacles, s.arena, s.goal, s.robot_radius, FuzzyParams(**params))

    def _rebuild_graph(self, added=None, grown: tuple[int, int] | None = None) -> None:
        """The graph, the indexes and the tables of the map; ``added``: the obstacle just added
        (its parts ``grown = (first, count)`` among the surfaces), whose build keeps what does
        not depend on it."""
        p = self.params
        before = getattr(self, "crisp", None) if added is not None else None
        self.crisp: CrispGraph = build_crisp_graph(
            self.surfaces, self.obstacles, self.arena, self.goal, self.spacing,
            clearance_weight=p.clearance_weight, clearance_scale=p.clearance_scale,
            previous=getattr(self, "crisp", None) if added is not None else None, added=added,
        )
        # the "auto" widths follow the map's largest clearance, after an added obstacle too: the
        # field is then the one a planner built on the map of now gives (a map the robot
        # discovers starts from an empty arena, whose clearance is half its width)
        clear = max(self.crisp.max_clearance, 2 * self.spacing)
        self._widths = (
            float(p.sigma),
            1.05 * clear if p.sigma_goal == "auto" else float(p.sigma_goal),
            2.1 * clear if p.edge_width == "auto" else float(p.edge_width),
        )
        sigma = self._widths[0]
        self.sigma_goal = self._widths[1]
        cell = GRID_CELL
        # Rule I acts within sigma; the nearest surface of a free point is at most the largest
        # clearance away (the rivals ranked below it matter only as far as Gr reaches; Rule IV's
        # "goal above all others" sees every surface listed, so the reach is one for all)
        reach = max(sigma, 1.1 * self.crisp.max_clearance + p.gr_width) + self.robot_radius + 1e-6
        check_grid_pairs(self._grid_pairs_bound(reach, cell, grown), reach,
                         "obstacles" if added is None else "obstacle")
        self._surface_grid = CandidateGrid.for_surfaces(
            self.surfaces, self.arena, reach=reach, cell=cell,
            previous=getattr(self, "_surface_grid", None) if grown else None, added=grown)
        # the crisp edge a point faces lies at most the largest clearance away along its normal
        # (the map-wide reach); locally, at most the clearance of the ridge discs that cover the
        # point: Rule III and the guide read the local reach, 1-Lipschitz (fuzzy_gym.fuzzy.reach)
        self._branch_reach = 1.1 * self.crisp.max_clearance + p.gr_width + 2 * self.spacing
        # the pieces' ends numbered and rounded: for the ends, the clearances and the index
        ends = piece_ends(self.crisp)
        self._branch_ends, self._next_branch = _downstream_ends(self.crisp)
        # cells grow with the map-wide reach: a segment is listed in about (2 reach / cell)^2
        # cells, so a fixed cell made the index grow with the square of the largest clearance
        # (open arenas); a cell lists every segment within its reach (the largest at its
        # corners) of any of its points, so a larger one only adds segments that the field skips
        # as out of reach (the same field)
        reach_cell = max(2 * cell, self._branch_reach / REACH_GRID_CELLS)
        # the branches' paths, and where an obstacle was added, those that came back unchanged
        match = path_match(self.crisp, ends[0], self._branches if added is not None else None,
                           _SIMPLIFY * self.spacing)
        clearance = piece_clearance(self.surfaces, self.crisp, ends[0],
                                    _known_clearance(before, self.crisp, match[2], grown,
                                                     getattr(self, "_clearance", None)))
        self._clearance = clearance
        node = node_reach(self.crisp, clearance, self.arena[:2],
                          reach_cell, BranchIndex.shape_for(self.arena, reach_cell), p.gr_width,
                          self.spacing, cap=self._branch_reach)
        self._branches = BranchIndex(self.crisp, len(self.surfaces), self.arena,
                                     reach=self._branch_reach,
                                     cell=max(2 * cell, self._branch_reach / REACH_CELLS),
                                     tolerance=_SIMPLIFY * self.spacing, node_reach=node,
                                     reach_cell=reach_cell,
                                     previous=self._branches if added is not None else None,
                                     ends=ends, match=match)
        # after an added obstacle, the candidate lists of the cells it is not listed in are
        # the ones before (tables.candidate_lists)
        self._tables, self._point = self._pack_tables(
            getattr(self, "_lists", None) if grown else None)

    def _grid_pairs_bound(self, reach: float, cell: float, grown: tuple[int, int] | None) -> int:
        """:func:`grid_pairs_bound` of the surfaces (kept as ``_grid_pairs``, with the reach):
        after parts ``grown = (first, count)`` came in at the same reach, the bound before plus
        theirs (each surface's pairs are those of its own box: an integer sum, the same)."""
        known = getattr(self, "_grid_pairs", None) if grown else None
        if known is not None and known[0] == reach:
            part = slice(grown[0], grown[0] + grown[1])
            n = known[1] + grid_pairs_bound(self.surfaces.seg_a[part], self.surfaces.seg_b[part],
                                            self.arena, reach, cell)
        else:
            n = grid_pairs_bound(self.surfaces.seg_a, self.surfaces.seg_b, self.arena, reach,
                                 cell)
        self._grid_pairs = (reach, n)
        return n

    def __getstate__(self) -> dict:
        # the compiled tables are numba references: rebuilt from what they were packed from
        return {k: v for k, v in self.__dict__.items()
                if k not in ("_tables", "_point", "_lists")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._tables, self._point = self._pack_tables()

    def _pack_tables(self, previous: tuple | None = None) -> tuple:
        """The construction products as the compiled field's tables
        (:mod:`fuzzy_gym.fuzzy.tables`) and the one-point kernels'
        (:mod:`fuzzy_gym.fuzzy.point`); ``previous``: the candidate lists of the grid the
        surface grid was extended from (kept as ``_lists``)."""
        params = self._field_params()
        self._lists = candidate_lists(self.surfaces, self._surface_grid, params, previous)
        tables = field_tables(self.surfaces, self._surface_grid, self._branches, self.crisp,
                              self._branch_ends, self._next_branch, params, self._lists)
        return tables, point_kernels.point_tables(tables, self._surface_grid)

    @property
    def point_tables(self) -> point_kernels.PointTables:
        """The tables of the compiled one-point kernels (:mod:`fuzzy_gym.fuzzy.point`), for
        compiled callers that evaluate the field at one point: they check nothing, so the
        point must be finite and in the arena (:meth:`velocity` checks it)."""
        return self._point

    def _field_params(self) -> FieldParams:
        p, (sigma, sigma_goal, width) = self.params, self._widths
        return FieldParams(
            sigma=sigma, sigma_goal=sigma_goal, eq_width=p.eq_width / sigma,
            eq_tail_width=width / sigma,
            eq_tail=float(p.eq_tail), gr_width=p.gr_width / sigma, gr_width_m=float(p.gr_width),
            spacing=float(self.spacing), radius=self.robot_radius,
            branch_reach=float(self._branch_reach),
            simplify=_SIMPLIFY * self.spacing, v_rep=float(p.rep), v_att=float(p.v_att),
            v_drift=float(p.drift),
            slow_radius=float(p.slow_radius), goal_x=float(self.goal[0]),
            goal_y=float(self.goal[1]),
            product_tnorm=p.tnorm == "product", exponential_reference=p.reference == "exponential",
            gate_goal_region=bool(p.gate_goal_region), guide_floor=float(p.guide_floor * p.v_att),
            sight_slack=min(0.05 * float(self.spacing), 0.5 * self.robot_radius),
        )

    @property
    def sigma(self) -> float:
        """Obstacle width of eq. 1 (m)."""
        return self._widths[0]

    @property
    def edge_width(self) -> float:
        """Reach of the tail of Eq (Fig. 7), in metres of surface-distance difference."""
        return self._widths[2]

    def add_obstacle(self, vertices, robot=None) -> None:
        """Add an obstacle at any time: its Rule I surfaces, the graph and the edge directions.

        With ``robot`` (the robot's position), an obstacle that closes every way from there to
        the goal is refused (``ScenarioError``), as is one within the robot radius of the goal.

        The obstacle's convex parts are appended to the surfaces (the others
        are kept, not decomposed again). The Voronoi diagram behind the crisp
        graph is recomputed only near the new obstacle (the rest of it cannot
        change; see ``crisp_graph._LocalUpdate``), then the ridges are filtered, the
        graph re-weighted and every edge re-directed by a new Dijkstra from the
        goal: a new obstacle can change the best route anywhere. The surface
        grid, the branch index's cell lists and the field's candidate lists are
        made again only where the obstacle can change them. The result is
        the crisp graph, and the field, of a planner built with the obstacle (the
        "auto" goal and edge widths follow the new largest clearance), to float noise: a
        ridge end is a circumcentre computed from the corner its triangle starts at, which
        the local diagram can start at another corner than the whole one (1e-14 m).
        """
        self._add_obstacle(vertices, robot)

    def _add_obstacle(self, vertices, robot=None, parts: list | None = None) -> None:
        """:meth:`add_obstacle`, with the obstacle's convex ``parts`` where known (those of
        :func:`~fuzzy_gym.geometry.convex_parts` for ``vertices``): used where the checked
        obstacle is ``vertices`` unchanged (the same planner, one decomposition fewer)."""
        verts = np.asarray(check_polygon(vertices, "obstacle"), dtype=float)
        if parts is not None and not _same_vertices([verts], [vertices], [parts]):
            parts = None
        poly = shapely.Polygon(verts)
        check_inside_arena(np.array([poly]), self.arena, ["obstacle"])
        self._check_clear_of_goal(poly, "obstacle")
        share = check_planner_size(self.arena, [*self.obstacles, verts], self.spacing, added=1,
                                   known=getattr(self, "_samples_share", None))
        if robot is not None:
            self._check_reachable([*self.obstacles, verts], robot, "obstacle", "robot")
        before = dict(self.__dict__, obstacles=list(self.obstacles))
        try:
            self._samples_share = (len(self.obstacles) + 1, share)
            self.obstacles.append(verts)
            first = int(np.sum(self.surfaces.is_polygon))  # the new parts go before the walls
            self.surfaces = self.surfaces.extend(verts, owner=len(self.obstacles) - 1,
                                                 parts=parts)
            self._rebuild_graph(added=verts,
                                grown=(first, len(self.surfaces) - len(before["surfaces"])))
        # a refusal (or an interrupt) while rebuilding leaves the planner as it was
        except BaseException:
            self.__dict__.clear()
            self.__dict__.update(before)
            raise

    def reachable(self, points) -> np.ndarray:
        """``(n,)`` bool: whether the robot's disc can go from each of ``(n, 2)`` points to the goal
        (one component of the free space: the arena shrunk and the obstacles grown by the radius;
        a point within ``REACH_TOLERANCE`` of it counts, as a robot touching an obstacle)."""
        free = free_space(self.arena, self.obstacles, self.robot_radius)
        goal_part = [g for g in getattr(free, "geoms", [free])
                     if g.distance(shapely.Point(*self.goal)) <= 1e-9]
        pts = shapely.points(self._points(points))
        if not goal_part:
            return np.zeros(len(pts), bool)
        return shapely.distance(goal_part[0], pts) <= REACH_TOLERANCE

    def _check_reachable(self, obstacles: list, point, field: str,
                         point_field: str | None = None) -> None:
        """``ScenarioError`` on ``field`` when ``point`` (argument ``point_field``, default
        ``field``) and the goal lie in different components of the free space of ``obstacles``."""
        xy = np.asarray(point, dtype=float).reshape(-1)
        if not (len(xy) in (2, 3) and np.all(np.isfinite(xy))):
            raise ValueError(f"{point_field or field}: expected a finite point (x, y), "
                             f"got {shown(point)}")
        xy = xy[:2]
        if not connected(free_space(self.arena, obstacles, self.robot_radius), xy, self.goal,
                         tol=REACH_TOLERANCE):
            if field == "obstacle":
                raise ScenarioError(field, f"closes every way from the robot at "
                                           f"({xy[0]:g}, {xy[1]:g}) to the goal")
            raise ScenarioError(field, f"cannot reach the goal from ({xy[0]:g}, {xy[1]:g}): they "
                                       f"lie in different components of the free space (the "
                                       f"obstacles enclose one of them)")

    def _check_clear_of_goal(self, obstacle, field: str) -> None:
        """An obstacle (its vertices, or its shapely polygon) within the robot radius of the goal
        makes it unreachable: the field would hold the robot short of it (``ScenarioError``
        naming the obstacle)."""
        poly = obstacle if isinstance(obstacle, shapely.Polygon) else shapely.Polygon(obstacle)
        d = poly.distance(shapely.Point(*self.goal))
        if d < self.robot_radius:
            where = "covers the goal" if d == 0 else f"is {d:.3g} m from the goal"
            raise ScenarioError(field,
                                f"{where}, closer than the robot radius ({self.robot_radius:g})")

    # --- the field --------------------------------------------------------------------------
    def _points(self, p) -> np.ndarray:
        """``p`` as ``(n, 2)`` points in the arena (one point ``(2,)`` gives ``(1, 2)``; ``[]`` and
        ``(0, 2)`` give no points); any other shape, a non-finite coordinate or a point outside
        the arena (the field is defined on the arena: its walls are obstacles too) is a
        ``ValueError`` naming ``p``."""
        try:
            pts = np.asarray(p, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"p: expected one point (2,) or points (n, 2) of numbers, "
                             f"got {shown(p)}") from None
        if pts.shape in ((0,), (0, 2)):  # no points: [] or (0, 2)
            return np.zeros((0, 2))
        if not (pts.shape == (2,) or (pts.ndim == 2 and pts.shape[1] == 2)):
            raise ValueError(f"p: expected one point (2,) or points (n, 2), got shape {pts.shape}")
        pts = pts.reshape(-1, 2)
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            raise ValueError(f"p: point {_xy(pts[np.argmax(bad)])} is not finite")
        xmin, ymin, xmax, ymax = self.arena
        out = (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
        if out.any():
            raise ValueError(f"p: point {_xy(pts[np.argmax(out)])} is outside the arena "
                             f"[{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]")
        return pts

    def _field(self, pts: np.ndarray, threads: int) -> np.ndarray:
        """``(n, 10)``: the compiled field (:mod:`fuzzy_gym.fuzzy.field`) at checked points."""
        if not is_integer(threads) or threads < 1:
            raise ValueError(f"threads: must be an integer >= 1, got {shown(threads)}")
        order = self._cell_order(pts)
        if order is not None:  # the field in that order, each row back in the caller's place
            pts = pts[order]
        out = np.empty((len(pts), len(OUT_COLUMNS)))
        if threads == 1 or len(pts) < 2:
            field_batch(self._tables, pts, out)
        else:
            n = min(int(threads), numba.config.NUMBA_NUM_THREADS)
            if numba.config.THREADING_LAYER == "default":  # unless the user chose one:
                numba.config.THREADING_LAYER = "forksafe"  # tbb or workqueue, not GNU OpenMP
            numba.set_num_threads(n)  # the thread pool starts only here, when asked for
            if (numba.threading_layer() == "workqueue"  # one caller at a time: the main thread
                    and threading.current_thread() is not threading.main_thread()):
                field_batch(self._tables, pts, out)  # the same numbers, serially
            else:
                field_batch_parallel(self._tables, pts, out, min(len(pts), 4 * n))
        if order is not None:
            back = np.empty_like(out)
            back[order] = out
            return back
        return out

    def _cell_order(self, pts: np.ndarray) -> np.ndarray | None:
        """The order in which to evaluate a large batch of ``pts`` scattered over a large map:
        by the cell of the surface grid, column by column, so that points that read the same
        tables come one after the other (a point's field does not depend on the others: the
        same numbers in any order). ``None`` where it would not pay: a batch under
        :data:`ORDER_MIN_POINTS` (too few points to share a cell: the sort costs more than
        it saves), or a grid small enough for the caches (:data:`ORDER_MIN_CELLS`)."""
        grid = self._surface_grid
        nx, ny = grid.shape
        if len(pts) < ORDER_MIN_POINTS or nx * ny < ORDER_MIN_CELLS:
            return None
        ij = np.floor((pts - grid.origin) / grid.cell)
        np.clip(ij, 0, (nx - 1, ny - 1), out=ij)
        return np.argsort(ij[:, 0] * ny + ij[:, 1], kind="stable")

    def velocity(self, p, threads: int = 1) -> np.ndarray:
        """Reference velocity of eq. 17 at one point ``(2,)`` or many ``(n, 2)`` (m/s), same shape.

        Points must lie in the arena (``ValueError`` otherwise, as for a wrong shape or a
        non-finite coordinate). ``threads > 1`` splits a batch over that many threads
        (at most numba's ``NUMBA_NUM_THREADS``); the default runs in the calling thread. One
        point given as a float64 array, checked, goes to the one-point kernel
        (:meth:`field_at`), which builds no batch: the same numbers.
        """
        xy = self._single_point(p)
        if xy is not None and type(threads) is int and threads == 1:
            out = np.empty(len(OUT_COLUMNS))
            point_kernels.field_at(self._point, xy[0], xy[1], out)
            return out[:2]
        pts = self._points(p)
        if len(pts) == 0:
            return np.zeros((0, 2))
        v = self._field(pts, threads)[:, :2]
        return v[0] if np.ndim(p) == 1 else v

    def _single_point(self, p) -> tuple[float, float] | None:
        """``p`` as ``(x, y)`` where it is one float64 point ``(2,)`` in the arena (what
        :meth:`_points` accepts unchanged); ``None`` for anything else, which :meth:`_points`
        then checks."""
        if type(p) is not np.ndarray or p.shape != (2,) or p.dtype is not _FLOAT64:
            return None
        x, y = p.tolist()
        xmin, ymin, xmax, ymax = self.arena
        # False for NaN; the arena is finite, so for +-inf too
        return (x, y) if xmin <= x <= xmax and ymin <= y <= ymax else None

    def field_at(self, x: float, y: float, out: np.ndarray) -> np.ndarray:
        """The field at one point ``(x, y)`` (floats) into ``out`` ``(10,)`` float64, the
        columns of ``fuzzy_gym.fuzzy.field.OUT_COLUMNS`` (velocity first), and ``out``.

        Unchecked: the point must be finite and in the arena, ``out`` a writable float64 array
        of 10 (:meth:`velocity` is the checked form). The numbers are those of a batch."""
        point_kernels.field_at(self._point, x, y, out)
        return out

    def total_weight(self, p, threads: int = 1) -> np.ndarray:
        """The denominator of eq. 17 (sum of all rule weights) at ``(n, 2)`` points."""
        return self._field(self._points(p), threads)[:, ACC_DEN].copy()

    def rule_weights(self, p, threads: int = 1) -> dict[str, np.ndarray]:
        """Per-point summed weight of each rule family (``avoid``, ``drift``, ``goal``,
        ``shift``)."""
        out = self._field(self._points(p), threads)
        return {name: out[:, ACC_FAMILY + family].copy()
                for name, family in (("avoid", AVOID), ("goal", GOAL), ("drift", DRIFT),
                                     ("shift", SHIFT))}

    def guide(self, p, threads: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The cost-to-go guide at ``(n, 2)`` points (:mod:`fuzzy_gym.fuzzy.guide`): its unit
        direction ``(n, 2)`` (zero where no node of the crisp graph is in sight, or with
        ``guide_floor=0``) and the speed ``(n,)`` the floor added along it (0 where the rules
        alone make ``guide_floor * v_att`` of progress), before the slow-down near the goal."""
        out = self._field(self._points(p), threads)
        return out[:, [ACC_GUIDE_X, ACC_GUIDE_Y]], out[:, ACC_LIFT].copy()

    def nearest_surfaces(self, p, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest surfaces at one point ``(2,)``: ``r (k,)``, the distance to each (m,
        eq. 2: negative inside the inflation) and ``alpha (k, 2)``, its outward normal (fewer
        rows where fewer surfaces are listed there). The contact band of the field acts on
        these two, within ``0.25 * sigma``."""
        xy = self._single_point(p)
        if xy is not None and type(k) is int and k >= 0:
            r, alpha = np.empty(k), np.empty((k, 2))
            n = self.nearest_at(xy[0], xy[1], r, alpha)
            return r[:n], alpha[:n]
        pts = self._points(p)
        if len(pts) != 1:
            raise ValueError(f"p: expected one point (2,), got {len(pts)}")
        idx = self._surface_grid.candidates(pts)[0]
        idx = idx[idx >= 0]
        r, alpha = self.surfaces.evaluate(np.repeat(pts, len(idx), axis=0), idx)
        order = np.argsort(r, kind="stable")[:k]
        return r[order], alpha[order]

    def nearest_at(self, x: float, y: float, r: np.ndarray, alpha: np.ndarray) -> int:
        """:meth:`nearest_surfaces` at one point ``(x, y)`` (floats) for ``k = len(r)``,
        written into ``r (k,)`` and ``alpha (k, 2)`` (float64); returns how many rows were
        written. Unchecked: the point must be finite and in the arena."""
        return point_kernels.nearest_at(self._point, x, y, r, alpha)

    def obstacle_membership(self, p) -> np.ndarray:
        """Fuzzy obstacle memberships (eqs. 1-2) ``(n, K)`` of every surface at ``(n, 2)``
        points."""
        pts = self._points(p)
        K = len(self.surfaces)
        idx = np.tile(np.arange(K), len(pts))
        r, _ = self.surfaces.evaluate(np.repeat(pts, K, axis=0), idx)
        return membership.obstacle_membership(r, self.sigma, self._f).reshape(len(pts), K)

    def goal_membership(self, p) -> np.ndarray:
        """Fuzzy goal membership, eq. 8."""
        d = np.linalg.norm(self._points(p) - self.goal, axis=1)
        return membership.goal_membership(d, self.sigma_goal)

    def replace(self, **params) -> FuzzyPlanner:
        """A planner over the same map with some parameters changed."""
        return FuzzyPlanner(self.obstacles, self.arena, self.goal, self.robot_radius,
                            dataclasses.replace(self.params, **params))
