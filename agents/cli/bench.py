"""``fuzzy-gym bench WHAT``: the benchmarks' options, checks and one-line errors.

The work is the library's: ``run(...)`` of each module of :mod:`agents.bench`. It reports
its progress lines (printed here, flushed), returns its figures (written here as JSON,
``--json PATH``, ``-`` for stdout, checked before any work runs) and raises
:class:`agents.bench.BenchError` naming the parameter first (``steps: must be positive``),
which :func:`agents.cli.as_flag` turns into the option for the one ``error:`` line
(``--steps: must be positive``), exit 2. An option a benchmark does not take is refused by
its parser (``unrecognized arguments: --hunt 3``).

An option left out is not handed on: the library's default holds (the help says it).
"""

from __future__ import annotations

import argparse
import importlib
import json
from collections.abc import Callable
from typing import Any

from agents.bench import BenchError
from agents.bench.planner import SWEEP
from agents.cli import UsageError, as_flag, check_output_file, seed_arg
from agents.cli.evaluate import write_atomic

__all__ = ["BENCH_OPTIONS", "register", "run_bench", "write_json"]


def _number(flag: str, help_text: str, metavar: str = "N",
            kind: Callable[[str], Any] = int) -> tuple[str, dict[str, Any]]:
    return flag, {"type": kind, "metavar": metavar, "help": help_text}


_REPEAT = _number("--repeat", "timed runs per case, the median is printed (default 3)")

#: ``(name, help, options)`` of every benchmark: each option ``(flag, add_argument keywords)``
_BENCHMARKS = (
    ("env", "env steps/s through gym.make, random actions, default and generated maps", (
        _number("--steps", "timed steps per case (default 20000)"),
        _number("--warmup", "untimed steps before each case (default 500)"),
        _REPEAT,
    )),
    ("vector", "the native vector env's aggregate steps/s (N robots in one call) against "
     "SyncVectorEnv of the same N, FuzzyNav-v0 and FuzzyNav-Random-v0", (
        _number("--steps", "timed vector steps per run (default 1000; sync: a fifth)"),
        _number("--num-envs", "sub-envs (default 64)"),
        _number("--num-maps", "FuzzyNav-Random-v0's num_maps (default 256)"),
        _REPEAT,
        _number("--seed", "seed of the resets and actions (default 0)", "S", seed_arg),
    )),
    ("residual", "the batched residual (N planner commands with the safety rules in one "
     "call) against N single followers, the native vector env of FuzzyNav-Random-v0", (
        _number("--steps", "states timed (default 300)"),
        _number("--num-envs", "sub-envs (default 64)"),
        _number("--num-maps", "FuzzyNav-Random-v0's num_maps (default 64)"),
        _number("--repeat", "timed runs per case, interleaved, the fastest counts (default 3)"),
        _number("--seed", "seed of the resets and actions (default 0)", "S", seed_arg),
    )),
    ("vecenv", "SB3 PPO env steps/s with FuzzyNavVecEnv (the native vector env) against "
     "SubprocVecEnv, the same N, rollouts alone and with the updates", (
        _number("--steps", "env steps per case (default: two rollouts)"),
        _number("--n-envs", "envs (default 16)", "K"),
        ("--on-top", {"metavar": "MODE", "help": "none or residual (default residual)"}),
    )),
    ("planner", "planner timings: compilation, construction, add_obstacle, velocity, a "
     "fixed-density sweep, policy + env", (
        _number("--steps", "timed policy + env steps (default 3000)"),
        _REPEAT,
        _number("--calls", "single-point velocity calls timed (default 2000)"),
        _number("--max-obstacles", "largest map of the fixed-density sweep (of "
                f"{', '.join(map(str, SWEEP))}; default {SWEEP[-1]})"),
        _number("--seed", "seed of the generated maps (default 0)", "S", seed_arg),
    )),
    ("train", "env steps/s of PPO training with 4 envs, pure and residual", (
        _number("--steps", "env steps per case (default 8192)"),
        _number("--n-envs", "parallel envs, SubprocVecEnv (default 4)", "K"),
    )),
    ("convergence", "share of a 0.5 m grid of free starts from which the fuzzy field reaches "
     "the goal, per bundled map (or per hunted map with --hunt)", (
        _number("--spacing", "grid spacing of the starts (m, default 0.5)", "M", float),
        _number("--step", "integration step (m, default 0.1)", "M", float),
        ("--scenario", {"dest": "scenarios", "action": "append", "metavar": "NAME",
                        "help": "a bundled name or a file (repeatable; default: every bundled "
                        "scenario)"}),
        ("--suite", {"dest": "suites", "action": "append", "metavar": "NAME",
                     "help": "also the scenarios of a suite (repeatable; e.g. maps)"}),
        _number("--generated", "also N generated maps (default 0)"),
        _number("--obstacles", "obstacles per generated map (default 10)"),
        _number("--threads", "threads of the field kernel (default 1: the calling thread only)"),
        _number("--workers", "processes the maps are spread over (default 1)", "W"),
        _number("--hunt", "instead: the stall hunter on N maps of adversarial families (pockets, "
                "rooms, walls, slits, combs, clutter, generated; fuzzy_gym.families), in "
                "turn, seeds from --seed"),
        ("--plot", {"metavar": "PATH", "help": "with --hunt: draw the worst hunted map, its "
                    "field and its stalls (a .png)"}),
        _number("--guide-floor", "the planner's guide_floor (default: its default; 0: the "
                "rules' field alone)", "F", float),
        _number("--seed", "seed of the first generated or hunted map (default 0)", "S",
                seed_arg),
    )),
    ("soak", "resident memory over a long run of random actions on random maps (a leak shows "
     "as growth)", (
        _number("--steps", "env steps (default 100000)"),
        _number("--warmup", "steps before the first reading (default 10000)"),
        _number("--seed", "seed of the maps and actions (default 0)", "S", seed_arg),
    )),
    ("cold", "cold start: the first calls of two fresh processes, an empty numba cache (they "
     "compile) and then the one it filled (they load)", ()),
    ("limits", "time and memory of the planner and the oracle on large maps, one process per "
     "case", ()),
    ("maps", "load, trace and planner build of an occupancy grid of 50 m x 30 m at 5 cm "
     "(1,000 x 600 cells)", (_REPEAT,)),
    ("targets", "the speed targets in one run: each metric measured, its target, pass or miss "
     "(PointMaze_UMaze-v3 timed beside, with the bench extra)", (
        _number("--steps", "timed steps per step case (default 2000)"),
        _number("--repeat", "timed runs per case, interleaved, the fastest counts (default 3)"),
        _number("--calls", "single-point velocity calls timed (default 1000)"),
        _number("--resets", "FuzzyNav-Random-v0 resets timed (default 20)"),
        _number("--seed", "seed of the generated maps and actions (default 0)", "S", seed_arg),
        ("--skip-cold-start", {"dest": "cold_start", "action": "store_false",
                               "help": "leave out the fresh processes with an empty numba cache "
                               "(a minute or more)"}),
        ("--train", {"action": "store_true", "help": "also PPO training, pure and residual "
                     "(fuzzy-gym bench train's figures; minutes)"}),
    )),
    ("safety", "collisions of an adversarial residual and of the planner under random accepted "
     "dynamics (the safety rules' guarantee)", (
        _number("--episodes", "episodes of each (default 1000)"),
        _number("--steps", "steps per episode at most (default 300)"),
        _number("--seed", "seed of the dynamics drawn (default 0)", "S", seed_arg),
        _number("--version", "the safety rules' version of the residual (default: the latest)",
                "V"),
    )),
)


