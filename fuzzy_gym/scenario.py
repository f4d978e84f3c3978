"""Scenarios: the map a robot navigates, loaded from YAML, validated, or generated.

The file format is a contract (docs/design.md, "Scenario format")::

    name: u_trap                 # str, required
    arena: [0, 0, 20, 20]        # [xmin, ymin, xmax, ymax], metres; walls on the border
    robot:
      radius: 0.2                # metres, > 0
      start: [3.0, 10.0, 0.0]    # x, y, heading (rad)
    goal: [17.0, 10.0]           # x, y
    goal_tolerance: 0.3          # metres, > 0 (optional, default 0.3)
    obstacles:                   # simple polygons, either winding, concave allowed
      - [[6, 6], [12, 6], [12, 14], [6, 14]]
    max_steps: 3000              # optional

``map: FILE.yaml`` (a ROS map_server occupancy grid, relative to the scenario file; in a dict,
to the current directory) stands in place of ``arena`` and ``obstacles``: the arena is the
map's extent, the obstacles its occupied cells traced into polygons (:mod:`fuzzy_gym.occupancy`,
:mod:`fuzzy_gym.trace`); ``map_options:`` holds ``unknown``, ``min_obstacle_area`` and
``simplify`` (docs/maps.md).

Every refusal raises :class:`ScenarioError` naming the field and the reason.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from fuzzy_gym.checks import is_integer, is_real
from fuzzy_gym.files import InputError, load_yaml, printable, read_text, shown

__all__ = [
    "Event",
    "MapSource",
    "free_space",
    "connected",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "bundled_scenarios",
    "bundled_scenario_path",
    "check_number",
    "check_vector",
    "check_polygon",
    "check_inside_arena",
    "check_name",
    "stranding_events",
    "MAX_NAME_CHARS",
]

DEFAULT_GOAL_TOLERANCE = 0.3  # metres
DEFAULT_MAX_STEPS = 3000
_TOP_KEYS = {"name", "arena", "robot", "goal", "goal_tolerance", "obstacles", "max_steps", "events",
             "map", "map_options"}
_MAP_OPTION_KEYS = {"unknown", "min_obstacle_area", "simplify"}
_EVENT_KEYS = {"add", "at_step", "when_near"}
_ROBOT_KEYS = {"radius", "start"}
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
# a name labels tables and names plot files (evaluate --plot): one line of printable characters,
# at most 100, without a path separator, a leading dot or space, or ".."
MAX_NAME_CHARS = 100


def _shown(value) -> str:
    """``repr(value)`` shortened and escaped for an error message (a deeply nested or long
    value, a number of 100 digits, terminal escapes)."""
    return shown(value, 60)


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str()`` is ``"SOURCE: FIELD: reason"``."""

    def __init__(self, field: str, reason: str, source: str | None = None):
        self.field = printable(field, 120)
        self.reason = printable(reason)
        self.source = source
        prefix = "" if source is None else f"{printable(source, 200) or repr(source)}: "
        super().__init__(f"{prefix}{self.field}: {self.reason}")

    def with_source(self, source: str) -> ScenarioError:
        return ScenarioError(self.field, self.reason, source)


@dataclass(frozen=True)
class Event:
    """An obstacle that appears during an episode: polygon ``add`` (vertices as for
    ``obstacles``), at one trigger: ``at_step`` (fires once ``step_count >= at_step``; 0: at
    reset) or ``when_near`` (the robot's centre within ``when_near`` metres of the polygon)."""

    add: tuple[tuple[float, float], ...]
    at_step: int | None = None
    when_near: float | None = None

    def to_dict(self) -> dict[str, Any]:
        trigger = ({"at_step": self.at_step} if self.at_step is not None
                   else {"when_near": self.when_near})
        return {"add": [list(v) for v in self.add], **trigger}


@dataclass(frozen=True)
class MapSource:
    """The occupancy grid a scenario's obstacles were traced from (``map:`` in the file): the
    map YAML ``path`` (absolute) and the ``map_options`` it was traced with. A scenario keeps
    this reference, not the grid: it stays small to pickle and hash; :meth:`load` reads the
    grid again (to draw it under the polygons)."""

    path: str
    unknown: str = "occupied"
    min_obstacle_area: float = 0.01
    simplify: float | None = None  # None: one cell
    image: str | None = None  # the map's image (absolute), a file the scenario reads

    def files(self) -> list[str]:
        """The files the scenario reads: the map YAML and its image."""
        return [self.path, *([self.image] if self.image else [])]

    def load(self):
        """The :class:`~fuzzy_gym.occupancy.OccupancyMap` of :attr:`path`."""
        from fuzzy_gym.occupancy import load_map  # occupancy imports this module

        return load_map(self.path, unknown=self.unknown)


