"""Subcommands of ``fuzzy-gym`` beyond ``validate``.

Each ``_add_*`` function adds one subparser. Handlers raise
``agents.cli.UsageError`` (or ``ScenarioError``) for user errors.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import tempfile
from pathlib import Path

import gymnasium as gym

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.cli import (
    UsageError,
    check_distinct_outputs,
    check_output_file,
    evaluate,
    maps,
    plot,
    seed_arg,
)
from agents.cli import bench as benchmarks
from agents.cli import train as training
from agents.evaluate import run_episode
from agents.plots import plot_episodes
from agents.registry import agent_reads_map, make_agent
from agents.reproduce import PLOTS
from fuzzy_gym.files import shown
from fuzzy_gym.scenario import load_scenario


def register(sub: argparse._SubParsersAction) -> None:
    for add in (
        _add_bench,
        _add_demo,
        _add_evaluate,
        _add_plot,
        _add_reproduce,
    ):
        add(sub)
    training.register(sub)  # train, compare, study
    maps.register(sub)  # import-map


def _add_bench(sub) -> None:
    benchmarks.register(sub)  # bench env, planner, train, convergence, limits


def _add_demo(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="run one episode of the fuzzy planner and save a PNG of its trajectory",
        description="Run one episode of an agent (default: the paper's fuzzy planner) on a "
        "scenario, print its metrics and write a PNG of the trajectory over the obstacles.",
    )
    p.add_argument(
        "--scenario", default="default", metavar="FILE", help="scenario file or bundled name"
    )
    p.add_argument(
        "--agent", default="fuzzy", metavar="NAME",
        help="fuzzy, apf, oracle, random or sb3:PATH.zip"
    )
    p.add_argument("--out", default="demo.png", metavar="PATH", help="the PNG to write")
    p.add_argument("--seed", type=seed_arg, default=0, metavar="S", help="episode seed")
    p.add_argument(
        "--max-steps", type=int, default=None, metavar="N", help="override the scenario's max_steps"
    )
    _add_knowledge(p)
    p.set_defaults(func=_run_demo)


def _run_demo(args) -> int:
    check_output_file("--out", args.out)
    out = Path(os.path.realpath(args.out))  # a symlink is written through
    parent = out.parent
    if Path(args.out).suffix.lower() != ".png":
        raise UsageError(f"--out: expected a .png file, got {args.out}")
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError(f"--max-steps: must be >= 1, got {shown(args.max_steps)}")
    scenario = load_scenario(args.scenario)  # ScenarioError -> one line, exit 2
    check_distinct_outputs({"--out": args.out},
                           [scenario.source, *(scenario.map.files() if scenario.map else [])])
    if args.max_steps is not None:
        scenario = dataclasses.replace(scenario, max_steps=int(args.max_steps))
    try:
        env = gym.make("FuzzyNav-v0", scenario=scenario)
    except ValueError as exc:  # a scenario the env refuses (e.g. a robot too small for its physics)
        raise UsageError(str(exc)) from None
    try:
        env.reset(seed=args.seed)
        try:
            kw = {"knowledge": args.knowledge} if agent_reads_map(args.agent) else {}
            agent = make_agent(args.agent, env, **kw)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        record = run_episode(env, agent, args.seed, keep_trajectory=True)
    finally:
        env.close()
    traj = record.pop("trajectory")
    found = record.pop("discoveries")
    record["agent"] = args.agent

    tmp = tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.")
    try:
        result = {"episodes": [record], "trajectories": [traj], "discoveries": [found]}
        (png,) = plot_episodes(result, [scenario], [args.agent], 1, tmp)
        os.replace(png, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def fmt(x, spec=".2f", unit=""):
        return "-" if x is None else f"{x:{spec}}{unit}"

    outcome = (
        "reached the goal"
        if record["success"]
        else ("collision" if record["collision"] else "timeout")
    )
    print(f"scenario        {scenario.name} ({len(scenario.obstacles)} obstacles)")
    print(f"agent           {args.agent} (seed {args.seed})")
    print(f"success         {record['success']} ({outcome})")
    print(f"path length     {fmt(record['path_length'], unit=' m')}")
    print(f"optimal length  {fmt(record['optimal_length'], unit=' m')}")
    print(f"path ratio      {fmt(record['path_ratio'], '.3f')}")
    print(f"steps           {record['steps']} ({fmt(record['time_s'], '.1f', ' s')} simulated)")
    print(f"min clearance   {fmt(record['min_clearance'], '.3f', ' m')}")
    print(f"planner         {fmt(record['planner_us_per_step'], '.0f', ' us/step')}")
    if record["obstacles_added"] is not None:
        how = "became known (lidar)" if record["knowledge"] == "seen" else "appeared (events)"
        print(f"obstacles added {record['obstacles_added']} {how}, longest update "
              f"{fmt(record['replan_ms_max'], '.1f', ' ms')}")
    print(f"wrote {out}")
    return 0


def _add_evaluate(sub) -> None:
    p = sub.add_parser(
        "evaluate",
        help="run agents on scenarios and report success, path ratio, SPL, clearance, timing",
        description="Run every agent on every scenario for N episodes (seeds S, S+1, ...).",
    )
    p.add_argument(
        "--scenario",
        action="append",
        default=[],
        metavar="FILE",
        help="scenario file or bundled name (repeatable)",
    )
    p.add_argument(
        "--suite",
        action="append",
        default=[],
        metavar="NAME",
        help="configs/suites/NAME.yaml (repeatable)",
    )
    p.add_argument(
        "--generated",
        type=int,
        default=None,
        metavar="N",
        help="N procedural maps, map i from seed S+i",
    )
    p.add_argument(
        "--agent",
        action="append",
        default=[],
        metavar="NAME",
        help="fuzzy, apf, oracle, random or sb3:PATH.zip (repeatable)",
    )
    p.add_argument(
        "--episodes", type=int, default=1, metavar="N", help="episodes per scenario and agent"
    )
    p.add_argument(
        "--seed", type=seed_arg, default=0, metavar="S",
        help="seed of episode 0 (and of --generated)"
    )
    p.add_argument("--workers", type=int, default=1, metavar="K", help="worker processes")
    p.add_argument(
        "--json", default=None, metavar="PATH", help="write the results as JSON ('-': stdout)"
    )
    p.add_argument("--csv", default=None, metavar="PATH", help="write one row per episode as CSV")
    p.add_argument(
        "--plot", default=None, metavar="DIR", help="one trajectory PNG per scenario and episode"
    )
    p.add_argument(
        "--max-steps", type=int, default=None, metavar="N", help="override the scenarios' max_steps"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_knowledge(p)
    p.set_defaults(func=_run_evaluate)


def _add_knowledge(p) -> None:
    p.add_argument("--knowledge", choices=["full", "seen"], default="full",
                   help="what fuzzy, apf and oracle plan with: every obstacle present now "
                        "(full, the default), or only those their lidar has hit so far (seen)")


def _run_evaluate(args) -> int:
    return evaluate.run(args)


def _add_plot(sub) -> None:
    p = sub.add_parser(
        "plot",
        help="draw a figure of the paper for a scenario "
        "(membership, surfaces, graph, field, trajectories)",
        description="Draw one figure for a scenario; 'trajectories' runs each --agent once.",
    )
    p.add_argument("what", choices=PLOTS, help="which figure")
    p.add_argument("--scenario", default=None, metavar="FILE", help="scenario file or bundled name")
    p.add_argument("--out", default=None, metavar="PNG", help="PNG file to write")
    p.add_argument(
        "--agent",
        action="append",
        default=[],
        metavar="NAME",
        help="for trajectories: fuzzy, apf, oracle, random or sb3:PATH.zip "
        "(repeatable; default fuzzy)",
    )
    p.add_argument("--seed", type=seed_arg, default=0, metavar="S",
                   help="episode seed (trajectories)")
    p.set_defaults(func=_run_plot)


def _run_plot(args) -> int:
    return plot.run_plot(args)


def _add_reproduce(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="write the paper's figures (2, 5, 8, 9) and a fuzzy/APF/oracle results table",
        description="Write fig2_membership.png, fig5_surfaces.png, fig8_fuzzy_graph.png, "
        "fig9_trajectories.png, field_u_trap.png and results.md into OUTDIR.",
    )
    p.add_argument("outdir", metavar="OUTDIR", help="output directory (created)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_reproduce)


def _run_reproduce(args) -> int:
    return plot.run_reproduce(args)
