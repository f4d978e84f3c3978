"""The training study: does RL on top of the paper's planner beat the planner, and at what cost?

``fuzzy-gym study --out runs/study`` (``study("runs/study")``) trains on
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
``results.json`` exists is not run again, and in a part stopped before its end the trials
that finished (their ``raw/`` records, written as each ends, with the same settings) are
kept: a resumed study runs only the trials it lacks. ``parts`` runs some of them only. The
residual and warm-started models of every seed are copied to ``out/models/ALGO-MODE-sSEED/``
(``model.zip``, ``vecnormalize.pkl``, ``config.yml``), for
``fuzzy-gym evaluate --agent sb3:out/models/ppo-residual-s0/model.zip`` on maps of one's
own; ``out/PART/runs/`` holds the rest (TensorBoard logs, best models) and is not meant for
committing.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.compare import BASELINES, CompareError, check_compare, compare, load_scenarios, merge
from agents.report import inside, split_trial_key

__all__ = ["study", "copy_models", "PARTS", "HELD_OUT", "MODELS"]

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
    scale: float = 1.0,
    hyperparams: Mapping[str, Mapping[str, Any]] | None = None,
    vec_env: str = "dummy",
    log=print,
) -> dict[str, Any]:
    """Run the study's missing parts, merge them all into ``out``; returns the merged
    aggregates (``out/results.json``). ``sac_timesteps=None`` gives SAC ``timesteps`` too.
    ``max_steps`` caps every episode (a quick run); ``eval_episodes`` per learning-curve point;
    ``warm_start_steps``: the planner's demonstration steps for ``ppo+bc``; ``scale``: the
    residual's (a part done before at another scale is refused, not merged); ``hyperparams``
    maps an algorithm to overrides of its config section, as in
    :func:`agents.compare.compare` (a part done before with others is refused too);
    ``vec_env``: the trials' envs, as :func:`agents.compare.compare` takes it."""
    for p in parts:
        if p not in PARTS:
            raise CompareError(f"parts: unknown part {p!r} (valid: {', '.join(PARTS)})")
    if not parts:
        raise CompareError("parts: none given")
    out = Path(out)
    budgets = {"ppo": timesteps, "sac": timesteps if sac_timesteps is None else sac_timesteps}
    budget_field = {"ppo": "timesteps", "sac": "timesteps" if sac_timesteps is None
                    else "sac_timesteps"}
    asked = {"suite": suite, "also": [a for a in dict.fromkeys(also) if a != suite],
             "seeds": seeds, "max_steps": max_steps, "scale": scale}
    todo = [p for p in PARTS if p in parts and not (out / p / "results.json").is_file()]
    for part in PARTS:  # every check before the first trial starts
        algo, modes = PARTS[part]
        if part in parts:
            try:
                check_compare(timesteps=budgets[part], seeds=seeds, episodes=1, reps=reps,
                              warm_start_steps=warm_start_steps, n_envs=None, workers=workers,
                              algos=[algo], modes=list(modes), backend=backend,
                              max_steps=max_steps, scale=scale)
            except CompareError as exc:
                if str(exc).startswith("timesteps:"):  # this part's budget has its own name
                    raise CompareError(budget_field[part] + str(exc)[len("timesteps"):]) from None
                raise
        if (out / part / "results.json").is_file() and part in parts:
            mine = {algo: dict(hyperparams[algo])} if algo in (hyperparams or {}) else {}
            _check_resumable(out / part, {**asked, budget_field[part]: budgets[part],
                                          "hyperparams": mine})
    for name in [suite, *asked["also"]]:
        load_scenarios("suite" if name == suite else "also", name)
    first = next((p for p in PARTS if p in todo or (out / p / "results.json").is_file()), None)
    for part in todo:  # the scripted baselines once, with the first part
        algo, modes = PARTS[part]
        compare(suite, out / part, budgets[part], seeds=seeds, algos=[algo], modes=list(modes),
                workers=workers, backend=backend, address=address, max_steps=max_steps,
                eval_episodes=eval_episodes, reps=reps, also=also,
                warm_start_steps=warm_start_steps, scale=scale, hyperparams=hyperparams,
                baselines=BASELINES if part == first else (), resume=True, vec_env=vec_env,
                log=log)
    for part in parts:
        if part not in todo:
            log(f"{part}: {out / part / 'results.json'} exists, not run again")
    done = [out / p for p in PARTS if (out / p / "results.json").is_file()]
    copy_models(done, out / "models")
    return merge(done, out, reps=reps, log=log, models="models/")


def _check_resumable(where: Path, asked: dict[str, Any]) -> None:
    """A part done before counts only if it ran with what is asked now (the field named)."""
    try:
        done = json.loads((where / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CompareError(f"out: {where / 'results.json'}: unreadable ({exc}); remove it to "
                           "run the part again") from None
    had = {"suite": done.get("suite"), "also": list(done.get("also", {})),
           "seeds": done.get("seeds"), "max_steps": done.get("max_steps"),
           "timesteps": done.get("timesteps"), "sac_timesteps": done.get("timesteps"),
           "scale": done.get("scale", 0.5),  # 0.5: before the scale was recorded
           "hyperparams": done.get("hyperparams", {})}  # {}: before they were recorded
    for field, value in asked.items():
        if had[field] != value:
            raise CompareError(f"{field}: {where} was run with {had[field]!r}, not {value!r} "
                               "(remove that folder to run the part again)")


def copy_models(parts: Sequence[Path], dest: Path) -> None:
    """The models of the trials each part's ``results.json`` lists (not older runs' folders)."""
    for part in parts:
        try:
            trials = json.loads((part / "results.json").read_text(encoding="utf-8"))["train"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise CompareError(f"out: {part / 'results.json'}: not a finished part "
                               f"({type(exc).__name__}: {exc})") from None
        for key in trials:  # names from a file: checked, and kept inside their folders
            label, seed = split_trial_key(key, "out")
            run = inside(part / "runs" / key, part / "runs", "out")
            mode = label.partition("+")[2] or "none"
            if mode not in MODELS or not (run / "model.zip").is_file():
                continue
            target = inside(dest / f"{label.replace('+', '-')}-s{seed}", dest, "out")
            target.mkdir(parents=True, exist_ok=True)
            for name in ("model.zip", "vecnormalize.pkl", "config.yml"):
                if (run / name).is_file():
                    shutil.copy2(run / name, target / name)
