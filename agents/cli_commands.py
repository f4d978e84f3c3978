"""Subcommands of ``fuzzy-gym`` beyond ``validate``.

Each ``_add_*`` function adds one subparser; the work is imported lazily in
the handler so ``fuzzy-gym validate`` stays fast. Handlers raise
``fuzzy_gym.cli.UsageError`` (or ``ScenarioError``) for user errors.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    for add in (_add_bench, _add_evaluate):
        add(sub)


def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its figures")
    p.add_argument("what", choices=["env"], help="which benchmark")
    p.add_argument("--steps", type=int, default=20000, help="steps per measurement")
    p.set_defaults(func=_run_bench)


def _run_bench(args) -> int:
    import importlib

    mod = importlib.import_module(f"fuzzy_gym.bench.{args.what}")
    return int(mod.main(["--steps", str(args.steps)]) or 0)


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
        "--seed", type=int, default=0, metavar="S", help="seed of episode 0 (and of --generated)"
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
    p.set_defaults(func=_run_evaluate)


def _run_evaluate(args) -> int:
    from agents.evaluate_cli import run

    return run(args)
