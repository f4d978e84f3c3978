"""``fuzzy-gym plot`` and ``fuzzy-gym reproduce``: their argument checks and messages.

``plot WHAT --scenario S --out PNG`` draws one figure of :mod:`fuzzy_gym.plots`
(``membership``, ``surfaces``, ``graph``, ``field``) or, for ``trajectories``,
runs each ``--agent`` once and draws the paths over the map
(:func:`agents.plots.plot_trajectories`); ``reproduce OUTDIR`` runs
:func:`agents.reproduce.reproduce`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from agents.cli import UsageError, check_distinct_outputs, check_output_dir, check_output_file
from agents.plots import plot_trajectories
from agents.registry import check_agent_name
from agents.reproduce import reproduce
from fuzzy_gym import plots
from fuzzy_gym.scenario import load_scenario

__all__ = ["run_plot", "run_reproduce"]


def run_plot(args) -> int:
    if args.scenario is None:
        raise UsageError("plot: --scenario is required")
    if args.out is None:
        raise UsageError("plot: --out is required")
    if Path(args.out).suffix.lower() != ".png":
        raise UsageError(f"--out: expected a .png file, got {args.out}")
    check_output_file("--out", args.out)
    scenario = load_scenario(args.scenario)  # ScenarioError -> one line, exit 2
    check_distinct_outputs({"--out": args.out},
                           [scenario.source, *(scenario.map.files() if scenario.map else [])])
    if args.what == "trajectories":
        agents = list(dict.fromkeys(args.agent or ["fuzzy"]))
        for name in agents:
            try:
                check_agent_name(name)
            except ValueError as exc:
                raise UsageError(str(exc)) from None
        plot_trajectories(scenario, agents, seed=args.seed, path=args.out)
    else:
        if args.agent:
            raise UsageError(f"--agent: only for 'plot trajectories', not {args.what!r}")
        fn = {
            "membership": plots.plot_membership,
            "surfaces": plots.plot_surfaces,
            "graph": plots.plot_graph,
            "field": plots.plot_field,
        }[args.what]
        fn(scenario, path=args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def run_reproduce(args) -> int:
    check_output_dir("reproduce", args.outdir)
    out = Path(args.outdir)
    t0 = time.perf_counter()
    reproduce(out, progress=not args.no_progress, log=sys.stderr)
    print(f"reproduce: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
