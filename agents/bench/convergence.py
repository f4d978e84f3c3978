"""Global convergence of the fuzzy field: the share of free grid cells from which it reaches the goal.

For each map, :func:`fuzzy_gym.fuzzy.convergence.convergence_map` integrates
the reference velocity of eq. 17 for the robot's centre (among the obstacles
inflated by its radius) from the centre of every
free cell of a ``--spacing`` grid (all starts at once, ``--step`` metres per
iteration) and sorts the starts into reached, collided (left the free space)
and stalled. Maps: every bundled scenario, plus ``--generated N`` maps of
:func:`fuzzy_gym.generate_scenario` (seeds 0..N-1, ``--obstacles`` each); or, with
``--hunt N``, the stall hunter's N maps of adversarial families
(:mod:`agents.bench.hunt`, :mod:`agents.bench.families`). ``--guide-floor 0``
runs the rules' field alone, without the guide's floor.

``--workers W`` spreads the maps over W processes; ``--threads N`` gives the field kernel N
threads in each.

    fuzzy-gym bench convergence [--spacing 0.5] [--generated 10] [--workers 2] [--json PATH]
    python benchmarks/bench_convergence.py
"""

from __future__ import annotations

import argparse
import multiprocessing
import platform
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from agents.bench import write_json

__all__ = ["main", "map_row"]


def map_row(label: str, scenario, spacing: float, step: float, threads: int = 1,
            params: dict | None = None) -> dict[str, Any]:
    """The convergence figures of one map (its planner built here with keywords ``params``), as
    one JSON row."""
    from fuzzy_gym import FuzzyPlanner
    from fuzzy_gym.fuzzy.convergence import convergence_map

    t0 = time.perf_counter()
    report = convergence_map(FuzzyPlanner.from_scenario(scenario, **(params or {})), scenario, spacing=spacing, step=step,
                             threads=threads)
    seconds = time.perf_counter() - t0
    stalls = report.ends[report.stalled]
    return {"map": label, "starts": len(report.starts), "reached_fraction": report.fraction,
            "collided": int(report.collided.sum()), "stalled": int(report.stalled.sum()),
            "stall_points": np.round(stalls, 3).tolist(), "seconds": seconds}


def _map_row(args) -> dict[str, Any]:
    return map_row(*args)


def _hunt_row(args) -> dict[str, Any]:
    from agents.bench.hunt import hunt_row

    return hunt_row(*args)


def _results(fn, jobs, workers: int):
    """``fn`` over ``jobs`` in order, in this process or in ``workers`` forked ones."""
    if workers == 1:
        yield from map(fn, jobs)
        return
    # forked before any kernel runs, so no thread pool is copied into the workers
    ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        yield from pool.map(fn, jobs)


def _write_figures(args, benchmark: str, wall: float, rows: list[dict[str, Any]]) -> None:
    """The run's settings and per-map rows as JSON, where ``--json`` asks for them."""
    if args.json:
        write_json(args.json, {"benchmark": benchmark, "spacing": args.spacing, "step": args.step,
                               "planner_params": args.params, "threads": args.threads, "workers": args.workers,
                               "wall_s": wall, "python": platform.python_version(), "numpy": np.__version__,
                               "maps": rows})


