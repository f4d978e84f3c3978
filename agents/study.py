"""The training study: does RL on top of the paper's planner beat the planner, and at what cost?

``fuzzy-gym study --out docs/study`` (``study("docs/study")``) trains on
``FuzzyNav-Random-v0`` (a new generated map at every reset), ``seeds`` seeds each:

- ``ppo`` (pure), ``ppo+residual`` (on top of the planner, with its contact-band safety),
  ``ppo+bc`` (pure, warm-started by behaviour cloning of the planner), ``timesteps`` env
  steps each;
- ``sac`` and ``sac+residual``, ``sac_timesteps`` env steps each (SAC costs far more per
  env step on a CPU; the table says which budget each agent had);

then evaluates every final model, and the scripted ``fuzzy``, ``apf``, ``oracle`` and
``random``, on ``generated-100`` and on the ``traps``, ``paper`` and ``clutter`` suites
(maps no agent trained on), with the statistics of :mod:`agents.compare`.

The work is split in parts, one :func:`agents.compare.compare` run each (``out/ppo``,
``out/sac``), merged into ``out`` by :func:`agents.compare.merge`. A part whose
``results.json`` exists is not run again, so a study stopped between parts resumes where
it stopped; ``parts`` runs some of them only. The residual and warm-started models of every
seed are copied to ``out/models/ALGO-MODE-sSEED/`` (``model.zip``, ``vecnormalize.pkl``,
``config.yml``), for ``fuzzy-gym evaluate --agent sb3:out/models/ppo-residual-s0/model.zip``
on maps of one's own; ``out/PART/runs/`` holds the rest (TensorBoard logs, best models) and
is not meant for committing.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.compare import BASELINES, CompareError, compare, merge

__all__ = ["study", "PARTS", "HELD_OUT", "MODELS"]

#: part name -> (algorithm, modes)
PARTS = {"ppo": ("ppo", ("none", "residual", "bc")), "sac": ("sac", ("none", "residual"))}
HELD_OUT = ("traps", "paper", "clutter")
#: the modes whose models are copied to ``out/models`` (the pure ones stay in ``out/PART/runs``)
MODELS = ("residual", "bc")


def study(
    out: str | os.PathLike,
    timesteps: int = 200_000,
    sac_timesteps: int | None = 100_000,
    seeds: int = 5,
    suite: str = "generated-100",
    also: Sequence[str] = HELD_OUT,
    parts: Sequence[str] = tuple(PARTS),
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    eval_episodes: int = 5,
    max_steps: int | None = None,
    reps: int = 2000,
    warm_start_steps: int = 50_000,
    log=print,
) -> dict[str, Any]:
    """Run the study's missing parts, merge them all into ``out``; returns the merged
    aggregates (``out/results.json``). ``sac_timesteps=None`` gives SAC ``timesteps`` too.
    ``max_steps`` caps every episode (a quick run); ``eval_episodes`` per learning-curve point;
    ``warm_start_steps``: the planner's demonstration steps for ``ppo+bc``."""
    for p in parts:
        if p not in PARTS:
            raise CompareError(f"parts: unknown part {p!r} (valid: {', '.join(PARTS)})")
    if not parts:
        raise CompareError("parts: none given")
    out = Path(out)
    budgets = {"ppo": timesteps, "sac": timesteps if sac_timesteps is None else sac_timesteps}
    done = []
    for i, part in enumerate(parts):
        algo, modes = PARTS[part]
        where = out / part
        if (where / "results.json").is_file():
            log(f"{part}: {where / 'results.json'} exists, not run again")
        else:
            compare(
                suite,
                where,
                budgets[part],
                seeds=seeds,
                algos=[algo],
                modes=list(modes),
                workers=workers,
                backend=backend,
                address=address,
                max_steps=max_steps,
                eval_episodes=eval_episodes,
                reps=reps,
                also=also,
                warm_start_steps=warm_start_steps,
                baselines=BASELINES if i == 0 else (),
                log=log,
            )
        done.append(where)
    payload = merge(done, out, reps=reps, log=log)
    _copy_models(done, out / "models")
    return payload


def _copy_models(parts: Sequence[Path], dest: Path) -> None:
    for part in parts:
        for run in sorted((part / "runs").glob("*-s*")):
            label, _, seed = run.name.rpartition("-s")
            mode = label.partition("+")[2] or "none"
            if mode not in MODELS or not (run / "model.zip").is_file():
                continue
            target = dest / f"{label.replace('+', '-')}-s{seed}"
            target.mkdir(parents=True, exist_ok=True)
            for name in ("model.zip", "vecnormalize.pkl", "config.yml"):
                if (run / name).is_file():
                    shutil.copy2(run / name, target / name)
