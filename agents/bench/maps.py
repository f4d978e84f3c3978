"""Occupancy grids at building scale: reading, tracing and the planner's build.

A floor of 50 m x 30 m at 5 cm (1,000 x 600 cells, drawn here from a seed): offices with
doors along one side, racks a few degrees askew, round posts, scanner speckle and a strip of
unknown space. It is written as a map YAML beside a binary PGM and timed through the library:
``load_map`` (the image read and thresholded), ``trace_obstacles`` (the polygons),
``load_scenario`` of a scenario with ``map:`` (both, plus the scenario's checks) and
``FuzzyPlanner.from_scenario``; the target is load + trace + planner build within 2 s on 2
cores. Each is the median of ``repeat`` runs, after a warm-up that loads the compiled kernels.
Beside it (not judged): ``load_scenario`` and ``FuzzyPlanner.from_scenario`` of the bundled
``office`` and ``warehouse`` map scenarios (``bundled``).

    fuzzy-gym bench maps [--repeat N] [--json PATH]
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, box

from agents.bench import Log, check_int

__all__ = ["run", "floor_grid", "TARGET_S"]

TARGET_S = 2.0  # load + trace + planner build of the 1,000 x 600 floor
RES, COLS, ROWS = 0.05, 1000, 600


def floor_grid(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(occupied, unknown)`` ``bool (ROWS, COLS)`` of the benchmark's floor, row 0 at the
    bottom (module docstring)."""
    w, h = COLS * RES, ROWS * RES
    rng = np.random.default_rng(seed)
    parts = [box(0, 0, w, h).difference(box(0.2, 0.2, w - 0.2, h - 0.2))]
    for x in np.arange(5.0, w, 5.0):  # offices 5 m wide along the top, a door each
        parts.append(box(x, 20, x + 0.15, h).difference(box(x - 1, 24, x + 1, 25)))
    doors = shapely.union_all([box(x + 2, 19, x + 3, 21) for x in np.arange(0.0, w, 5.0)])
    parts.append(box(0, 20, w, 20.15).difference(doors))
    for x in np.arange(3.0, w - 3, 3.0):  # racks, a few degrees askew
        for y0 in (2.0, 11.0):
            parts.append(affinity.rotate(box(x, y0, x + 0.8, y0 + 6.5),
                                         float(rng.uniform(-3, 3))))
    parts += [Point(float(x), 9.3).buffer(0.2) for x in np.arange(4.5, w - 3, 6.0)]
    x = (np.arange(COLS) + 0.5) * RES
    y = (np.arange(ROWS) + 0.5) * RES
    X, Y = np.meshgrid(x, y)
    occupied = shapely.contains_xy(shapely.union_all(parts), X, Y)
    occupied |= rng.random(occupied.shape) < 0.001
    unknown = shapely.contains_xy(box(40, 0.2, 49.8, 1.5), X, Y) & ~occupied
    return occupied, unknown


def _write(folder: Path, seed: int) -> Path:
    occupied, unknown = floor_grid(seed)
    img = np.full(occupied.shape, 254, dtype=np.uint8)
    img[unknown], img[occupied] = 205, 0
    (folder / "floor.pgm").write_bytes(f"P5\n{COLS} {ROWS}\n255\n".encode()
                                       + img[::-1].tobytes())
    (folder / "floor.yaml").write_text("image: floor.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    scenario = folder / "scenario.yaml"
    scenario.write_text("name: floor\nmap: floor.yaml\nrobot: {radius: 0.25, start: [1.5, 1.0, "
                        "0.0]}\ngoal: [47.5, 27.0]\n")
    return scenario


def run(*, repeat: int = 3, log: Log = print) -> dict:
    """The figures of the module docstring: seconds of each stage (medians), the map's size."""
    from fuzzy_gym import FuzzyPlanner, load_scenario
    from fuzzy_gym.occupancy import load_map
    from fuzzy_gym.trace import trace_obstacles

    repeat = check_int("repeat", repeat)
    warm = load_scenario("u_trap")
    FuzzyPlanner.from_scenario(warm).velocity(warm.start_xy)  # imports, compiled kernels
    runs: dict[str, list[float]] = {"load_map": [], "trace": [], "load_scenario": [],
                                    "planner_build": []}
    with tempfile.TemporaryDirectory(prefix="fuzzy-gym-bench-maps.") as tmp:
        path = _write(Path(tmp), 0)
        for _ in range(repeat):
            t0 = time.perf_counter()
            occ = load_map(path.parent / "floor.yaml")
            t1 = time.perf_counter()
            trace_obstacles(occ)
            t2 = time.perf_counter()
            scenario = load_scenario(path)
            t3 = time.perf_counter()
            FuzzyPlanner.from_scenario(scenario)
            t4 = time.perf_counter()
            for key, dt in zip(runs, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                runs[key].append(dt)
    med = {k: float(statistics.median(v)) for k, v in runs.items()}
    total = med["load_scenario"] + med["planner_build"]
    figures = {
        "cells": [COLS, ROWS], "resolution": RES, "obstacles": len(scenario.obstacles),
        "vertices": int(sum(len(o) for o in scenario.obstacles)),
        **{f"{k}_s": v for k, v in med.items()},
        "load_trace_planner_s": total, "target_s": TARGET_S, "met": total <= TARGET_S,
        "runs": runs,
    }
    log(f"floor {COLS} x {ROWS} cells at {RES:g} m: {figures['obstacles']} obstacles, "
        f"{figures['vertices']} vertices")
    for k, v in med.items():
        log(f"  {k:<15} {v:7.3f} s")
    log(f"  load + trace + planner build {total:.3f} s (target {TARGET_S:g} s: "
        f"{'met' if figures['met'] else 'missed'})")
    figures["bundled"] = [_bundled(name, repeat, log) for name in ("office", "warehouse")]
    return figures


def _bundled(name: str, repeat: int, log: Log) -> dict:
    """Medians of ``load_scenario`` and ``from_scenario`` of the bundled map scenario ``name``."""
    from fuzzy_gym import FuzzyPlanner, load_scenario

    load, build = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        scenario = load_scenario(name)
        t1 = time.perf_counter()
        FuzzyPlanner.from_scenario(scenario)
        load.append(t1 - t0)
        build.append(time.perf_counter() - t1)
    out = {"name": name, "obstacles": len(scenario.obstacles),
           "vertices": int(sum(len(o) for o in scenario.obstacles)),
           "load_scenario_s": float(statistics.median(load)),
           "planner_build_s": float(statistics.median(build))}
    log(f"  bundled {name}: {out['obstacles']} obstacles, {out['vertices']} vertices: "
        f"load_scenario {out['load_scenario_s']:.3f} s, planner build "
        f"{out['planner_build_s']:.3f} s")
    return out
