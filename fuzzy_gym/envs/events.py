"""Scenario events: obstacles that appear during an episode, and the check each one needs.

An event fires when its trigger is met (``at_step``: the step count reached it;
``when_near``: the robot's centre within that distance of its polygon). It waits while its
polygon would come within the robot radius of the robot, and is refused (skipped for the rest
of the episode, which goes on: it ends truncated only at its time limit) when it would close
every way from the robot to the goal.

Firing costs what the event itself holds: the candidates of a step are the events whose
step came, those waiting, and the ``when_near`` events whose bounding box the robot is near
(one vectorised test); an event whose grown polygon touches nothing (:class:`FreeSpace`)
needs no geometry over the map, and the others subtract it from the free space kept so far
instead of rebuilding it from every obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.ops import unary_union

from fuzzy_gym.scenario import Scenario, connected, free_space

__all__ = ["EventTable", "ScenarioEvents", "FreeSpace"]

#: how near (m) the robot's centre may be to the free space and count as in it: a robot
#: touching an obstacle sits a collision slop inside that obstacle's grown polygon
_ON_FREE = 1e-3
#: slack (m) of the conservative tests (box distances, separations), far above rounding
_SLACK = 1e-9


class EventTable:
    """What the events of one scenario are, computed once per scenario: their polygons,
    grown polygons and boxes, and the triggers sorted for lookup."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        events = scenario.events
        self.polygons = [Polygon(e.add) for e in events]
        self.vertices = [np.asarray(e.add, dtype=float) for e in events]
        # the ones whose step is set, by step then index
        self.by_step = sorted((e.at_step, i) for i, e in enumerate(events) if e.at_step is not None)
        self.near = np.array([i for i, e in enumerate(events) if e.at_step is None], dtype=np.int64)
        self.near_bounds = np.array([self.polygons[i].bounds for i in self.near],
                                    dtype=float).reshape(-1, 4)
        self.near_distance = np.array([events[i].when_near for i in self.near], dtype=float)
        self._obstacles: tuple[list[Polygon], np.ndarray] | None = None
        self._free: shapely.Geometry | None = None

    def obstacles(self) -> tuple[list[Polygon], np.ndarray]:
        """The scenario's obstacles as polygons and their ``(n, 4)`` boxes (computed once,
        when first needed)."""
        if self._obstacles is None:
            polygons = [Polygon(np.asarray(v, dtype=float)) for v in self.scenario.obstacles]
            self._obstacles = (polygons, np.array([p.bounds for p in polygons],
                                                  dtype=float).reshape(-1, 4))
        return self._obstacles

    def free(self) -> shapely.Geometry:
        """The free space of the scenario's own obstacles (computed once, when first needed)."""
        if self._free is None:
            s = self.scenario
            self._free = free_space(s.arena, s.obstacles, s.robot_radius)
        return self._free


