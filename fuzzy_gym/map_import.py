"""An occupancy grid as an ordinary scenario: the traced polygons in the file format.

:func:`import_map` (``fuzzy-gym import-map``) reads a map YAML, traces its occupied cells
(:func:`~fuzzy_gym.trace.trace_obstacles`) and returns the scenario's text, checked by
loading it back: the polygons a user can read and edit, the arena the map's extent. Without a
start or a goal it places them itself (:func:`far_apart`): the two points of the largest
component of the free space (the obstacles and walls grown by the robot radius and
:data:`PLACEMENT_MARGIN`) that lie farthest apart, the start facing the goal.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence

import numpy as np
import shapely

from fuzzy_gym.files import load_yaml, shown
from fuzzy_gym.occupancy import load_map
from fuzzy_gym.scenario import (
    DEFAULT_GOAL_TOLERANCE,
    MapSource,
    ScenarioError,
    check_name,
    free_space,
    load_scenario,
)
from fuzzy_gym.trace import DEFAULT_MIN_OBSTACLE_AREA, check_trace_options, trace_obstacles

__all__ = ["import_map", "far_apart", "scenario_text", "PLACEMENT_MARGIN", "DEFAULT_RADIUS"]

PLACEMENT_MARGIN = 0.1  # m beyond the robot radius between a placed start or goal and a wall
DEFAULT_RADIUS = 0.2  # m, the robot radius of an imported scenario unless given
DIGITS = 6  # decimals of the coordinates written (a micrometre)


def far_apart(arena, obstacles, clearance: float) -> tuple[tuple[float, float],
                                                             tuple[float, float]]:
    """The two points of the largest component of the free space at ``clearance`` (the arena
    shrunk by it minus the obstacles grown by it) farthest apart: two vertices of its convex
    hull. A ``ScenarioError`` on ``robot.start`` where no free space is left."""
    free = free_space(arena, obstacles, clearance)
    parts = [p for p in getattr(free, "geoms", [free]) if not p.is_empty]
    if not parts:
        raise ScenarioError("robot.start", f"the map leaves no room for a robot of radius "
                                           f"{clearance - PLACEMENT_MARGIN:g} m")
    part = max(parts, key=lambda p: p.area)
    hull = np.asarray(shapely.convex_hull(part).exterior.coords)[:-1]
    d = np.linalg.norm(hull[:, None, :] - hull[None, :, :], axis=2)
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    # the hull's vertices are vertices of the component (its boundary): on the free space
    return (float(hull[i, 0]), float(hull[i, 1])), (float(hull[j, 0]), float(hull[j, 1]))


def _number(v: float) -> str:
    r = round(float(v), DIGITS)
    return repr(0.0 if r == 0 else r)


def _pair(v: Sequence[float]) -> str:
    return "[" + ", ".join(_number(x) for x in v) + "]"


def _name_line(name: str) -> str:
    """``name: NAME``, the name double-quoted where YAML would read it plain as something
    else (``2024``, ``null``, ``a #b``, ``a: b``)."""
    plain = f"name: {name}"
    try:
        if load_yaml(plain) == {"name": name}:
            return plain
    except ValueError:
        pass
    return "name: " + json.dumps(name, ensure_ascii=False)


def scenario_text(scenario: dict, header: str = "") -> str:
    """The scenario ``scenario`` (the file format's keys) as YAML text, a polygon per line."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines.append(_name_line(scenario["name"]))
    lines.append(f"arena: {_pair(scenario['arena'])}")
    lines.append("robot:")
    lines.append(f"  radius: {_number(scenario['robot']['radius'])}")
    lines.append(f"  start: {_pair(scenario['robot']['start'])}")
    lines.append(f"goal: {_pair(scenario['goal'])}")
    lines.append(f"goal_tolerance: {_number(scenario['goal_tolerance'])}")
    if scenario["obstacles"]:
        lines.append("obstacles:")
        lines.extend("  - [" + ", ".join(_pair(v) for v in poly) + "]"
                     for poly in scenario["obstacles"])
    else:
        lines.append("obstacles: []")
    return "\n".join(lines) + "\n"


def import_map(path: str | os.PathLike, *, name: str | None = None,
               radius: float = DEFAULT_RADIUS, start: Sequence[float] | None = None,
               goal: Sequence[float] | None = None, unknown: str = "occupied",
               min_obstacle_area: float = DEFAULT_MIN_OBSTACLE_AREA,
               simplify: float | None = None) -> tuple[str, object]:
    """``(text, scenario)``: the scenario file of the map YAML ``path`` (module docstring) and
    the :class:`~fuzzy_gym.Scenario` it loads as. ``name``: default the map file's stem;
    ``start`` ``(x, y, heading)`` and ``goal`` ``(x, y)``: default :func:`far_apart`'s (the
    start facing the goal). Every refusal is a ``ScenarioError`` naming the field."""
    occ = load_map(path, unknown=unknown)
    area, tol = check_trace_options(occ, min_obstacle_area, simplify)
    polygons = trace_obstacles(occ, min_obstacle_area=area, simplify=tol)
    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise ScenarioError("robot.radius", f"must be positive, got {shown(radius)}")
    name = check_name(name if name is not None else os.path.splitext(os.path.basename(path))[0])
    if start is None or goal is None:
        a, b = far_apart(occ.extent, polygons, radius + PLACEMENT_MARGIN)
        if start is None and goal is None:
            at = a
            goal = b
        elif start is None:  # of the two, the point farther from the given goal
            at = max((a, b), key=lambda p: math.dist(p, goal[:2]))
        else:  # of the two, the point farther from the given start
            goal = max((a, b), key=lambda p: math.dist(p, start[:2]))
        if start is None:
            start = (*at, math.atan2(goal[1] - at[1], goal[0] - at[0]))
    data = {
        "name": name,
        "arena": list(occ.extent),
        "robot": {"radius": float(radius), "start": [float(x) for x in start]},
        "goal": [float(x) for x in goal],
        "goal_tolerance": DEFAULT_GOAL_TOLERANCE,
        "obstacles": [v.tolist() for v in polygons],
    }
    header = (f"traced from {os.path.basename(path)} by fuzzy-gym import-map: "
              f"{occ.shape[1]} x {occ.shape[0]} cells at {occ.resolution:g} m, unknown "
              f"cells {unknown}, specks below {area:g} m^2 dropped, outlines simplified "
              f"within {tol:g} m")
    text = scenario_text(data, header)
    scenario = load_scenario(load_yaml(text))  # what the file will load as
    source = MapSource(path=os.path.abspath(path), unknown=unknown, min_obstacle_area=area,
                       simplify=tol, image=os.path.abspath(occ.image))
    return text, dataclasses.replace(scenario, map=source)
