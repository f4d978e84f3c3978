"""``fuzzy-gym train``, ``compare`` and ``study``: their options, checks and one-line errors.

The work is the library's (:func:`agents.train.train`, :func:`agents.compare.compare`,
:func:`agents.study.study`); its errors name their parameters (``timesteps: must be
positive``) and :func:`agents.cli.as_flag` turns the parameter into the option for the
one ``error:`` line (``--timesteps: must be positive``), exit 2.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.cli import (
    UsageError,
    as_flag,
    cap_workers,
    check_distinct_outputs,
    check_output_dir,
    seed_arg,
)
from agents.compare import CompareError, compare, existing_run
from agents.study import HELD_OUT, PARTS, study
from agents.train import TrainError, train
from fuzzy_gym.files import InputError, load_yaml, printable, shown

__all__ = [
    "TRAIN_OPTIONS", "COMPARE_OPTIONS", "STUDY_OPTIONS", "parse_overrides",
    "add_train_arguments", "run_train", "add_compare_arguments", "run_compare",
    "add_study_arguments", "run_study", "register",
]


def _items(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


# --- train ----------------------------------------------------------------------------------


#: the parameters of :func:`agents.train.train` that ``fuzzy-gym train`` sets, and their options
TRAIN_OPTIONS = {name: "--" + name.replace("_", "-") for name in (
    "algo", "on_top", "scale", "scenario", "max_steps", "timesteps", "seed", "n_envs", "config",
    "hyperparams", "out", "eval_freq", "eval_episodes", "warm_start",
    "warm_start_steps", "num_maps", "start_seed")} | {"env_id": "--env", "vec_env": "--vec"}


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, metavar="ALGO", help="ppo, sac or td3")
    p.add_argument("--env", default="FuzzyNav-v0", metavar="ID", help="a fuzzy_gym env id")
    p.add_argument("--on-top", default="none", metavar="MODE",
                   help="residual or observe: act on top of the fuzzy planner (default: none)")
    p.add_argument("--scale", type=float, default=1.0, help="residual scale (default 1.0)")
    p.add_argument("--scenario", default=None, metavar="FILE", help="scenario file or bundled name")
    p.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help="override the scenario's max_steps")
    p.add_argument("--timesteps", type=int, default=None, metavar="N",
                   help="env steps (default: the config's n_timesteps)")
    p.add_argument("--seed", type=seed_arg, default=0, metavar="S")
    p.add_argument("--n-envs", type=int, default=None, metavar="K",
                   help="parallel envs (default: the config's n_envs; >1 uses SubprocVecEnv)")
    p.add_argument("--vec", default="auto", metavar="KIND",
                   help="how the envs are vectorised: auto (SubprocVecEnv for more than one), "
                        "subproc, dummy, or native (the native vector env, one process)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="rl-zoo3-style hyperparameter YAML (default configs/agents/ALGO.yml)")
    p.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE",
                   help="override hyperparameters (values parsed as YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--eval-freq", type=int, default=None, metavar="F",
                   help="evaluate every F env steps (default: a tenth of --timesteps; 0: never)")
    p.add_argument("--eval-episodes", type=int, default=5, metavar="E")
    p.add_argument("--warm-start", default="none", metavar="HOW",
                   help="bc: behaviour-clone the fuzzy planner before RL "
                        "(pure policies; default none)")
    p.add_argument("--warm-start-steps", type=int, default=50_000, metavar="N",
                   help="demonstration env steps for --warm-start bc (default 50000)")
    _add_map_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-v", "--verbose", type=int, default=0)


def _add_map_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--num-maps", type=int, default=None, metavar="N",
                   help="random maps: draw among N seeded maps (default: a new map at every "
                        "reset)")
    p.add_argument("--start-seed", type=int, default=None, metavar="S",
                   help="random maps: the first of the --num-maps seeds (default 1000000, "
                        "above every evaluation suite's seeds)")


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``key=value`` hyperparameter overrides (``--hyperparams``), values read as YAML."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--hyperparams: expected KEY=VALUE, got {item!r}")
        try:
            out[key] = load_yaml(value)
        except InputError as exc:
            raise UsageError(f"--hyperparams: {printable(key, 40)}: not a YAML value "
                             f"({exc.reason}): {shown(value)}") from None
    return out


def run_train(args: argparse.Namespace) -> int:
    check_output_dir("--out", args.out)
    written = ("config.yml", "model.zip", "vecnormalize.pkl", "evaluations.npz")
    check_distinct_outputs({f"--out ({name})": os.path.join(args.out, name) for name in written},
                           [args.config, args.scenario])
    argv = {k: v for k, v in vars(args).items() if k != "func"}
    try:
        res = train(
            args.algo, args.env, args.out,
            on_top=args.on_top, scale=args.scale, scenario=args.scenario, max_steps=args.max_steps,
            timesteps=args.timesteps, seed=args.seed, n_envs=args.n_envs, config=args.config,
            hyperparams=parse_overrides(args.hyperparams), eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes, warm_start=args.warm_start,
            warm_start_steps=args.warm_start_steps,
            num_maps=args.num_maps, start_seed=args.start_seed,
            progress_bar=False if args.no_progress else None, vec_env=args.vec,
            verbose=args.verbose, args=argv,
        )
    except TrainError as exc:
        raise UsageError(as_flag(str(exc), TRAIN_OPTIONS)) from None
    print(json.dumps(res, indent=2))
    return 0


# --- compare --------------------------------------------------------------------------------


#: the parameters of :func:`agents.compare.compare` that ``fuzzy-gym compare`` sets, and their
#: options
COMPARE_OPTIONS = {name: "--" + name.replace("_", "-") for name in (
    "suite", "timesteps", "seeds", "out", "workers", "backend", "address", "algos", "modes",
    "n_envs", "episodes", "eval_freq", "eval_episodes", "max_steps", "reps", "hyperparams",
    "also", "warm_start_steps", "scale", "num_maps", "start_seed", "resume")} | {"vec_env": "--vec"}


def add_compare_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", required=True, metavar="NAME",
                   help="configs/suites/NAME.yaml or a suite file")
    p.add_argument("--timesteps", type=int, required=True, metavar="N", help="env steps per run")
    p.add_argument("--seeds", type=int, default=3, metavar="K", help="seeds per learned agent")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="processes (default: min(trials, CPUs))")
    p.add_argument("--backend", default="local", metavar="B", help="local (process pool) or ray")
    p.add_argument("--address", default=None, metavar="ADDR", help="Ray cluster address")
    p.add_argument("--algos", default="ppo,sac", metavar="LIST",
                   help="comma-separated (default ppo,sac)")
    p.add_argument("--modes", default="none,residual", metavar="LIST",
                   help="comma-separated of none, residual, observe, bc "
                        "(BC warm start; default none,residual)")
    p.add_argument("--also", default="", metavar="LIST",
                   help="more suites to evaluate every agent on, comma-separated "
                        "(maps never trained on)")
    p.add_argument("--n-envs", type=int, default=None, metavar="K",
                   help="envs per trial, stepped in the trial's own process "
                        "(default: the config's n_envs)")
    p.add_argument("--episodes", type=int, default=1, metavar="E", help="episodes per scenario")
    p.add_argument("--eval-freq", type=int, default=None, metavar="F",
                   help="learning-curve point every F env steps "
                        "(default: a tenth of --timesteps)")
    p.add_argument("--eval-episodes", type=int, default=1, metavar="E",
                   help="episodes per curve point")
    p.add_argument("--max-steps", type=int, default=None, metavar="N", help="override max_steps")
    p.add_argument("--reps", type=int, default=2000, metavar="R", help="bootstrap resamples")
    p.add_argument("--hyperparams", nargs="*", default=[], metavar="ALGO.KEY=VALUE",
                   help="overrides, e.g. ppo.n_steps=256 sac.learning_starts=100")
    p.add_argument("--warm-start-steps", type=int, default=50_000, metavar="N",
                   help="demonstration env steps of the bc mode (default 50000)")
    p.add_argument("--scale", type=float, default=1.0, metavar="S",
                   help="the residual's scale in the residual mode (default 1.0)")
    p.add_argument("--vec", default="dummy", metavar="KIND",
                   help="each trial's envs: dummy (DummyVecEnv, default) or native (the native "
                        "vector env)")
    p.add_argument("--resume", action="store_true",
                   help="keep the trials a stopped run into --out finished with the same "
                        "settings (their raw/ records) and run only the others; without it "
                        "an --out that holds a run is refused")
    _add_map_arguments(p)


def run_compare(args: argparse.Namespace) -> int:
    check_output_dir("--out", args.out)
    held = None if args.resume else existing_run(Path(args.out))
    if held:  # the library's refusal, in the command line's words
        raise UsageError(f"--out: {args.out} holds a comparison run ({held}); --resume finishes "
                         f"it (keeps its finished trials), or pass a new folder")
    if args.backend == "local":
        args.workers = cap_workers("--workers", args.workers)
    try:
        hp: dict[str, dict[str, Any]] = {}
        for key, value in parse_overrides(args.hyperparams).items():
            algo, sep, name = key.partition(".")
            if not sep:
                raise UsageError(f"--hyperparams: expected ALGO.KEY=VALUE, got {key!r}")
            hp.setdefault(algo, {})[name] = value
        compare(
            args.suite, args.out, args.timesteps, seeds=args.seeds,
            algos=[a.lower() for a in _items(args.algos)],
            modes=[m.lower() for m in _items(args.modes)],
            episodes=args.episodes, workers=args.workers, backend=args.backend,
            address=args.address,
            max_steps=args.max_steps, eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
            hyperparams=hp, reps=args.reps, n_envs=args.n_envs,
            also=_items(args.also), warm_start_steps=args.warm_start_steps, scale=args.scale,
            num_maps=args.num_maps, start_seed=args.start_seed, vec_env=args.vec,
            resume=args.resume,
        )
    except (CompareError, TrainError) as exc:
        raise UsageError(as_flag(str(exc), COMPARE_OPTIONS)) from None
    return 0


# --- study ----------------------------------------------------------------------------------


#: the parameters of :func:`agents.study.study` that ``fuzzy-gym study`` sets, and their options
STUDY_OPTIONS = {name: "--" + name.replace("_", "-") for name in (
    "out", "timesteps", "sac_timesteps", "seeds", "suite", "also", "parts", "workers", "backend",
    "address", "eval_episodes", "max_steps", "reps", "warm_start_steps", "scale")} | {
    "vec_env": "--vec"}


def add_study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--timesteps", type=int, default=200_000, metavar="N",
                   help="PPO env steps per run")
    p.add_argument("--sac-timesteps", type=int, default=100_000, metavar="N",
                   help="SAC env steps per run")
    p.add_argument("--seeds", type=int, default=5, metavar="K", help="seeds per learned agent")
    p.add_argument("--suite", default="generated-100", metavar="NAME",
                   help="the suite of generated maps trained for (default generated-100)")
    p.add_argument("--also", default=",".join(HELD_OUT), metavar="LIST",
                   help="held-out suites, comma-separated (default traps,paper,clutter)")
    p.add_argument("--parts", default=",".join(PARTS), metavar="LIST",
                   help="comma-separated (default ppo,sac)")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="processes (default: CPUs)")
    p.add_argument("--backend", default="local", metavar="B", help="local (process pool) or ray")
    p.add_argument("--address", default=None, metavar="ADDR", help="Ray cluster address")
    p.add_argument("--eval-episodes", type=int, default=5, metavar="E",
                   help="episodes per curve point")
    p.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help="cap every episode (quick runs)")
    p.add_argument("--reps", type=int, default=2000, metavar="R", help="bootstrap resamples")
    p.add_argument("--warm-start-steps", type=int, default=50_000, metavar="N",
                   help="demonstration env steps of ppo+bc (default 50000)")
    p.add_argument("--scale", type=float, default=1.0, metavar="S",
                   help="the residuals' scale (default 1.0)")
    p.add_argument("--vec", default="dummy", metavar="KIND",
                   help="each trial's envs: dummy (DummyVecEnv, default) or native (the native "
                        "vector env)")


def run_study(args: argparse.Namespace) -> int:
    check_output_dir("--out", args.out)
    if args.backend == "local":
        args.workers = cap_workers("--workers", args.workers)
    try:
        study(args.out, timesteps=args.timesteps, sac_timesteps=args.sac_timesteps,
              seeds=args.seeds, suite=args.suite, also=_items(args.also), parts=_items(args.parts),
              workers=args.workers,
              backend=args.backend, address=args.address, eval_episodes=args.eval_episodes,
              max_steps=args.max_steps, reps=args.reps, warm_start_steps=args.warm_start_steps,
              scale=args.scale, vec_env=args.vec)
    except (CompareError, TrainError) as exc:
        raise UsageError(as_flag(str(exc), STUDY_OPTIONS)) from None
    return 0


# --- registration -----------------------------------------------------------------------------


_COMMANDS = (
    ("train", add_train_arguments, run_train,
     "train a Stable-Baselines3 agent (PPO, SAC, TD3), pure or on top of the fuzzy planner",
     "Train with SB3 (hyperparameters from configs/agents/ALGO.yml, rl-zoo3 layout); writes "
     "model.zip, vecnormalize.pkl, config.yml, best/, evaluations.npz and tb/ into --out."),
    ("compare", add_compare_arguments, run_compare,
     "train pure and residual PPO/SAC over seeds, evaluate them with fuzzy/apf/oracle/random",
     "Train every algorithm in every mode (--seeds seeds each), evaluate all of them and the "
     "scripted baselines on the suite (and the --also suites), write results.md (IQM and "
     "stratified-bootstrap 95% CIs), learning_curves.png and raw JSON into --out."),
    ("study", add_study_arguments, run_study,
     "the training study: PPO (pure, residual, BC warm start) and SAC (pure, residual) over seeds",
     "Train on FuzzyNav-Random-v0 over --seeds seeds, evaluate every model and the scripted "
     "baselines on generated-100 and the held-out traps, paper and clutter suites, write the "
     "merged results.md, learning_curves.png, raw JSON and the models into --out (parts already "
     "done are not run again)."),
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``train``, ``compare`` and ``study`` to the ``fuzzy-gym`` subcommands."""
    for name, add_arguments, run, help_text, description in _COMMANDS:
        p = sub.add_parser(name, help=help_text, description=description)
        add_arguments(p)
        p.set_defaults(func=run)