class ScenarioEvents:
    """The events of one episode: pending, waiting, fired on the last step, refused.

    ``refused``: the indices of the events refused so far (each skipped for the rest of the
    episode), ``refusal`` the reason of the last one (None before any).

    ``insert(vertices)`` puts an accepted event's polygon into the world (physics, lidar,
    obstacles); ``free`` answers whether it leaves a way to the goal.
    """

    def __init__(self, table: EventTable, free: FreeSpace):
        self.table, self.free = table, free
        self.pending = set(range(len(table.polygons)))  # not fired yet
        self.fired: tuple[int, ...] = ()  # on the last step
        self.waiting: tuple[int, ...] = ()
        self.refused: tuple[int, ...] = ()
        self.refusal: str | None = None
        self._next_step = 0  # into table.by_step: the events whose step has not come yet
        self._due: set[int] = set()  # step reached, not fired
        self._near_pending = np.ones(len(table.near), dtype=bool)

    def fire(self, x: float, y: float, step_count: int,
             insert: Callable[[np.ndarray], None]) -> bool:
        """Apply the pending events whose trigger is met, the robot's centre at ``(x, y)``
        (in event order); whether any fired."""
        table, r = self.table, self.free.radius
        events = table.scenario.events
        fired, waiting = [], []
        for i in self._candidates(x, y, step_count):
            event, poly = events[i], table.polygons[i]
            if event.at_step is None and i not in self.waiting:
                x0, y0, x1, y1 = poly.bounds  # the box first: most steps are far from every event
                if math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)) > event.when_near:
                    continue
            d = poly.distance(Point(x, y))
            if event.at_step is None and i not in self.waiting and d > event.when_near:
                continue
            if d < r:
                waiting.append(i)
                continue
            verts = table.vertices[i].copy()
            if not self.free.keeps_way(verts, (x, y)):
                self.refusal = (f"events[{i}]: would close every way from the robot at "
                                f"({x:.3g}, {y:.3g}) to the goal; not applied")
                self.refused += (i,)
                self._done(i)  # skipped: never tried again this episode
                continue
            self._done(i)
            self.free.accepted()
            insert(verts)
            fired.append(i)
        self.fired, self.waiting = tuple(fired), tuple(waiting)
        return bool(fired)

    def _candidates(self, x: float, y: float, step_count: int) -> list[int]:
        """The pending events whose trigger may be met, in index order: a superset of those
        that pass the trigger tests (the box test here has a slack; :meth:`fire` decides)."""
        by_step = self.table.by_step
        while self._next_step < len(by_step) and by_step[self._next_step][0] <= step_count:
            self._due.add(by_step[self._next_step][1])
            self._next_step += 1
        out = self._due | set(self.waiting)
        table = self.table
        if self._near_pending.any():
            b = table.near_bounds
            dx = np.maximum(np.maximum(b[:, 0] - x, 0.0), x - b[:, 2])
            dy = np.maximum(np.maximum(b[:, 1] - y, 0.0), y - b[:, 3])
            near = np.hypot(dx, dy) <= table.near_distance + _SLACK
            out.update(table.near[near & self._near_pending].tolist())
        return sorted(out)

    def _done(self, i: int) -> None:
        self.pending.discard(i)
        self._due.discard(i)
        if self.table.scenario.events[i].at_step is None:
            self._near_pending[np.searchsorted(self.table.near, i)] = False


