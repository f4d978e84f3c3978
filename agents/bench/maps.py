"""Occupancy-grid maps at building scale: reading, tracing and the planner's build, timed.

The map: the office floor of :mod:`fuzzy_gym.map_drawing` (40 x 24 m of rooms, corridors,
doors and furniture, drawn like SLAM output) framed by unknown space to 50 x 30 m at 5 cm,
1,000 x 600 cells, written as map_server files (YAML + PNG) and a scenario with ``map:``.
Each part is timed on its own, ``repeat`` times, the fastest counting (the others are the
machine's load), after one untimed run that loads the compiled kernels:

- ``load_map_s``: :func:`fuzzy_gym.occupancy.load_map` (YAML, PNG, map_server's rule);
- ``trace_s``: :func:`fuzzy_gym.trace.trace_obstacles` on it (outline, specks, simplification,
  holes cut away);
- ``load_scenario_s``: :func:`fuzzy_gym.load_scenario` of the scenario file: the two above and
  the scenario's checks (polygons, start and goal in free cells and clear of the obstacles);
- ``from_scenario_s``: :meth:`fuzzy_gym.FuzzyPlanner.from_scenario` on that scenario;
- ``total_s``: ``load_scenario_s + from_scenario_s``, the target (<= 2 s on 2 cores).

The bundled ``office`` and ``warehouse`` scenarios are timed beside it (not judged).

    fuzzy-gym bench maps [--repeat 3] [--json PATH]
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents.bench import Log, check_int
from fuzzy_gym import FuzzyPlanner, bundled_scenario_path, load_scenario, map_drawing
from fuzzy_gym.occupancy import load_map
from fuzzy_gym.trace import trace_obstacles

__all__ = ["run", "build_times", "TARGET_S", "MAP_SIZE", "write_large_map"]

#: the target of ``total_s`` (seconds, 2 cores)
TARGET_S = 2.0
#: the framed map's width and height (m)
MAP_SIZE = (50.0, 30.0)
_SEED = 25  # the bundled office's


def write_large_map(folder: Path) -> Path:
    """The 50 x 30 m map's files in ``folder``; returns the scenario file's path (from the
    office's first route)."""
    drawing = map_drawing.draw("office", _SEED)
    canvas = map_drawing.framed(drawing.canvas, *MAP_SIZE)
    map_drawing.write_map(canvas, folder / "floor.yaml")
    res = canvas.resolution
    (rows, cols), (r0, c0) = canvas.occupied.shape, drawing.canvas.occupied.shape
    dx, dy = (cols - c0) // 2 * res, (rows - r0) // 2 * res
    (ax, ay), (bx, by) = (drawing.places[k] for k in drawing.pairs[0])
    scenario = folder / "floor_scenario.yaml"
    scenario.write_text(f"name: floor_50x30\nmap: floor.yaml\nrobot:\n  radius: 0.2\n"
                        f"  start: [{ax + dx:.2f}, {ay + dy:.2f}, 0.0]\n"
                        f"goal: [{bx + dx:.2f}, {by + dy:.2f}]\n")
    return scenario


def _fastest(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """``(seconds, result)`` of the fastest of ``repeat`` calls, after an untimed one."""
    out = fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def build_times(scenario_file: str | Path, repeat: int = 3) -> dict[str, Any]:
    """The timed parts of the module doc for one map scenario file."""
    scenario = load_scenario(str(scenario_file))
    occ_path = scenario.map.path
    load_s, occ = _fastest(lambda: load_map(occ_path), repeat)
    trace_s, polygons = _fastest(lambda: trace_obstacles(occ), repeat)
    scen_s, scenario = _fastest(lambda: load_scenario(str(scenario_file)), repeat)
    build_s, _ = _fastest(lambda: FuzzyPlanner.from_scenario(scenario), repeat)
    rows, cols = occ.occupied.shape
    return {"name": scenario.name, "cells": [rows, cols], "resolution": occ.resolution,
            "obstacles": len(polygons), "vertices": int(sum(len(p) for p in polygons)),
            "load_map_s": load_s, "trace_s": trace_s, "load_scenario_s": scen_s,
            "from_scenario_s": build_s, "total_s": scen_s + build_s}


def _line(t: dict[str, Any]) -> str:
    rows, cols = t["cells"]
    return (f"  {t['name']}: {cols} x {rows} cells, {t['obstacles']} obstacles "
            f"({t['vertices']} vertices): load_map {t['load_map_s']:.3f} s, trace "
            f"{t['trace_s']:.3f} s, load_scenario {t['load_scenario_s']:.3f} s, from_scenario "
            f"{t['from_scenario_s']:.3f} s, load_scenario + from_scenario {t['total_s']:.3f} s")


def run(*, repeat: int = 3, log: Log = print) -> dict[str, Any]:
    """The module doc's figures: ``{"benchmark", "repeat", "large", "bundled", "target_s",
    "passed"}``."""
    repeat = check_int("repeat", repeat)
    with tempfile.TemporaryDirectory(prefix="fuzzy_gym_map_") as folder:
        log(f"a {MAP_SIZE[0]:g} x {MAP_SIZE[1]:g} m map at 5 cm (the office floor framed by "
            f"unknown space), fastest of {repeat}:")
        large = build_times(write_large_map(Path(folder)), repeat)
        log(_line(large))
    passed = large["total_s"] <= TARGET_S
    log(f"  target: load_scenario + from_scenario <= {TARGET_S:g} s: "
        f"{'pass' if passed else 'MISS'}")
    log("bundled maps (not judged):")
    bundled = []
    for name in ("office", "warehouse"):
        bundled.append(build_times(bundled_scenario_path(name), repeat))
        log(_line(bundled[-1]))
    return {"benchmark": "maps", "repeat": repeat, "large": large, "bundled": bundled,
            "target_s": TARGET_S, "passed": passed}
