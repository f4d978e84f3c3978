"""Subcommands of ``fuzzy-gym`` beyond ``validate``.

Each ``_add_*`` function adds one subparser; the work is imported lazily in
the handler so ``fuzzy-gym validate`` stays fast. Handlers raise
``fuzzy_gym.cli.UsageError`` (or ``ScenarioError``) for user errors.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    for add in (_add_bench,):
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