class FreeSpace:
    """The points the robot's centre may occupy, kept as obstacles are added, to answer the
    question an event asks: does the robot keep a way to the goal once it is added?

    The answer is that of ``connected(free_space(arena, every obstacle, r), robot, goal)``.
    Two shortcuts keep it cheap. An obstacle whose grown polygon (a disc of radius ``r``
    swept round it) has no hole and stays more than ``2 r`` from every other obstacle and
    from the walls is *isolated*: it lies inside one component of the free space and, a
    disc-like set, cannot split it, so the answer is whether the robot is in the goal's
    component already (one distance query); such an obstacle is not subtracted until the
    free space is next needed. Any other obstacle is subtracted from the free space kept so
    far (with the isolated ones still owed) rather than from a union of every obstacle.
    ``isolated`` counts the answers given by the first shortcut, ``overlays`` the differences
    computed over the free space.
    """

    def __init__(self, table: EventTable, goal: Sequence[float] | None = None):
        scenario = table.scenario
        self.radius = scenario.robot_radius
        self._arena = tuple(scenario.arena)
        # the episode's goal (a reset option or a draw may move it), else the scenario's
        self._goal = tuple(float(g) for g in (scenario.goal if goal is None else goal))
        self._base = table.free  # the free space of the scenario's own obstacles
        self._free: shapely.Geometry | None = None  # None: the base's
        # grown obstacles not subtracted from _free yet: isolated ones, unchecked ones
        self._owed_isolated: list[Polygon] = []
        self._owed_unchecked: list[Polygon] = []
        self._candidate: tuple | None = None  # what keeps_way computed, for accepted()
        self._goal_parts: list | None = None  # parts of _free at the goal (None: to compute)
        self._scenario_obstacles = table.obstacles  # shared with every episode of it
        self._added: list[Polygon] = []
        self._added_bounds = np.zeros((8, 4))  # rows [:len(_added)] used
        self.isolated = self.overlays = 0

    def keeps_way(self, vertices: np.ndarray, robot: Sequence[float]) -> bool:
        """Whether the robot at ``robot`` keeps a way to the goal once ``vertices`` is added
        (the robot's disc exactly: a gap narrower than it is closed; its centre within a
        millimetre of the free space counts)."""
        poly = Polygon(vertices)
        grown = poly.buffer(self.radius)
        if self._isolated(poly, grown):
            self.isolated += 1
            self._candidate = (poly, grown, None)
            robot_point = Point(float(robot[0]), float(robot[1]))
            return any(shapely.dwithin(part, robot_point, _ON_FREE)
                       for part in self._parts_at_goal())
        base = self._base() if self._free is None else self._free
        owed = self._owed_isolated + self._owed_unchecked
        free = base.difference(unary_union([*owed, grown]) if owed else grown)
        self.overlays += 1
        self._candidate = (poly, grown, free)
        return connected(free, robot, self._goal, tol=_ON_FREE)

    def accepted(self) -> None:
        """The polygon :meth:`keeps_way` last said yes to is now in the world (its work is
        reused)."""
        poly, grown, free = self._candidate
        if free is None:
            self._owed_isolated.append(grown)  # the components stay as they are
        else:  # everything owed was subtracted with it
            self._free, self._goal_parts = free, None
            self._owed_isolated, self._owed_unchecked = [], []
        self._candidate = None
        self._track(poly)

    def added(self, vertices: np.ndarray) -> None:
        """An obstacle put into the world without the check (``add_obstacle``): it may split a
        component, so the components are computed again when next needed."""
        poly = Polygon(vertices)
        self._owed_unchecked.append(poly.buffer(self.radius))
        self._goal_parts = None
        self._track(poly)

    def _track(self, poly: Polygon) -> None:
        n = len(self._added)
        if n == len(self._added_bounds):
            self._added_bounds = np.concatenate([self._added_bounds, np.zeros((n, 4))])
        self._added_bounds[n] = poly.bounds
        self._added.append(poly)

    def _isolated(self, poly: Polygon, grown: Polygon) -> bool:
        """Whether ``grown`` has no hole and ``poly`` stays more than ``2 r`` (plus a slack)
        from the walls and every obstacle: then ``grown`` lies strictly inside the free space,
        touching no other grown obstacle."""
        if len(grown.interiors):
            return False
        gap = 2.0 * self.radius + _SLACK
        x0, y0, x1, y1 = poly.bounds
        ax0, ay0, ax1, ay1 = self._arena
        if min(x0 - ax0, y0 - ay0, ax1 - x1, ay1 - y1) <= gap:
            return False
        for polygons, b in (self._scenario_obstacles(),
                            (self._added, self._added_bounds[:len(self._added)])):
            apart = np.maximum(np.maximum(b[:, 0] - x1, x0 - b[:, 2]),
                               np.maximum(b[:, 1] - y1, y0 - b[:, 3])) > gap
            if any(polygons[j].distance(poly) <= gap for j in np.flatnonzero(~apart)):
                return False
        return True

    def _settled(self) -> shapely.Geometry:
        """The free space with every obstacle subtracted (the owed ones now)."""
        free = self._base() if self._free is None else self._free
        owed = self._owed_isolated + self._owed_unchecked
        if owed:
            free = free.difference(unary_union(owed))
            self.overlays += 1
            self._owed_isolated, self._owed_unchecked = [], []
        self._free = free
        return free

    def _parts_at_goal(self) -> list:
        """The components of the free space within a millimetre of the goal (usually one),
        prepared for distance queries; the isolated obstacles owed do not change them."""
        if self._goal_parts is None:
            free = self._settled() if self._owed_unchecked else (
                self._base() if self._free is None else self._free)
            goal = Point(*self._goal)
            self._goal_parts = [p for p in getattr(free, "geoms", [free])
                                if p.distance(goal) <= _ON_FREE]
            for p in self._goal_parts:
                shapely.prepare(p)
        return self._goal_parts