@dataclass(frozen=True)
class Scenario:
    """A validated navigation problem. Lengths in metres, angles in radians.

    ``obstacles`` holds each polygon as a tuple of ``(x, y)`` vertices in the
    order given (either winding; concave polygons allowed). A scenario with ``map:`` holds the
    polygons traced from the grid in ``obstacles`` and the grid's reference in ``map`` (left
    out of equality and hashing: two scenarios with the same obstacles pose the same problem).
    """

    name: str
    arena: tuple[float, float, float, float]
    robot_radius: float
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()
    max_steps: int = DEFAULT_MAX_STEPS
    source: str | None = field(default=None, compare=False)
    events: tuple[Event, ...] = ()
    map: MapSource | None = field(default=None, compare=False)

    # --- derived geometry -------------------------------------------------
    def obstacle_polygons(self) -> list[Polygon]:
        """The obstacles as shapely polygons (not inflated)."""
        return [Polygon(v) for v in self.obstacles]

    def arena_box(self) -> Polygon:
        return box(*self.arena)

    def free_space(self, margin: float = 0.0) -> shapely.Geometry:
        """Configuration space of the disc robot: the points its centre may occupy.

        The arena shrunk by ``radius + margin`` minus every obstacle inflated
        by ``radius + margin`` (the paper's note: robot size added to obstacles).
        """
        return free_space(self.arena, self.obstacles, self.robot_radius + margin)

    @property
    def start_xy(self) -> np.ndarray:
        return np.array(self.start[:2], dtype=float)

    @property
    def goal_xy(self) -> np.ndarray:
        return np.array(self.goal, dtype=float)

    def with_obstacles(self, obstacles: Sequence[Sequence[Sequence[float]]]) -> Scenario:
        """A copy with ``obstacles`` appended (validated as polygons)."""
        extra = tuple(
            _polygon(v, f"obstacles[{len(self.obstacles) + i}]") for i, v in enumerate(obstacles)
        )
        d = self.to_dict()
        d["obstacles"] = [list(map(list, o)) for o in self.obstacles + extra]
        return dataclasses.replace(load_scenario(d), map=self.map)

    def with_events(self, events: Sequence[Event | Mapping]) -> Scenario:
        """A copy with ``events`` appended (:class:`Event` or their file form, validated)."""
        d = self.to_dict()
        d["events"] = d.get("events", []) + [e.to_dict() if isinstance(e, Event) else dict(e)
                                             for e in events]
        return dataclasses.replace(load_scenario(d), map=self.map)

    def to_dict(self) -> dict[str, Any]:
        """The scenario in the file format (round-trips through :func:`load_scenario`); a map
        scenario's as an ordinary one (its traced polygons, as ``fuzzy-gym import-map``
        writes it)."""
        return {
            "name": self.name,
            "arena": list(self.arena),
            "robot": {"radius": self.robot_radius, "start": list(self.start)},
            "goal": list(self.goal),
            "goal_tolerance": self.goal_tolerance,
            "obstacles": [[list(v) for v in poly] for poly in self.obstacles],
            "max_steps": self.max_steps,
            **({"events": [e.to_dict() for e in self.events]} if self.events else {}),
        }


# --- validation helpers ---------------------------------------------------------------------


def check_number(value: Any, field: str) -> float:
    """A finite real number (not a bool) as a float, else a ``ScenarioError`` naming ``field``."""
    return _number(value, field)


def check_vector(value: Any, n: int, field: str) -> tuple[float, ...]:
    """A list of ``n`` finite numbers as a tuple, else a ``ScenarioError`` naming ``field``."""
    return _vector(value, n, field)


def check_polygon(value: Any, field: str) -> tuple[tuple[float, float], ...]:
    """A simple polygon (the scenario rules for ``obstacles``: at least 3 distinct vertices,
    non-zero area, not crossing itself) as a tuple of vertices, else a ``ScenarioError``."""
    return _polygon(value, field)


