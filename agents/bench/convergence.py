"""Global convergence of the fuzzy field: the share of free grid starts that reach the goal.

For each map, :func:`fuzzy_gym.fuzzy.convergence.convergence_map` integrates
the reference velocity of eq. 17 for the robot's centre (among the obstacles
inflated by its radius) from the centre of every
free cell of a ``spacing`` grid (all starts at once, ``step`` metres per
iteration) and sorts the starts into reached, collided (left the free space)
and stalled. Maps: every bundled scenario (or the ``scenarios`` given, and those of the
``suites`` given: ``--suite maps`` for the occupancy-grid routes), plus ``generated``
maps of :func:`fuzzy_gym.generate_scenario` (seeds ``seed``..``seed + N - 1``, ``obstacles``
each); or, with ``hunt=N``, the stall hunter's N maps of adversarial families (seeds from
``seed``, each family in turn)
(:mod:`fuzzy_gym.fuzzy.hunt`, :mod:`fuzzy_gym.families`). ``guide_floor=0``
runs the rules' field alone, without the guide's floor.

``workers=W`` spreads the maps over W processes; ``threads=N`` gives the field kernel N
threads in each.

    fuzzy-gym bench convergence [--spacing 0.5] [--generated 10] [--workers 2] [--json PATH]
    fuzzy-gym bench convergence --hunt 330 [--workers 2] [--seed 0] [--plot worst.png]
"""

from __future__ import annotations

import multiprocessing
import platform
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from agents.bench import BenchError, Log, check_int, check_positive
from fuzzy_gym import FuzzyParams, FuzzyPlanner, generate_scenario, load_scenario
from fuzzy_gym.families import FAMILIES
from fuzzy_gym.fuzzy.convergence import convergence_map
from fuzzy_gym.fuzzy.hunt import hunt_row, plot_worst
from fuzzy_gym.kernels import warm_up
from fuzzy_gym.scenario import ScenarioError, bundled_scenarios

__all__ = ["run", "map_row"]


def map_row(label: str, scenario, spacing: float, step: float, threads: int = 1,
            params: dict | None = None) -> dict[str, Any]:
    """The convergence figures of one map (its planner built here with keywords ``params``), as
    one JSON row; ``seconds`` leaves the kernels' compilation out (warmed up first)."""
    warm_up()
    t0 = time.perf_counter()
    planner = FuzzyPlanner.from_scenario(scenario, **(params or {}))
    report = convergence_map(planner, scenario, spacing=spacing, step=step, threads=threads)
    seconds = time.perf_counter() - t0
    stalls = report.ends[report.stalled]
    return {"map": label, "starts": len(report.starts), "reached_fraction": report.fraction,
            "collided": int(report.collided.sum()), "stalled": int(report.stalled.sum()),
            "stall_points": np.round(stalls, 3).tolist(), "seconds": seconds}


def _map_row(args) -> dict[str, Any]:
    return map_row(*args)


def _hunt_row(args) -> dict[str, Any]:
    return hunt_row(*args)


def _results(fn, jobs, workers: int):
    """``fn`` over ``jobs`` in order, in this process or in ``workers`` forked ones."""
    if workers == 1:
        yield from map(fn, jobs)
        return
    # forked before any kernel runs, so no thread pool is copied into the workers
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        yield from pool.map(fn, jobs)


def _planner_params(guide_floor: float | None) -> dict[str, Any]:
    """The planner keywords of the run (``guide_floor`` checked by :class:`FuzzyParams`)."""
    if guide_floor is None:
        return {}
    try:
        FuzzyParams(guide_floor=guide_floor)
    except ValueError as exc:  # "guide_floor: must be a number in [0, 1] ..."
        raise BenchError(str(exc)) from None
    return {"guide_floor": guide_floor}


def _check_hunt(hunt: int, plot: str | None, scenarios, generated: int,
                obstacles: int | None) -> None:
    if plot is not None and not hunt:
        raise BenchError("plot: only with a hunt")
    if plot is not None and not str(plot).lower().endswith(".png"):
        raise BenchError(f"plot: expected a .png path, got {plot}")
    if hunt and obstacles is not None:
        raise BenchError("obstacles: not with a hunt (each family draws its own)")
    if hunt and (scenarios or generated):
        raise BenchError("hunt: runs the hunted maps only (no scenarios or generated maps with it)")


