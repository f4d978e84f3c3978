"""Global convergence of the fuzzy field: the share of free grid cells from which it reaches the goal.

For each map, :func:`fuzzy_gym.fuzzy.convergence.convergence_map` integrates
the reference velocity of eq. 17 for the robot's centre (among the obstacles
inflated by its radius) from the centre of every
free cell of a ``--spacing`` grid (all starts at once, ``--step`` metres per
iteration) and sorts the starts into reached, collided (left the free space)
and stalled. Maps: every bundled scenario, plus ``--generated N`` maps of
:func:`fuzzy_gym.generate_scenario` (seeds 0..N-1, ``--obstacles`` each).

    fuzzy-gym bench convergence [--spacing 0.5] [--generated 10] [--json PATH]
    python benchmarks/bench_convergence.py
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from fuzzy_gym.bench import write_json

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench convergence", description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.5, help="grid spacing of the starts (m, default 0.5)")
    parser.add_argument("--step", type=float, default=0.1, help="integration step (m, default 0.1)")
    parser.add_argument("--scenario", action="append", metavar="NAME",
                        help="a bundled name or a file (repeatable; default: every bundled scenario)")
    parser.add_argument("--generated", type=int, default=0, metavar="N", help="also N generated maps")
    parser.add_argument("--obstacles", type=int, default=10, help="obstacles per generated map (default 10)")
    parser.add_argument("--threads", type=int, default=1,
                        help="threads of the field kernel (default 1: the calling thread only)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON ('-' for stdout)")
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error(f"--threads: must be >= 1, got {args.threads}")
    for name in ("spacing", "step"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name}: must be positive, got {getattr(args, name)}")
    if args.generated < 0 or args.obstacles < 0:
        parser.error("--generated and --obstacles: must be >= 0")

    from fuzzy_gym import FuzzyPlanner, generate_scenario, load_scenario
    from fuzzy_gym.fuzzy.convergence import convergence_map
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
    for label, s in zip(labels, maps, strict=True):
        t0 = time.perf_counter()
        report = convergence_map(FuzzyPlanner.from_scenario(s), s, spacing=args.spacing, step=args.step,
                                 threads=args.threads)
        seconds = time.perf_counter() - t0
        stalls = report.ends[report.stalled]
        row = {"map": label, "starts": len(report.starts), "reached_fraction": report.fraction,
               "collided": int(report.collided.sum()), "stalled": int(report.stalled.sum()),
               "stall_points": np.round(stalls, 3).tolist(), "seconds": seconds}
        rows.append(row)
        where = " ".join(f"({x:.2f}, {y:.2f})" for x, y in stalls[:4]) + (" ..." if len(stalls) > 4 else "")
        share = f"{100 * report.fraction:7.2f}%" if row["starts"] else "      -"
        print(f"{label:22s} {row['starts']:7d} {share} {row['collided']:9d} "
              f"{row['stalled']:8d} {seconds:6.1f}  {where}")
    total = sum(r["starts"] for r in rows)
    reached = sum(r["reached_fraction"] * r["starts"] for r in rows)
    print(f"{'all':22s} {total:7d} {100 * reached / max(total, 1):7.2f}%")
    if args.json:
        write_json(args.json, {"benchmark": "convergence", "spacing": args.spacing, "step": args.step,
                               "threads": args.threads,
                               "python": platform.python_version(), "numpy": np.__version__, "maps": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
