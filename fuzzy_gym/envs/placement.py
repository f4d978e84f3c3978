"""Where an episode starts and where its goal is: the ``start``/``goal`` reset options, checked,
and the draws of ``random_start_goal``.

An episode's start and goal are the scenario's unless a reset option sets one
(:func:`check_start`, :func:`check_goal`: the scenario rules for ``robot.start`` and ``goal``)
or the env draws them (:class:`Placements`): from the free space of the map with twice the
robot's clearance (the generator's rule), events' polygons counted as obstacles, start and goal
in one component of it (so the goal is reachable from the start whatever events fire) and at
least :data:`MIN_DISTANCE_FRACTION` of the arena's diagonal apart, or with ``goal_distance``
``(lo, hi)`` between ``lo`` and ``hi`` metres apart (straight line).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from fuzzy_gym.scenario import Scenario, ScenarioError, check_vector, connected, free_space

__all__ = ["RANDOM_START_GOAL", "MIN_DISTANCE_FRACTION", "check_start", "check_goal",
           "Placements"]

#: the values of ``random_start_goal``: what each reset draws
RANDOM_START_GOAL = ("none", "start", "goal", "both")
#: a drawn start and goal lie at least this fraction of the arena's diagonal apart (2.83 m in a
#: 20 m arena), where the component they are drawn in allows it
MIN_DISTANCE_FRACTION = 0.1
#: candidate points drawn at once, and batches tried before the farthest candidate is taken
_BATCH, _TRIES = 64, 20


def _check_point(value: Any, n: int, field: str, s: Scenario) -> tuple[float, ...]:
    """The scenario rules for a point (``robot.start``, ``goal``): ``n`` finite numbers, inside
    the arena, at least the robot radius from the walls and from every obstacle."""
    p = check_vector(value, n, field)
    x, y = p[0], p[1]
    xmin, ymin, xmax, ymax = s.arena
    r = s.robot_radius
    if not (xmin < x < xmax and ymin < y < ymax):
        raise ScenarioError(field, f"point ({x:g}, {y:g}) is outside the arena {list(s.arena)}")
    wall = min(x - xmin, xmax - x, y - ymin, ymax - y)
    if wall < r:
        raise ScenarioError(field, f"within the robot radius ({r:g}) of the arena wall "
                                   f"({wall:.3g} m)")
    point = Point(x, y)
    for i, verts in enumerate(s.obstacles):
        poly = Polygon(verts)
        d = poly.distance(point)
        if d < r:
            where = "inside" if poly.covers(point) else f"{d:.3g} m from"
            raise ScenarioError(field, f"{where} obstacles[{i}], closer than the robot radius "
                                       f"({r:g})")
    return p


def check_start(value: Any, s: Scenario) -> tuple[float, float, float]:
    """``options["start"]``: ``[x, y, heading]`` by the rules of ``robot.start`` on map ``s``,
    else a :class:`~fuzzy_gym.ScenarioError` (a ``ValueError``) naming ``options.start``."""
    x, y, heading = _check_point(value, 3, "options.start", s)
    return (x, y, heading)


def check_goal(value: Any, s: Scenario) -> tuple[float, float]:
    """``options["goal"]``: ``[x, y]`` by the rules of ``goal`` on map ``s`` (an event's polygon
    no nearer than the robot radius either), else a :class:`~fuzzy_gym.ScenarioError` naming
    ``options.goal``."""
    x, y = _check_point(value, 2, "options.goal", s)
    point = Point(x, y)
    for i, e in enumerate(s.events):
        d = Polygon(e.add).distance(point)
        if d < s.robot_radius:
            raise ScenarioError("options.goal", f"{d:.3g} m from events[{i}].add, closer than "
                                                f"the robot radius ({s.robot_radius:g})")
    return (x, y)


def check_reachable(s: Scenario, free: shapely.Geometry) -> None:
    """A :class:`~fuzzy_gym.ScenarioError` naming ``options`` where the goal of ``s`` cannot be
    reached from its start in ``free`` (the map's free space)."""
    if not connected(free, s.start[:2], s.goal):
        raise ScenarioError("options", "the goal cannot be reached from the start: they lie in "
                                       "different components of the free space (obstacles "
                                       "inflated by the robot radius)")


class Placements:
    """The free space of one map, built once, and the starts and goals drawn in it.

    ``free`` is the map's free space (clearance: the robot radius; what a set start and goal
    are checked against); the draws take points with twice that clearance, events' polygons
    counted as obstacles.
    """

    def __init__(self, s: Scenario):
        r = s.robot_radius
        self.free = free_space(s.arena, s.obstacles, r)
        # events counted: reachable whatever fires (without events, the same free space)
        roomy = (free_space(s.arena, [*s.obstacles, *(e.add for e in s.events)], r)
                 if s.events else self.free)
        self._parts = [p for p in getattr(roomy, "geoms", [roomy]) if not p.is_empty]
        # within a component, with twice the clearance (the generator's margin)
        self._inner = [p.buffer(-r) for p in self._parts]
        for p in self._inner:
            shapely.prepare(p)
        x0, y0, x1, y1 = s.arena
        self.min_distance = MIN_DISTANCE_FRACTION * math.hypot(x1 - x0, y1 - y0)

    def draw(self, rng: np.random.Generator, which: str, start: Sequence[float],
             goal: Sequence[float], distance: tuple[float, float] | None = None
             ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """``(start, goal)``: the ones given, with a new start (``which`` ``"start"`` or
        ``"both"``: its heading uniform in ``[-pi, pi)``) and a new goal (``"goal"``,
        ``"both"``) drawn from ``rng``; a new point in the component of the one kept (``"both"``:
        the largest component), the two at least :attr:`min_distance` apart where the
        component allows (else the farthest candidate drawn), or with ``distance`` ``(lo,
        hi)`` uniform over the points of the component between ``lo`` and ``hi`` m from the
        one kept (``"both"``: a start drawn again until one has such points)."""
        start, goal = tuple(float(v) for v in start), tuple(float(v) for v in goal)
        if which == "none":
            return start, goal
        if which == "both":
            k = max(range(len(self._inner)), key=lambda i: self._inner[i].area)
            a = self._sample(rng, k, 1 if distance is None else _TRIES)
            if len(a) == 0:
                raise ValueError("random_start_goal: 'both': the map has no free point with "
                                 "twice the robot's clearance to draw a start at")
            if distance is not None:
                return self._pair_within(rng, k, a, distance)
            anchor = a[0]
        else:
            kept = "goal" if which == "start" else "start"
            anchor = np.array(goal if which == "start" else start[:2], dtype=float)
            k = self._component(anchor)
            if k is None:
                raise ValueError(
                    f"random_start_goal: {which!r}: the {kept} ({anchor[0]:.6g}, "
                    f"{anchor[1]:.6g}) lies outside the free space the map leaves with "
                    f"every event's wall added: no {which} to draw beside it")
        b = (self._far_from(rng, k, anchor) if distance is None
             else self._within(rng, k, anchor, distance))
        if b is None and distance is not None:
            raise ValueError(f"goal_distance: no free point with twice the robot's clearance "
                             f"lies {distance[0]:g} to {distance[1]:g} m from "
                             f"({anchor[0]:.6g}, {anchor[1]:.6g}) in its component")
        if b is None:
            raise ValueError(f"random_start_goal: {which!r}: the free space around "
                             f"({anchor[0]:.6g}, {anchor[1]:.6g}) has no point with twice the "
                             f"robot's clearance to draw at")
        heading = float(rng.uniform(-math.pi, math.pi))
        if which == "both":
            return (float(anchor[0]), float(anchor[1]), heading), (float(b[0]), float(b[1]))
        if which == "start":
            return (float(b[0]), float(b[1]), heading), goal
        return start, (float(b[0]), float(b[1]))

    def _pair_within(self, rng: np.random.Generator, k: int, anchors: np.ndarray,
                     distance: tuple[float, float]) -> tuple[tuple[float, float, float],
                                                             tuple[float, float]]:
        """``"both"`` with ``distance``: the first of ``anchors`` (starts drawn in component
        ``k``) with a goal :meth:`_within` ``distance`` of it, and that goal."""
        for anchor in anchors:
            b = self._within(rng, k, anchor, distance)
            if b is not None:
                heading = float(rng.uniform(-math.pi, math.pi))
                return ((float(anchor[0]), float(anchor[1]), heading),
                        (float(b[0]), float(b[1])))
        raise ValueError(f"goal_distance: no start drawn in the map's largest free component "
                         f"({len(anchors)} tried) has a free point with twice the robot's "
                         f"clearance {distance[0]:g} to {distance[1]:g} m from it")

    def _within(self, rng: np.random.Generator, k: int, anchor: np.ndarray,
                distance: tuple[float, float]) -> np.ndarray | None:
        """A point of component ``k`` (twice the clearance) ``distance[0]`` to ``distance[1]`` m
        from ``anchor``, uniform over that region (candidates uniform over the annulus, those
        outside the component rejected), or None where ``_TRIES`` batches find none."""
        lo, hi = distance
        region = self._inner[k]
        if region.is_empty:
            return None
        x0, y0, x1, y1 = region.bounds  # no point of the region lies farther than its far corner
        hi = min(hi, math.hypot(max(anchor[0] - x0, x1 - anchor[0]),
                                max(anchor[1] - y0, y1 - anchor[1])))
        if lo > hi:
            return None
        for _ in range(_TRIES):
            r = np.sqrt(rng.uniform(lo * lo, hi * hi, size=_BATCH))  # uniform over the area
            a = rng.uniform(-math.pi, math.pi, size=_BATCH)
            x, y = anchor[0] + r * np.cos(a), anchor[1] + r * np.sin(a)
            inside = np.flatnonzero(shapely.contains_xy(region, x, y))
            if len(inside):
                return np.array([x[inside[0]], y[inside[0]]])
        return None

    def _component(self, xy: np.ndarray) -> int | None:
        """The index of the component holding ``xy`` (within a millimetre), or None."""
        p = Point(float(xy[0]), float(xy[1]))
        for i, part in enumerate(self._parts):
            if part.distance(p) <= 1e-3:
                return i
        return None

    def _sample(self, rng: np.random.Generator, k: int, n: int) -> np.ndarray:
        """Up to ``n`` points drawn uniformly in component ``k`` with twice the clearance."""
        region = self._inner[k]
        if region.is_empty:
            return np.zeros((0, 2))
        minx, miny, maxx, maxy = region.bounds
        out: list[np.ndarray] = []
        for _ in range(_TRIES):
            cand = rng.uniform([minx, miny], [maxx, maxy], size=(4 * max(n, 8), 2))
            out.extend(cand[shapely.contains_xy(region, cand[:, 0], cand[:, 1])])
            if len(out) >= n:
                break
        return np.asarray(out[:n]).reshape(-1, 2)

    def _far_from(self, rng: np.random.Generator, k: int, anchor: np.ndarray) -> np.ndarray | None:
        """A point of component ``k`` at least :attr:`min_distance` from ``anchor`` (uniform
        among those), else the farthest of the candidates drawn, or None without any."""
        best, best_d = None, -1.0
        for _ in range(_TRIES):
            pts = self._sample(rng, k, _BATCH)
            if len(pts) == 0:
                return best
            d = np.hypot(pts[:, 0] - anchor[0], pts[:, 1] - anchor[1])
            far = np.flatnonzero(d >= self.min_distance)
            if len(far):
                return pts[far[0]]
            i = int(np.argmax(d))
            if d[i] > best_d:
                best, best_d = pts[i], float(d[i])
        return best