#: the parameters of the benchmarks' ``run`` that ``fuzzy-gym bench`` sets, and their options
BENCH_OPTIONS = {kw.get("dest", flag[2:].replace("-", "_")): flag
                 for _, _, options in _BENCHMARKS for flag, kw in options}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bench`` and its benchmarks (``bench env``, ``bench planner``, ...) to the
    ``fuzzy-gym`` subcommands."""
    p = sub.add_parser("bench", help="run a benchmark and print its figures",
                       description="Run a benchmark, print its figures and, with --json, "
                       "write them as JSON.")
    what = p.add_subparsers(dest="what", required=True, metavar="WHAT")
    for name, help_text, options in _BENCHMARKS:
        q = what.add_parser(name, help=help_text, description=help_text[0].upper() + help_text[1:])
        for flag, kw in options:  # left out: no attribute, the library's default holds
            q.add_argument(flag, default=argparse.SUPPRESS, **kw)
        q.add_argument("--json", metavar="PATH", default=None,
                       help="also write the figures as JSON ('-': stdout)")
        q.set_defaults(func=run_bench)


def write_json(path: str, figures: dict[str, Any]) -> None:
    """A benchmark's figures as JSON to ``path`` (``-``: stdout), a file replaced whole."""
    text = json.dumps(figures, indent=2) + "\n"
    if path == "-":
        print(text, end="", flush=True)
        return
    write_atomic(path, text)


def _log(line: str) -> None:
    print(line, flush=True)


def run_bench(args: argparse.Namespace) -> int:
    """``fuzzy-gym bench WHAT [options]``: the outputs checked, the benchmark run, its JSON
    written."""
    kwargs = {k: v for k, v in vars(args).items() if k in BENCH_OPTIONS}  # the options given
    check_output_file("--json", args.json, allow_stdout=True)
    if "hunt" in kwargs and kwargs["hunt"] < 1:  # the library's hunt=0 is "no hunt"
        raise UsageError(f"--hunt: must be positive, got {kwargs['hunt']}")
    check_output_file("--plot", kwargs.get("plot"))
    module = importlib.import_module(f"agents.bench.{args.what}")
    try:
        figures = module.run(**kwargs, log=_log)
    except BenchError as exc:
        raise UsageError(as_flag(str(exc), BENCH_OPTIONS)) from None
    if args.json is not None:
        write_json(args.json, figures)
    return 0