def run(*, spacing: float = 0.5, step: float = 0.1, scenarios: Sequence[Any] | None = None,
        generated: int = 0, obstacles: int | None = None, threads: int = 1, workers: int = 1,
        hunt: int = 0, plot: str | None = None, guide_floor: float | None = None,
        seed: int = 0, suites: Sequence[str] | None = None,
        log: Log = print) -> dict[str, Any]:
    """The convergence map of every map of the module doc, or (``hunt`` > 0) the stall hunt
    on ``hunt`` maps, its worst drawn to the PNG ``plot`` where given; returns the figures (the
    settings, ``wall_s`` and one ``maps`` row per map).

    ``scenarios``: bundled names, files, dicts or scenarios (default: every bundled one);
    ``obstacles``: per generated map (default 10); ``seed``: of the first generated or hunted
    map; ``suites``: names or files of suites whose scenarios join ``scenarios``."""
    spacing = check_positive("spacing", spacing)
    step = check_positive("step", step)
    threads = check_int("threads", threads)
    workers = check_int("workers", workers)
    hunt = check_int("hunt", hunt, least=0)
    generated = check_int("generated", generated, least=0)
    seed = check_int("seed", seed, least=0)
    if obstacles is not None:
        obstacles = check_int("obstacles", obstacles, least=0)
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    if suites:
        scenarios = [*(scenarios or []), *_suite_scenarios(suites)]
    _check_hunt(hunt, plot, scenarios, generated, obstacles)
    if seed and not (hunt or generated):
        raise BenchError("seed: only with a hunt or generated maps (the bundled ones have none)")
    params = _planner_params(guide_floor)
    settings = {"spacing": spacing, "step": step, "planner_params": params, "threads": threads,
                "workers": workers, "seed": seed}
    if hunt:
        rows, wall = _hunt(hunt, plot, settings, log)
    else:
        maps = _maps(scenarios, generated, 10 if obstacles is None else obstacles, seed)
        rows, wall = _convergence(maps, settings, log)
    return {"benchmark": "convergence-hunt" if hunt else "convergence", **settings,
            "wall_s": wall, "python": platform.python_version(), "numpy": np.__version__,
            "maps": rows}


def _suite_scenarios(suites: Sequence[str]) -> list[Any]:
    """The scenarios of the suites named (:func:`agents.suites.load_suite`)."""
    from agents.suites import SuiteError, load_suite

    if isinstance(suites, str):
        suites = [suites]
    try:
        return [sc for name in suites for sc in load_suite(name)]
    except (SuiteError, ScenarioError) as exc:
        raise BenchError(f"suites: {exc}") from None


def _maps(scenarios, generated: int, obstacles: int, seed: int) -> list[tuple[str, Any]]:
    """``(label, scenario)`` of every map of the run: ``scenarios`` loaded, then the
    generated ones (seeds from ``seed``)."""
    try:
        maps = [load_scenario(s) for s in (scenarios or bundled_scenarios())]
    except ScenarioError as exc:
        raise BenchError(f"scenarios: {exc}") from None
    out = [(m.name, m) for m in maps]
    try:
        out += [(f"generated_{obstacles}-s{k}", generate_scenario(k, n_obstacles=obstacles))
                for k in range(seed, seed + generated)]
    except ValueError as exc:  # e.g. more obstacles than fit in the arena
        raise BenchError(f"obstacles: {exc}") from None
    return out


def _workers(workers: int) -> str:
    return f"{workers} worker{'s' if workers > 1 else ''}"