def _hunt(args) -> int:
    from agents.bench.families import FAMILIES

    jobs = [(FAMILIES[i % len(FAMILIES)], i // len(FAMILIES), args.spacing, args.step, args.threads, args.params)
            for i in range(args.hunt)]
    print(f"stall hunt: {args.hunt} maps of {len(FAMILIES)} families, {args.spacing} m grid, {args.step} m steps")
    t_start = time.perf_counter()
    rows = []
    for row in _results(_hunt_row, jobs, args.workers):
        rows.append(row)
        for f in row["failures"][:3]:
            w = " ".join(f"{k} {v:.3f}" for k, v in f["weights"].items())
            print(f"  {row['map']:18s} {f['kind']:8s} start ({f['start'][0]:.2f}, {f['start'][1]:.2f}) "
                  f"end ({f['end'][0]:.2f}, {f['end'][1]:.2f}) |v| {f['speed']:.3f}  {w}", flush=True)
        if len(row["failures"]) > 3:
            print(f"  {row['map']:18s} ... {len(row['failures']) - 3} more", flush=True)
    wall = time.perf_counter() - t_start
    print(f"{'family':16s} {'maps':>5s} {'starts':>8s} {'reached':>8s} {'sink':>5s} {'cycle':>6s} "
          f"{'collided':>9s} {'s/map':>6s}")
    for fam in [*FAMILIES, "all"]:
        fr = [r for r in rows if fam in ("all", r["family"])]
        if not fr:
            continue
        starts = sum(r["starts"] for r in fr)
        reached = sum(r["reached_fraction"] * r["starts"] for r in fr)
        print(f"{fam:16s} {len(fr):5d} {starts:8d} {100 * reached / max(starts, 1):7.2f}% "
              f"{sum(r['sink'] for r in fr):5d} {sum(r['cycle'] for r in fr):6d} "
              f"{sum(r['collided'] for r in fr):9d} {np.mean([r['seconds'] for r in fr]):6.2f}")
    print(f"({wall:.1f} s wall, {args.workers} worker{'s' if args.workers > 1 else ''})")
    if args.plot:
        from agents.bench.hunt import plot_worst

        plot_worst(rows, args.plot, args.params)
    _write_figures(args, "convergence-hunt", wall, rows)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench convergence", description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.5, help="grid spacing of the starts (m, default 0.5)")
    parser.add_argument("--step", type=float, default=0.1, help="integration step (m, default 0.1)")
    parser.add_argument("--scenario", action="append", metavar="NAME",
                        help="a bundled name or a file (repeatable; default: every bundled scenario)")
    parser.add_argument("--generated", type=int, default=0, metavar="N", help="also N generated maps")
    parser.add_argument("--obstacles", type=int, default=None, help="obstacles per generated map (default 10)")
    parser.add_argument("--threads", type=int, default=1,
                        help="threads of the field kernel (default 1: the calling thread only)")
    parser.add_argument("--workers", type=int, default=1, help="processes the maps are spread over (default 1)")
    parser.add_argument("--hunt", type=int, default=0, metavar="N",
                        help="instead: the stall hunter on N maps of the adversarial families "
                             "(agents.bench.families), in turn, seeds from 0")
    parser.add_argument("--plot", metavar="PATH", help="with --hunt: draw the worst map and its stalls")
    parser.add_argument("--guide-floor", type=float, default=None, metavar="F",
                        help="the planner's guide_floor (default: its default; 0: the rules' field alone)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON ('-' for stdout)")
    args = parser.parse_args(argv)
    for name in ("threads", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name}: must be >= 1, got {getattr(args, name)}")
    for name in ("spacing", "step"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name}: must be positive, got {getattr(args, name)}")
    if args.hunt and args.obstacles is not None:
        parser.error("--obstacles: not with --hunt (each family draws its own)")
    args.obstacles = 10 if args.obstacles is None else args.obstacles
    if args.generated < 0 or args.obstacles < 0:
        parser.error("--generated and --obstacles: must be >= 0")
    params = {}
    if args.guide_floor is not None:
        from fuzzy_gym.fuzzy.control_law import FuzzyParams

        try:
            FuzzyParams(guide_floor=args.guide_floor)
        except ValueError as exc:
            parser.error(f"--guide-floor: {exc}")
        params["guide_floor"] = args.guide_floor
    args.params = params
    if args.hunt < 0:
        parser.error(f"--hunt: must be >= 0, got {args.hunt}")
    if args.plot and not args.hunt:
        parser.error("--plot: only with --hunt")
    if args.plot and not args.plot.lower().endswith(".png"):
        parser.error(f"--plot: expected a .png path, got {args.plot}")
    if args.hunt and (args.scenario or args.generated):
        parser.error("--hunt: runs the hunted maps only (leave out --scenario and --generated)")
    if args.hunt:
        return _hunt(args)

    from fuzzy_gym import generate_scenario, load_scenario
    from fuzzy_gym.scenario import ScenarioError, bundled_scenarios

    try:
        maps = [load_scenario(s) for s in (args.scenario or bundled_scenarios())]
    except ScenarioError as exc:
        parser.error(f"--scenario: {exc}")
    labels = [m.name for m in maps] + [f"generated_{args.obstacles}-s{seed}" for seed in range(args.generated)]
    try:
        maps += [generate_scenario(seed, n_obstacles=args.obstacles) for seed in range(args.generated)]
    except ValueError as exc:  # e.g. more obstacles than fit in the arena
        parser.error(f"--obstacles: {exc}")

    print(f"global convergence, robot centre among inflated obstacles, {args.spacing} m grid, {args.step} m steps "
          f"(python {platform.python_version()}, numpy {np.__version__})")
    print(f"{'map':22s} {'starts':>7s} {'reached':>8s} {'collided':>9s} {'stalled':>8s} {'s':>6s}  stall points")
    rows: list[dict[str, Any]] = []
    jobs = [(label, s, args.spacing, args.step, args.threads, args.params)
            for label, s in zip(labels, maps, strict=True)]
    t_start = time.perf_counter()
    for row in _results(_map_row, jobs, args.workers):
        rows.append(row)
        stalls = row["stall_points"]
        where = " ".join(f"({x:.2f}, {y:.2f})" for x, y in stalls[:4]) + (" ..." if len(stalls) > 4 else "")
        share = f"{100 * row['reached_fraction']:7.2f}%" if row["starts"] else "      -"
        print(f"{row['map']:22s} {row['starts']:7d} {share} {row['collided']:9d} "
              f"{row['stalled']:8d} {row['seconds']:6.1f}  {where}", flush=True)
    wall = time.perf_counter() - t_start
    total = sum(r["starts"] for r in rows)
    reached = sum(r["reached_fraction"] * r["starts"] for r in rows)
    print(f"{'all':22s} {total:7d} {100 * reached / max(total, 1):7.2f}%  ({wall:.1f} s wall, "
          f"{args.workers} worker{'s' if args.workers > 1 else ''})")
    _write_figures(args, "convergence", wall, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