def check_name(name: str, field: str = "name") -> str:
    """A scenario name, which labels results and names files (``evaluate --plot``): one line of
    printable characters, at most :data:`MAX_NAME_CHARS`, with no ``/`` or ``\\``, no ``..``
    and no leading dot or space; else a ``ScenarioError`` naming ``field``."""
    if not isinstance(name, str) or not name:
        raise ScenarioError(field, f"expected a non-empty string, got {_shown(name)}")
    bad = next((c for c in name if not c.isprintable()), None)
    if bad is not None or len(name) > MAX_NAME_CHARS:
        why = (f"must be one line of printable characters, holds {bad!r}" if bad is not None
               else f"is longer than {MAX_NAME_CHARS} characters")
        raise ScenarioError(field, f"{_shown(name)} is not a safe name (it names files): {why}")
    if "/" in name or "\\" in name or ".." in name or name[0] in ". ":
        raise ScenarioError(field, f"{_shown(name)} is not a safe name (it names files): no '/', "
                                   "'\\\\' or '..', and no leading dot or space")
    return name


def _number(value: Any, field: str) -> float:
    if not is_real(value):
        raise ScenarioError(field, f"expected a number, got {_shown(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(field, "number is too large for a float") from None
    if not math.isfinite(x):
        raise ScenarioError(field, f"number is not finite ({value!r})")
    return x


def _vector(value: Any, n: int, field: str) -> tuple[float, ...]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(field, f"expected a list of {n} numbers, got {_shown(value)}")
    return tuple(_number(v, f"{field}[{i}]") for i, v in enumerate(value))


def _vertices(value: list | tuple) -> list[tuple[float, float]] | None:
    """The vertices of a list of ``[x, y]`` pairs of finite Python numbers, with consecutive
    duplicates dropped, in one numpy pass (a large map's polygons); ``None`` for anything else
    (the per-vertex checks then name the bad entry)."""
    if not value or {type(v) for v in value} - {list, tuple}:
        return None
    if {type(x) for v in value for x in v} - {int, float}:
        return None
    try:
        arr = np.array(value, dtype=float)
    except (ValueError, TypeError, OverflowError):  # ragged, or an int too large for a float
        return None
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        return None
    keep = np.ones(len(arr), dtype=bool)
    keep[1:] = np.any(arr[1:] != arr[:-1], axis=1)
    return list(map(tuple, arr[keep].tolist()))


def _polygon(value: Any, field: str) -> tuple[tuple[float, float], ...]:
    cleaned = _polygon_vertices(value, field)
    _check_shapes([cleaned], [field])
    return cleaned


def _polygon_vertices(value: Any, field: str) -> tuple[tuple[float, float], ...]:
    """The vertices of one polygon, consecutive duplicates and a repeated closing vertex
    dropped, at least three distinct (its shape is :func:`_check_shapes`'s)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(field, f"expected a list of [x, y] vertices, got {_shown(value)}")
    cleaned = _vertices(value)
    if cleaned is None:
        verts = [_vector(v, 2, f"{field}[{i}]") for i, v in enumerate(value)]
        # drop consecutive duplicates
        cleaned = []
        for v in verts:
            if not cleaned or v != cleaned[-1]:
                cleaned.append(v)
    if len(cleaned) > 1 and cleaned[0] == cleaned[-1]:  # a repeated closing vertex
        cleaned.pop()
    if len(set(cleaned)) < 3:
        raise ScenarioError(field,
                            f"polygon has fewer than 3 distinct vertices ({len(set(cleaned))})")
    return tuple(cleaned)


def _check_shapes(polygons: list, fields: list[str]) -> np.ndarray:
    """The shapely polygons ``(n,)`` of vertex lists (of :func:`_polygon_vertices`), made and
    checked in one call each: the first with zero area, or crossing itself, raises (naming
    its entry of ``fields``)."""
    if not polygons:
        return np.empty(0, dtype=object)
    coords = np.concatenate([np.asarray(v, dtype=float) for v in polygons])
    rings = shapely.linearrings(coords, indices=np.repeat(np.arange(len(polygons)),
                                                          [len(v) for v in polygons]))
    polys = shapely.polygons(rings)
    flat = shapely.area(shapely.convex_hull(polys)) <= 1e-12
    invalid = ~shapely.is_valid(polys)
    for i in np.flatnonzero(flat | invalid)[:1]:
        if flat[i]:
            raise ScenarioError(fields[i], "polygon has zero area (its vertices lie on one line)")
        raise ScenarioError(fields[i], "polygon crosses itself (not a simple polygon)")
    return polys


def check_inside_arena(polys: np.ndarray, arena: Sequence[float],
                       fields: Sequence[str]) -> None:
    """The first of the shapely polygons ``polys`` with no part inside ``arena`` (nothing
    within the walls: a typo in a coordinate, or a map in other units) raises, naming its entry
    of ``fields``; one that crosses a wall is kept (the wall bounds it)."""
    if not len(polys):
        return
    inner = box(*arena)
    for i in np.flatnonzero(~shapely.contains(inner, polys)):
        if shapely.area(shapely.intersection(polys[i], inner)) <= 1e-12:
            x0, y0, x1, y1 = (float(v) for v in shapely.bounds(polys[i]))
            raise ScenarioError(fields[i], f"outside the arena {list(arena)}: no part of it lies "
                                           f"inside (its bounds [{x0:g}, {y0:g}, {x1:g}, "
                                           f"{y1:g}])")


def _polygons(raw: list | tuple, field: str) -> tuple[tuple, np.ndarray]:
    """``field``'s polygons (:func:`_polygon` of each, the first bad one raising) and their
    shapely polygons ``(n,)``."""
    cleaned, fields, error = [], [], None
    for i, p in enumerate(raw):
        try:
            cleaned.append(_polygon_vertices(p, f"{field}[{i}]"))
        except ScenarioError as exc:
            error = exc  # raised after the shapes of the polygons before it are checked
            break
        fields.append(f"{field}[{i}]")
    polys = _check_shapes(cleaned, fields)
    if error is not None:
        raise error
    return tuple(cleaned), polys


def _check_keys(data: Mapping, allowed: set[str], where: str) -> None:
    unknown = sorted((k for k in data if k not in allowed), key=repr)  # keys of any type
    if unknown:
        prefix = f"{where}." if where else ""
        key = printable(unknown[0], 40) if isinstance(unknown[0], str) else _shown(unknown[0])
        raise ScenarioError(f"{prefix}{key}",
                            f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _require(data: Mapping, key: str, where: str = "") -> Any:
    if key not in data:
        prefix = f"{where}." if where else ""
        raise ScenarioError(f"{prefix}{key}", "required key is missing")
    return data[key]


def _map_source(data: Mapping, base) -> tuple[MapSource, Any] | None:
    """``(MapSource, OccupancyMap)`` of a scenario's ``map:`` and ``map_options:`` (``None``
    without ``map:``); a bad map file raises naming that file (``FILE: FIELD: reason``)."""
    if "map" not in data:
        if "map_options" in data:
            raise ScenarioError("map_options", "given without map: (options of a map)")
        return None
    for key in ("obstacles", "arena"):
        if key in data:
            why = ("the occupied cells are the obstacles" if key == "obstacles"
                   else "the arena is the map's extent")
            raise ScenarioError(key, f"not allowed with map: ({why}; events add obstacles)")
    value = data["map"]
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError("map", f"expected the path of a map YAML, got {_shown(value)}")
    options = data.get("map_options", {})
    if options is None:
        options = {}
    if not isinstance(options, Mapping):
        raise ScenarioError("map_options", "expected a mapping of "
                                           f"{', '.join(sorted(_MAP_OPTION_KEYS))}, got "
                                           f"{_shown(options)}")
    _check_keys(options, _MAP_OPTION_KEYS, "map_options")
    unknown = options.get("unknown", "occupied")
    if unknown not in ("occupied", "free"):
        raise ScenarioError("map_options.unknown",
                            f"expected occupied or free, got {_shown(unknown)}")
    shown_path = str(Path(base) / value) if base is not None else value
    from fuzzy_gym.occupancy import load_map  # occupancy imports this module

    occ = load_map(shown_path, unknown=unknown)
    from fuzzy_gym.trace import DEFAULT_MIN_OBSTACLE_AREA, check_trace_options

    try:
        area, simplify = check_trace_options(
            occ, options.get("min_obstacle_area", DEFAULT_MIN_OBSTACLE_AREA),
            options.get("simplify"))
    except ScenarioError as exc:
        raise ScenarioError(f"map_options.{exc.field}", exc.reason) from None
    given = options.get("simplify") is not None  # else one cell, whatever the resolution
    source = MapSource(path=os.path.abspath(shown_path), unknown=unknown, min_obstacle_area=area,
                       simplify=simplify if given else None, image=os.path.abspath(occ.image))
    return source, occ


def _check_map_cells(occ, start, goal) -> None:
    """A start or a goal in an occupied (or unknown, counted occupied) cell of the grid."""
    for field_name, (x, y) in (("robot.start", start), ("goal", goal)):
        cell = occ.cell_of(x, y)
        if cell is None or not occ.occupied[cell]:
            continue  # outside: the arena check says so
        kind = ("an unknown cell (map_options.unknown: occupied)" if occ.unknown[cell]
                else "an occupied cell")
        raise ScenarioError(field_name, f"point ({x:g}, {y:g}) lies in {kind} of the map "
                                        f"(row {cell[0]} from the bottom, column {cell[1]})")


def _traced(source: MapSource, occ) -> list:
    from fuzzy_gym.trace import trace_obstacles

    return [v.tolist() for v in trace_obstacles(occ, min_obstacle_area=source.min_obstacle_area,
                                                simplify=source.simplify)]


def _parse(data: Any, reachable: bool = False, base: str | os.PathLike | None = None
           ) -> Scenario:
    """The validated scenario of ``data``; ``reachable``: the caller has shown that the start
    and the goal lie in one component of the free space (:func:`parse_reachable`), which is
    then not computed again (every other check runs); ``base``: the folder a ``map:`` path is
    relative to (the scenario file's; ``None``: the current directory)."""
    if not isinstance(data, Mapping):
        raise ScenarioError("<root>",
                            f"expected a mapping of scenario keys, got {type(data).__name__}")
    _check_keys(data, _TOP_KEYS, "")
    name = _require(data, "name")
    if not isinstance(name, str) or not name.strip():
        hint = " (quote it to make it a string)" if isinstance(name, (int, float)) else ""
        raise ScenarioError("name", f"expected a non-empty string, got {_shown(name)}{hint}")
    check_name(name.strip(), "name")
    grid = _map_source(data, base)
    if grid is None:
        arena = _vector(_require(data, "arena"), 4, "arena")
        if not (arena[2] > arena[0] and arena[3] > arena[1]):
            raise ScenarioError("arena", "expected xmin < xmax and ymin < ymax")
    else:
        source, occ = grid
        arena = occ.extent
    robot = _require(data, "robot")
    if not isinstance(robot, Mapping):
        raise ScenarioError("robot",
                            f"expected a mapping with radius and start, got {_shown(robot)}")
    _check_keys(robot, _ROBOT_KEYS, "robot")
    radius = _number(_require(robot, "radius", "robot"), "robot.radius")
    if radius <= 0:
        raise ScenarioError("robot.radius", f"must be positive, got {radius}")
    start = _vector(_require(robot, "start", "robot"), 3, "robot.start")
    goal = _vector(_require(data, "goal"), 2, "goal")
    tol = _number(data.get("goal_tolerance", DEFAULT_GOAL_TOLERANCE), "goal_tolerance")
    if tol <= 0:
        raise ScenarioError("goal_tolerance", f"must be positive, got {tol}")
    d_start = math.hypot(start[0] - goal[0], start[1] - goal[1])
    if d_start <= tol:  # the episode would end in success at reset
        raise ScenarioError("goal_tolerance",
                            f"{tol:g} m reaches the start ({d_start:.3g} m from the goal)")
    raw_obs = data.get("obstacles", [])
    if grid is not None:
        _check_map_cells(occ, start[:2], goal)
        raw_obs = _traced(source, occ)
    if raw_obs is None:
        raw_obs = []
    if not isinstance(raw_obs, (list, tuple)):
        raise ScenarioError("obstacles", f"expected a list of polygons, got {_shown(raw_obs)}")
    obstacles, polygons = _polygons(raw_obs, "obstacles")
    check_inside_arena(polygons, arena, [f"obstacles[{i}]" for i in range(len(obstacles))])
    max_steps = data.get("max_steps", DEFAULT_MAX_STEPS)
    if not is_integer(max_steps) or max_steps <= 0:
        raise ScenarioError("max_steps", f"expected a positive integer, got {_shown(max_steps)}")

    scenario = Scenario(
        name=name.strip(),
        arena=arena,  # type: ignore[arg-type]
        robot_radius=radius,
        start=start,  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
        goal_tolerance=tol,
        obstacles=obstacles,
        max_steps=int(max_steps),
        events=_parse_events(data.get("events", [])),
        map=None if grid is None else grid[0],
    )
    check_inside_arena(np.array([Polygon(e.add) for e in scenario.events], dtype=object), arena,
                  [f"events[{i}].add" for i in range(len(scenario.events))])
    _check_placement(scenario, reachable, polygons)
    _check_events(scenario)
    return scenario


def parse_reachable(data: Mapping) -> Scenario:
    """:func:`load_scenario` of a dict whose start and goal are known to lie in one component
    of the free space (the generator draws them in one component of a smaller free space): the
    same checks and errors, less the free space's union that would show it again."""
    return _parse(data, reachable=True)


def drawn_scenario(name: str, arena: tuple[float, float, float, float], robot_radius: float,
                   start: Sequence[float], goal: Sequence[float],
                   obstacles: Sequence[np.ndarray], max_steps: int) -> Scenario:
    """:func:`parse_reachable` of a drawn map's file form (``fuzzy_gym.generate``), where the
    drawing has shown what the checks it skips would find; nothing here checks these, the caller
    guarantees them: ``name`` (stripped), ``arena``, ``robot_radius`` and ``max_steps`` are
    checked already, the obstacles are ``(k, 2)`` float arrays
    whose shapely polygons are valid (so simple, of positive area, with three distinct
    vertices) and lie inside the arena, and the start and the goal are more than the
    robot radius from the walls and the obstacles, in one component of the free space. The
    check left runs as the loader runs it, with its error: the goal tolerance against the
    start's distance to the goal. The obstacles' vertices are the loader's: consecutive
    repeats and a closing repeat dropped."""
    start = (float(start[0]), float(start[1]), float(start[2]))
    goal = (float(goal[0]), float(goal[1]))
    tol = DEFAULT_GOAL_TOLERANCE
    d_start = math.hypot(start[0] - goal[0], start[1] - goal[1])
    if d_start <= tol:  # the episode would end in success at reset
        raise ScenarioError("goal_tolerance",
                            f"{tol:g} m reaches the start ({d_start:.3g} m from the goal)")
    scenario = Scenario(name=name.strip(), arena=tuple(float(a) for a in arena),
                        robot_radius=float(robot_radius), start=start, goal=goal,
                        goal_tolerance=tol, obstacles=_drawn_vertices(obstacles),
                        max_steps=int(max_steps))
    return scenario


def with_drawn_events(scenario: Scenario, events: Sequence[Event]) -> Scenario:
    """:func:`parse_reachable` of ``scenario``'s file form with ``events`` (``to_dict()`` of
    both) for a map of :func:`drawn_scenario` (or of the loader) and events whose polygons
    have been checked (:func:`check_polygon`): the scenario with the events, after the checks
    of the loader that read them (inside the arena, :func:`_check_events`), with their
    errors; what parsing the rest again would check, the scenario has passed already."""
    out = dataclasses.replace(scenario, events=tuple(events))
    check_inside_arena(np.array([Polygon(e.add) for e in out.events], dtype=object), out.arena,
                       [f"events[{i}].add" for i in range(len(out.events))])
    _check_events(out)
    return out


def _drawn_vertices(obstacles: Sequence[np.ndarray]) -> tuple:
    """:func:`_polygon_vertices` of each of the float arrays ``obstacles`` (each a valid
    polygon's), in one numpy pass: consecutive repeats dropped, then a closing repeat."""
    if not len(obstacles):
        return ()
    coords = np.concatenate(obstacles)
    ends = np.cumsum([len(v) for v in obstacles]).tolist()
    # repeat[i]: row i + 1 repeats row i within one polygon (a polygon's first row repeats none)
    repeat = (coords[1:, 0] == coords[:-1, 0]) & (coords[1:, 1] == coords[:-1, 1])
    repeat[[e - 1 for e in ends[:-1]]] = False
    if repeat.any():
        keep = np.r_[True, ~repeat]
        ends = np.cumsum(np.add.reduceat(keep, [0, *ends[:-1]])).tolist()
        coords = coords[keep]
    rows = list(map(tuple, coords.tolist()))
    out, at = [], 0
    for end in ends:
        cleaned = rows[at:end]
        if len(cleaned) > 1 and cleaned[0] == cleaned[-1]:  # a repeated closing vertex
            cleaned.pop()
        out.append(tuple(cleaned))
        at = end
    return tuple(out)


def _parse_events(raw: Any) -> tuple[Event, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, (list, tuple)):
        raise ScenarioError("events", f"expected a list of events, got {_shown(raw)}")
    events = []
    for i, e in enumerate(raw):
        where = f"events[{i}]"
        if not isinstance(e, Mapping):
            raise ScenarioError(where, f"expected a mapping with add and at_step or when_near, "
                                       f"got {_shown(e)}")
        _check_keys(e, _EVENT_KEYS, where)
        add = _polygon(_require(e, "add", where), f"{where}.add")
        given = [k for k in ("at_step", "when_near") if k in e]
        if not given:
            raise ScenarioError(where, "needs a trigger: at_step or when_near")
        if len(given) == 2:
            raise ScenarioError(f"{where}.when_near",
                                "one trigger per event (at_step is given too)")
        if "at_step" in e:
            n = e["at_step"]
            if not is_integer(n) or n < 0:
                raise ScenarioError(f"{where}.at_step",
                                    f"expected an integer >= 0, got {_shown(n)}")
            events.append(Event(add, at_step=int(n)))
        else:
            d = _number(e["when_near"], f"{where}.when_near")
            if d < 0:
                raise ScenarioError(f"{where}.when_near", f"must be >= 0, got {d}")
            events.append(Event(add, when_near=d))
    return tuple(events)


def _check_events(s: Scenario) -> None:
    """What can be known at load time: an event's polygon must stay a robot radius from the goal
    (the goal could never be reached). Whether an event would close every way from the robot to
    the goal depends on where the robot is when it fires: the env decides then."""
    goal = Point(*s.goal)
    for i, e in enumerate(s.events):
        d = Polygon(e.add).distance(goal)
        if d < s.robot_radius:
            where = "covers the goal" if d == 0 else f"is {d:.3g} m from the goal"
            raise ScenarioError(f"events[{i}].add",
                                f"{where}, closer than the robot radius ({s.robot_radius:g})")
    # the events that fire at reset, where the robot is known to be: the start (one that waits
    # for the robot to clear it does not fire there)
    at_reset = [np.asarray(e.add, dtype=float) for e in s.events
                if e.at_step == 0
                and Polygon(e.add).distance(Point(*s.start[:2])) >= s.robot_radius]
    if at_reset and not connected(free_space(s.arena, [*s.obstacles, *at_reset], s.robot_radius),
                                  s.start[:2], s.goal):
        first = next(i for i, e in enumerate(s.events) if e.at_step == 0)
        raise ScenarioError(f"events[{first}].add",
                            "the events at step 0 close every way from the start to the goal")


def stranding_events(s: Scenario, limit: int = 100) -> list[tuple[int, str]]:
    """``(index, reason)`` of the events (of the first ``limit``) that close every way from the
    start to the goal (their polygon added to the obstacles), where the env would refuse them
    and truncate the episode: a ``when_near`` event with ``when_near >= robot radius`` fires
    before the robot can pass it, on the start's side, in every episode that reaches it; an
    ``at_step`` event does unless the robot is past it by then. (A ``when_near`` below the
    radius waits until the robot is clear of it: a door that shuts behind the robot.)
    ``fuzzy-gym validate`` reports them; the scenario stays valid."""
    out = []
    for i, e in enumerate(s.events[:limit]):
        if e.at_step == 0 or (e.when_near is not None and e.when_near < s.robot_radius):
            continue  # at reset: checked at load, with the start known
        free = free_space(s.arena, [*s.obstacles, e.add], s.robot_radius)
        if connected(free, s.start[:2], s.goal):
            continue
        if e.when_near is not None:
            out.append((i, f"closes every way from the start to the goal and fires "
                           f"{e.when_near:g} m before the robot can pass it: the env refuses it "
                           "(skips it) in every episode that reaches it"))
        else:
            out.append((i, f"closes every way from the start to the goal: unless the robot is "
                           f"past it by step {e.at_step}, the env refuses it (skips it) and the "
                           "episode goes on without it"))
    return out


def free_space(arena, obstacles, clearance: float) -> shapely.Geometry:
    """The points a disc of radius ``clearance`` may centre on: the arena shrunk by it minus
    every obstacle (a vertex list) grown by it."""
    inner = box(*arena).buffer(-clearance, join_style="mitre")
    if len(obstacles) == 0:
        return inner
    # the polygons and their buffers in one shapely call each (the same geometries as
    # Polygon(v).buffer(clearance), whose default is 16 segments a quarter circle)
    verts = [np.asarray(v, dtype=float) for v in obstacles]
    rings = shapely.linearrings(np.concatenate(verts),
                                indices=np.repeat(np.arange(len(verts)), [len(v) for v in verts]))
    inflated = shapely.union_all(shapely.buffer(shapely.polygons(rings), clearance, quad_segs=16))
    return inner.difference(inflated)


def connected(free: shapely.Geometry, a, b, tol: float = 1e-9) -> bool:
    """Whether points ``a`` and ``b`` lie in one component of the free space ``free`` (within
    ``tol`` of it: a robot in contact sits a collision slop inside an obstacle's inflation)."""
    pa, pb = Point(float(a[0]), float(a[1])), Point(float(b[0]), float(b[1]))
    return any(part.distance(pa) <= tol and part.distance(pb) <= tol
               for part in getattr(free, "geoms", [free]))


def _check_placement(s: Scenario, reachable: bool = False, polys=None) -> None:
    """Start and goal inside the arena, clear of obstacles, in one free component (not
    computed where ``reachable`` says so); ``polys``: the obstacles' shapely polygons."""
    xmin, ymin, xmax, ymax = s.arena
    polys = np.array(s.obstacle_polygons() if polys is None else polys, dtype=object)
    for field_name, xy in (("robot.start", s.start[:2]), ("goal", s.goal)):
        x, y = xy
        if not (xmin < x < xmax and ymin < y < ymax):
            raise ScenarioError(field_name,
                                f"point ({x:g}, {y:g}) is outside the arena {list(s.arena)}")
        wall = min(x - xmin, xmax - x, y - ymin, ymax - y)
        if wall < s.robot_radius:
            raise ScenarioError(
                field_name,
                f"within the robot radius ({s.robot_radius:g}) of the arena wall ({wall:.3g} m)"
            )
        p = Point(x, y)
        dist = shapely.distance(polys, p) if len(polys) else []
        for i in np.flatnonzero(np.asarray(dist) < s.robot_radius)[:1]:
            poly, d = polys[i], float(dist[i])
            if d < s.robot_radius:
                where = "inside" if poly.covers(p) else f"{d:.3g} m from"
                raise ScenarioError(
                    field_name,
                    f"{where} obstacles[{i}], closer than the robot radius ({s.robot_radius:g})",
                )
    if not reachable and not connected(s.free_space(), s.start[:2], s.goal):
        raise ScenarioError(
            "goal",
            "cannot be reached from the start: start and goal lie in different components of the "
            "free space (obstacles inflated by the robot radius)",
        )


def load_scenario(path_or_dict: str | os.PathLike | Mapping | Scenario) -> Scenario:
    """Load and validate a scenario from a YAML path, a dict, or pass a :class:`Scenario` through.

    A bare name (``"u_trap"``) that is not an existing path loads the bundled
    scenario of that name. Raises :class:`ScenarioError` (a ``ValueError``)
    naming the file and the field. A ``map:`` path is relative to the scenario file's folder,
    in a dict relative to the current directory (an absolute path works in both).
    """
    if isinstance(path_or_dict, Scenario):
        return path_or_dict
    if isinstance(path_or_dict, Mapping):
        return _parse(path_or_dict)
    if not isinstance(path_or_dict, (str, os.PathLike)):
        raise ScenarioError("scenario", f"expected a path, a dict or a Scenario, "
                                        f"got {type(path_or_dict).__name__}")
    path = Path(path_or_dict)
    if (not path.exists() and isinstance(path_or_dict, str)
            and (SCENARIO_DIR / f"{path_or_dict}.yaml").exists()):
        path = SCENARIO_DIR / f"{path_or_dict}.yaml"
    source = str(path_or_dict)
    try:
        data = load_yaml(read_text(path))
    except InputError as exc:
        raise ScenarioError(exc.field, exc.reason, source) from None
    try:
        scenario = _parse(data, base=path.parent)
    except ScenarioError as exc:
        if exc.source is not None:  # a map file's error names the map file
            raise exc from None
        raise exc.with_source(source) from None
    return dataclasses.replace(scenario, source=str(path))


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``configs/scenarios`` (package data)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def bundled_scenario_path(name: str) -> Path:
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.exists():
        raise ScenarioError("scenario", f"no bundled scenario named {name!r} "
                                        f"(have: {', '.join(bundled_scenarios())})")
    return path