def _convergence(maps: list[tuple[str, Any]], settings: dict[str, Any],
                 log: Log) -> tuple[list[dict[str, Any]], float]:
    """The convergence map of each of ``maps``, one line each and a total: the rows and the
    wall time."""
    spacing, step = settings["spacing"], settings["step"]
    log(f"global convergence, robot centre among inflated obstacles, {spacing} m grid, "
        f"{step} m steps (python {platform.python_version()}, numpy {np.__version__})")
    log(f"{'map':22s} {'starts':>7s} {'reached':>8s} {'collided':>9s} {'stalled':>8s} {'s':>6s}  "
        "stall points")
    rows: list[dict[str, Any]] = []
    jobs = [(label, s, spacing, step, settings["threads"], settings["planner_params"])
            for label, s in maps]
    t_start = time.perf_counter()
    for row in _results(_map_row, jobs, settings["workers"]):
        rows.append(row)
        stalls = row["stall_points"]
        where = " ".join(f"({x:.2f}, {y:.2f})" for x, y in stalls[:4])
        where += " ..." if len(stalls) > 4 else ""
        share = f"{100 * row['reached_fraction']:7.2f}%" if row["starts"] else "      -"
        log(f"{row['map']:22s} {row['starts']:7d} {share} {row['collided']:9d} "
            f"{row['stalled']:8d} {row['seconds']:6.1f}  {where}")
    wall = time.perf_counter() - t_start
    total = sum(r["starts"] for r in rows)
    reached = sum(r["reached_fraction"] * r["starts"] for r in rows)
    log(f"{'all':22s} {total:7d} {100 * reached / max(total, 1):7.2f}%  ({wall:.1f} s wall, "
        f"{_workers(settings['workers'])})")
    return rows, wall


def _hunt(hunt: int, plot: str | None, settings: dict[str, Any],
          log: Log) -> tuple[list[dict[str, Any]], float]:
    """The stall hunt on ``hunt`` maps, the families in turn: its first failures per map, a
    table per family, the worst map drawn to ``plot``; the rows and the wall time."""
    spacing, step, params = settings["spacing"], settings["step"], settings["planner_params"]
    first = settings["seed"]
    jobs = [(FAMILIES[i % len(FAMILIES)], first + i // len(FAMILIES), spacing, step,
             settings["threads"], params) for i in range(hunt)]
    log(f"stall hunt: {hunt} maps of {len(FAMILIES)} families (seeds from {first}), {spacing} m "
        f"grid, {step} m steps")
    t_start = time.perf_counter()
    rows = []
    for row in _results(_hunt_row, jobs, settings["workers"]):
        rows.append(row)
        for f in row["failures"][:3]:
            w = " ".join(f"{k} {v:.3f}" for k, v in f["weights"].items())
            log(f"  {row['map']:18s} {f['kind']:8s} start ({f['start'][0]:.2f}, "
                f"{f['start'][1]:.2f}) end ({f['end'][0]:.2f}, {f['end'][1]:.2f}) "
                f"|v| {f['speed']:.3f}  {w}")
        if len(row["failures"]) > 3:
            log(f"  {row['map']:18s} ... {len(row['failures']) - 3} more")
    wall = time.perf_counter() - t_start
    _hunt_table(rows, FAMILIES, log)
    log(f"({wall:.1f} s wall, {_workers(settings['workers'])})")
    if plot is not None:
        plot_worst(rows, plot, params)
    return rows, wall


def _hunt_table(rows: list[dict[str, Any]], families: Sequence[str], log: Log) -> None:
    """One line per family of the hunt (and one for all): maps, starts, reached, failures."""
    log(f"{'family':16s} {'maps':>5s} {'starts':>8s} {'reached':>8s} {'sink':>5s} {'cycle':>6s} "
        f"{'collided':>9s} {'s/map':>6s}")
    for fam in [*families, "all"]:
        fr = [r for r in rows if fam in ("all", r["family"])]
        if not fr:
            continue
        starts = sum(r["starts"] for r in fr)
        reached = sum(r["reached_fraction"] * r["starts"] for r in fr)
        log(f"{fam:16s} {len(fr):5d} {starts:8d} {100 * reached / max(starts, 1):7.2f}% "
            f"{sum(r['sink'] for r in fr):5d} {sum(r['cycle'] for r in fr):6d} "
            f"{sum(r['collided'] for r in fr):9d} {np.mean([r['seconds'] for r in fr]):6.2f}")
