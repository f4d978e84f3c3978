"""Pure RL vs RL on top of the fuzzy planner: train over seeds, evaluate, then aggregate and
write the tables (:mod:`agents.report`, with the statistics of :mod:`agents.stats` and the
learning curves of :mod:`agents.curves`).

``compare("traps", "runs/cmp", timesteps=50_000, seeds=5)`` trains every
algorithm in ``algos`` (default PPO and SAC) in every mode in ``modes``
(default pure and residual), ``seeds`` seeds each (seed ``i`` for trial ``i``),
then evaluates each final model and the scripted agents ``fuzzy``, ``apf``,
``oracle``, ``random`` on all the suite's scenarios with the harness
(:func:`agents.evaluate.evaluate`, episode seeds ``0 .. episodes-1``).

Training env: a suite that lists scenarios trains on ``FuzzyNav-v0`` with the
suite's first scenario (and is evaluated on all of them, so the others measure
transfer); a suite of generated maps only trains on ``FuzzyNav-Random-v0``
(a new map at every reset, drawn with the suite's ``generated`` settings), so
the suite's own maps are held out.

Outputs in ``out``:

- ``results.md``: success, collision, path ratio and SPL per agent, the
  interquartile mean (IQM) over runs x scenarios with a stratified-bootstrap
  95% CI (rliable when installed, else the numpy version of :mod:`agents.stats`; path ratios,
  which are undefined for failed runs, always use the NaN-aware numpy version).
  A learned agent's runs are its training seeds (each scored by its mean over
  the episodes); a scripted agent's runs are the episodes.
- ``learning_curves.png``: eval success rate vs env steps (from each run's
  ``evaluations.npz``), IQM and 95% CI band over seeds.
- ``results.json`` (the aggregates), ``raw/*.json`` (per-trial episodes and
  training figures, the baselines' episodes), ``runs/LABEL-sSEED/`` (models,
  configs, TensorBoard logs).

Trials run in a ``spawn`` process pool (``workers``; one torch/BLAS thread
each) or, with ``backend="ray"``, as Ray tasks (``pip install fuzzy_gym[ray]``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.caveats import identical_caveats, max_steps_caveats, merged, warn
from agents.curves import CURVE_METRICS, plot_curves, pool_curves
from agents.evaluate import THREAD_VARS, evaluate, init_worker, jsonable, run_in_pool
from agents.report import (
    METRICS,
    CompareError,
    aggregate,
    format_markdown,
    inside,
    merge,
    rerender,
    trial_key,
    write_raw,
    write_results,
)
from agents.seed_ranges import check_disjoint, suite_maps, training_maps
from agents.stats import STATISTIC, interval_estimates, iqm, stratified_bootstrap_ci
from agents.suites import SUITE_DIR, SuiteError, load_suite
from agents.train import ALGOS, CONFIG_DIR, ON_TOP, package_versions, random_maps, train
from fuzzy_gym.checks import is_real

# rerender, merge and the statistics are re-exported: agents.compare is the comparison's API
__all__ = [
    "compare", "rerender", "merge", "aggregate", "check_compare", "load_scenarios", "pool_curves",
    "iqm", "stratified_bootstrap_ci", "interval_estimates", "label_of",
    "CompareError", "STATISTIC", "METRICS", "MODES", "BASELINES", "format_markdown", "plot_curves",
]


MODES = (*ON_TOP, "bc")
"""Comparison modes: the planner wrapper's (:data:`agents.train.ON_TOP`) and ``bc``."""
BASELINES = ("fuzzy", "apf", "oracle", "random")


def label_of(algo: str, mode: str) -> str:
    """``ppo``, ``ppo+residual``, ``ppo+bc``: the algorithm and its mode (``none`` left out)."""
    return algo if mode == "none" else f"{algo}+{mode}"


def _mode_args(mode: str) -> tuple[str, str]:
    """``(on_top, warm_start)`` of a comparison mode: ``bc`` is a pure policy warm-started by
    behaviour cloning of the planner, the others are :data:`agents.train.ON_TOP` modes."""
    return ("none", "bc") if mode == "bc" else (mode, "none")


# --- trials -------------------------------------------------------------------------------


def _run_trial(trial: dict[str, Any]) -> dict[str, Any]:
    """Train one (algo, mode, seed), then evaluate its final model on the suite's scenarios."""
    init_worker()  # one thread per trial, in a pool worker or a Ray task alike
    on_top, warm_start = _mode_args(trial["mode"])
    res = train(
        trial["algo"], trial["env_id"], trial["out"],
        on_top=on_top, scale=trial["scale"], warm_start=warm_start,
        warm_start_steps=trial.get("warm_start_steps", 50_000),
        timesteps=trial["timesteps"], seed=trial["seed"],
        n_envs=trial["n_envs"], config=trial["config"], hyperparams=trial["hyperparams"],
        env_kwargs=trial["env_kwargs"], max_steps=trial["train_max_steps"],
        eval_maps=trial["eval_maps"],
        eval_freq=trial["eval_freq"], eval_episodes=trial["eval_episodes"],
        progress_bar=False, vec_env=trial.get("vec_env", "dummy"),
        args={"compare_trial": trial["label"]},
    )
    t0 = time.perf_counter()
    episodes = []
    for suite, scenarios in trial["suites"].items():
        ev = evaluate(scenarios, [f"sb3:{res['model']}"], episodes=trial["episodes"], seed=0,
                      workers=1, progress=False, max_steps=trial["max_steps"])
        for e in ev["episodes"]:
            e.update(agent=trial["label"], train_seed=trial["seed"], suite=suite)
        episodes += ev["episodes"]
    curve = None
    if res.get("evaluations"):
        data = np.load(res["evaluations"])
        curve = {"timesteps": data["timesteps"].tolist()}
        if "successes" in data and data["successes"].size:
            curve["success"] = data["successes"].mean(axis=1).tolist()
        curve["mean_reward"] = data["results"].mean(axis=1).tolist()
    if res.get("curves"):  # every metric of every evaluation point (agents.curves)
        measured = json.loads(Path(res["curves"]).read_text(encoding="utf-8"))
        if measured["timesteps"] == (curve or {}).get("timesteps"):
            curve.update({m: measured[m] for m in CURVE_METRICS})
    return {"label": trial["label"], "algo": trial["algo"], "mode": trial["mode"], "on_top": on_top,
            "seed": trial["seed"], "timesteps": trial["timesteps"], "train": res,
            "eval_seconds": time.perf_counter() - t0, "episodes": episodes, "curve": curve}


def _run_local(trials: list[dict[str, Any]], workers: int, done) -> list[dict[str, Any]]:
    """Every trial, in this process (one worker) or a pool; ``done(trial, result)`` as each
    finishes."""
    if workers <= 1 or len(trials) == 1:
        out = []
        for t in trials:
            out.append(_run_trial(t))
            done(t, out[-1])
        return out
    return run_in_pool(_run_trial, trials, workers, done)


def _fingerprinted(trial: dict[str, Any]) -> dict[str, Any]:
    """``trial`` with its :func:`fingerprint`."""
    trial["fingerprint"] = fingerprint(trial)
    return trial


def _caveats(results: list[dict[str, Any]], base_eps: Mapping[str, Any],
             suites: Mapping[str, Any], max_steps: int | None,
             tables: Mapping[str, Any]) -> list[str]:
    """Where the comparison's tables would mislead (:mod:`agents.caveats`): its runs' own
    warnings, a ``max_steps`` that cuts the baselines' episodes, intervals over identical runs;
    each issued as a :class:`agents.caveats.TableWarning` too."""
    caveats = merged(*(r["train"].get("warnings", []) for r in results),
                     max_steps_caveats(base_eps, suites, max_steps),
                     identical_caveats(tables))
    warn(caveats)
    return caveats


def fingerprint(trial: Mapping[str, Any]) -> str:
    """A digest of everything a trial is run with (its settings, suites, budget, seed, output
    folder, and the contents of its algorithm's config file, not only its path): a finished
    trial's ``raw/`` record counts for a resumed run only with the same."""
    record = dict(trial)
    config = record.get("config")
    if config is not None:
        try:
            record["config_sha256"] = hashlib.sha256(Path(config).read_bytes()).hexdigest()
        except OSError:
            record["config_sha256"] = None
    text = json.dumps(jsonable(record), sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def existing_run(out: Path) -> str | None:
    """What of a comparison run (finished or stopped) ``out`` holds, in words (``results.json,
    2 trial records in raw/``), or None where it holds none."""
    found = []
    if (out / "results.json").is_file():
        found.append("results.json")
    records = [p for p in (out / "raw").glob("*.json") if p.name != "baselines.json"]
    if records:
        found.append(f"{len(records)} trial record{'s' * (len(records) != 1)} in raw/")
    runs = [p for p in (out / "runs").glob("*") if p.is_dir()]
    if runs:
        found.append(f"{len(runs)} trial folder{'s' * (len(runs) != 1)} in runs/")
    return ", ".join(found) or None


def check_fresh_out(out: Path, resume: bool) -> None:
    """A :class:`CompareError` naming ``out`` where it holds a run and ``resume`` is False: a new
    run would retrain every trial and overwrite the one there; or where ``out``, its ``raw/`` or
    its ``runs/`` is a file (with or without ``resume``)."""
    for q in (out, out / "raw", out / "runs"):  # where the run writes: folders or nothing
        if q.exists() and not q.is_dir():
            raise CompareError(f"out: {q} exists and is not a directory")
    held = None if resume else existing_run(out)
    if held:
        raise CompareError(f"out: {out} holds a comparison run ({held}); resume=True finishes it "
                           f"(keeps its finished trials), or choose a new folder")


def _finished(out: Path, trial: Mapping[str, Any], log) -> dict[str, Any] | None:
    """The record of ``trial`` a stopped run of the same settings left in ``out/raw`` (its model
    still there), else None; a record there that does not read as one is said in one ``log``
    line (the trial runs again)."""
    path = out / "raw" / f"{trial_key(trial['label'], trial['seed'], 'out')}.json"
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(record, dict):
            raise ValueError(f"a JSON {type(record).__name__}, not an object")
    except (OSError, ValueError) as exc:
        reason = " ".join(str(exc).split())[:120]
        log(f"warning: {path}: not a readable trial record ({reason}); {trial['label']} seed "
            f"{trial['seed']} runs again")
        return None
    if record.get("fingerprint") != trial["fingerprint"]:
        return None
    model = Path(trial["out"]) / "model.zip"
    if (record.get("train") or {}).get("model") != str(model) or not model.is_file():
        return None
    return record


def _save_trial(out: Path, result: Mapping[str, Any]) -> None:
    """``raw/LABEL-sSEED.json`` of a finished trial, written whole (a run stopped while writing
    leaves none)."""
    path = inside(out / "raw" / f"{trial_key(result['label'], result['seed'])}.json", out / "raw")
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(jsonable(result), indent=2) + "\n")
    os.replace(tmp, path)


def _run_trials(trials: list[dict[str, Any]], out: Path, resume: bool, backend: str,
                address: str | None, workers: int, log) -> list[dict[str, Any]]:
    """Every trial's record: with ``resume``, those a stopped run of the same settings finished
    (:func:`_finished`) are kept and only the others run; each is saved as it finishes."""
    kept = {i: r for i, t in enumerate(trials)
            if resume and (r := _finished(out, t, log)) is not None}
    for i in kept:
        log(f"kept {trials[i]['label']} seed {trials[i]['seed']} (finished before: "
            f"{out / 'raw'})")
    todo = [t for i, t in enumerate(trials) if i not in kept]

    def done(t: Mapping[str, Any], result: dict[str, Any]) -> None:
        result["fingerprint"] = t["fingerprint"]
        _save_trial(out, result)
        log(f"done {t['label']} seed {t['seed']}")

    ran = iter([] if not todo else _run_ray(todo, address, workers, done) if backend == "ray"
               else _run_local(todo, workers, done))
    return [kept[i] if i in kept else next(ran) for i in range(len(trials))]


def _run_ray(trials: list[dict[str, Any]], address: str | None, workers: int,
             done) -> list[dict[str, Any]]:
    """Each trial a Ray task of one CPU. Without ``address`` a local Ray of ``workers`` CPUs is
    started (and shut down after); with one, the trials go to that running cluster."""
    try:
        import ray
    except ImportError:
        raise CompareError("backend: ray is not installed (pip install fuzzy_gym[ray])") from None
    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = {"num_cpus": workers} if address is None else {}
        ray.init(address=address, log_to_driver=False, include_dashboard=False,
                 runtime_env={"env_vars": {v: "1" for v in THREAD_VARS}}, **kwargs)
    try:
        task = ray.remote(num_cpus=1)(_run_trial)
        pending = {task.remote(t): i for i, t in enumerate(trials)}
        out: list[dict[str, Any] | None] = [None] * len(trials)
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(finished[0])
            out[i] = ray.get(finished[0])
            done(trials[i], out[i])
        return out  # type: ignore[return-value]
    finally:
        if started:
            ray.shutdown()


# --- the comparison ------------------------------------------------------------------------


def _training_env(suite: str, scenarios: list[Any]) -> tuple[str, dict[str, Any]]:
    """``(env_id, env_kwargs)``: the first listed scenario, else random maps like the suite's."""
    if not scenarios[0].name.startswith("generated_"):
        return "FuzzyNav-v0", {"scenario": scenarios[0].to_dict()}
    path = Path(suite)
    if not (path.suffix in (".yaml", ".yml") and path.is_file()):
        path = SUITE_DIR / f"{suite}.yaml"
    gen = dict((yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("generated") or {})
    kw = {k: v for k, v in gen.items() if k not in ("n", "seed")}
    if "size_range" in kw:
        kw["size_range"] = tuple(kw["size_range"])
    return "FuzzyNav-Random-v0", {"map_kwargs": kw}


def _announce(trials, env_id, scenarios, timesteps, backend, address, workers, log) -> int:
    """The workers of the run (``workers``, else one per trial up to the CPUs), said in one
    line with the trials and where they train."""
    workers = int(workers) if workers else min(len(trials), os.cpu_count() or 1)
    where = scenarios[0].name if env_id == "FuzzyNav-v0" else "random maps"
    log(f"{len(trials)} trials on {env_id} ({where}), {timesteps} steps each, backend {backend}, "
        f"{workers if backend == 'local' or address is None else 'cluster'} workers")
    return workers


def _common_settings(suite, suites, timesteps, n_envs, eval_freq, eval_episodes, episodes,
                     max_steps, warm_start_steps, scale, maps, vec_env) -> dict[str, Any]:
    """The settings every trial of :func:`compare` shares (its arguments, as numbers; the eval
    frequency a tenth of the budget unless given; ``vec_env`` only where it is not the
    default, so that a trial's fingerprint names it where it differs)."""
    common = _trial_settings(
        suite, suites, timesteps=int(timesteps), n_envs=None if n_envs is None else int(n_envs),
        eval_freq=eval_freq if eval_freq is not None else max(int(timesteps) // 10, 1),
        eval_episodes=int(eval_episodes), episodes=int(episodes), max_steps=max_steps,
        warm_start_steps=int(warm_start_steps), scale=float(scale), maps=maps)
    if vec_env != "dummy":
        common["vec_env"] = vec_env
    return common


def compare(
    suite: str,
    out: str | os.PathLike,
    timesteps: int,
    seeds: int = 3,
    algos: Sequence[str] = ("ppo", "sac"),
    modes: Sequence[str] = ("none", "residual"),
    episodes: int = 1,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    max_steps: int | None = None,
    eval_freq: int | None = None,
    eval_episodes: int = 1,
    hyperparams: Mapping[str, Mapping[str, Any]] | None = None,
    n_envs: int | None = None,
    baselines: Sequence[str] = BASELINES,
    reps: int = 2000,
    also: Sequence[str] = (),
    warm_start_steps: int = 50_000,
    scale: float = 1.0,
    num_maps: int | None = None,
    start_seed: int | None = None,
    resume: bool = False,
    vec_env: str = "dummy",
    log=print,
) -> dict[str, Any]:
    """Run the comparison (see the module docstring); returns the aggregates (``results.json``).

    ``modes``: ``none``, ``residual``, ``observe`` (:data:`agents.train.ON_TOP`) and ``bc`` (a
    pure policy warm-started by behaviour cloning of the planner); ``hyperparams`` maps an
    algo to overrides of its config section; ``n_envs`` (envs per trial, stepped in its own
    process) defaults to each config's ``n_envs``; ``max_steps`` caps training and evaluation
    episodes; ``also`` names more suites every model and baseline is evaluated on (maps it
    never trained on), each with its own table; ``warm_start_steps``: the demonstration
    steps of mode ``bc``; ``scale``: the residual's scale in mode ``residual``
    (:class:`fuzzy_gym.wrappers.FuzzyActionWrapper`); ``num_maps``/``start_seed``: a suite of
    generated maps trains on the maps of the seeds ``start_seed .. start_seed + num_maps - 1``
    only (the env's keywords; default: a new map at every reset), so that the suites evaluate
    on maps never trained on where their seeds lie outside that range (a range that holds a
    seed of one of the suites is refused: :mod:`agents.seed_ranges`). ``resume``: the trials a
    stopped run into ``out`` finished with the same settings (their ``raw/`` records, written as
    each trial ends) are kept, and only the others run (a record that does not read is said in a
    ``warning:`` line and its trial runs again); without it, an ``out`` that holds a run
    (:func:`existing_run`) is refused before any work. ``vec_env``: each trial's envs in a
    ``DummyVecEnv`` (``dummy``) or in the native vector env (``native``,
    :class:`agents.vec_env.FuzzyNavVecEnv`; every mode).
    """
    check_compare(timesteps=timesteps, seeds=seeds, episodes=episodes, reps=reps,
                  warm_start_steps=warm_start_steps, n_envs=n_envs, workers=workers,
                  algos=algos, modes=modes, backend=backend, max_steps=max_steps, scale=scale)
    check_compare_vec_env(vec_env, modes)
    suites = _suites(suite, also)
    scenarios = suites[suite]
    common = _common_settings(suite, suites, timesteps, n_envs, eval_freq, eval_episodes,
                              episodes, max_steps, warm_start_steps, scale,
                              (num_maps, start_seed), vec_env)
    env_id, out = common["env_id"], Path(out)
    check_fresh_out(out, resume)
    (out / "raw").mkdir(parents=True, exist_ok=True)
    trials = [_fingerprinted({**common, **_trial(out, algo, mode, seed, hyperparams)})
              for algo in algos for mode in modes for seed in range(int(seeds))]
    workers = _announce(trials, env_id, scenarios, timesteps, backend, address, workers, log)
    t0 = time.perf_counter()
    results = _run_trials(trials, out, resume, backend, address, workers, log)
    train_wall = time.perf_counter() - t0
    base_eps = _baseline_episodes(suites, baselines, int(episodes), workers, max_steps)
    write_raw(out, results, base_eps)
    tables = _tables(suites, results, base_eps, baselines, reps)
    caveats = _caveats(results, base_eps, common["suites"], max_steps, tables)
    payload = {
        **_maps_and_tables(suite, scenarios, common, tables), "timesteps": int(timesteps),
        "seeds": int(seeds), "episodes": int(episodes), "algos": list(algos),
        "modes": list(modes), "backend": backend, "scale": float(scale), "wall_s": train_wall,
        "max_steps": max_steps, "warnings": caveats, **_run_records(results, hyperparams, algos),
    }
    return write_results(out, payload, log)


def _tables(suites, results, base_eps, baselines, reps) -> dict[str, dict[str, Any]]:
    """Per suite: its scenario names and every agent's aggregate over them."""
    return {name: {"scenarios": [s.name for s in scens],
                   "agents": aggregate(results, base_eps, baselines, name,
                                       [s.name for s in scens], reps)}
            for name, scens in suites.items()}


def _run_records(results, hyperparams, algos) -> dict[str, Any]:
    """The pooled curves, each trial's training record, the hyperparameter overrides and the
    package versions of a run's ``results.json``."""
    return {"curves": pool_curves(results),
            "train": {f"{r['label']}-s{r['seed']}": r["train"] for r in results},
            "hyperparams": {a: dict(hyperparams[a]) for a in algos if a in (hyperparams or {})},
            "versions": package_versions()}


def _suites(suite: str, also: Sequence[str]) -> dict[str, list[Any]]:
    """The scenarios of ``suite`` and of each ``also`` suite, by name (``suite`` first)."""
    return {suite: load_scenarios("suite", suite),
            **{name: load_scenarios("also", name) for name in also if name != suite}}


def _maps_and_tables(suite: str, scenarios: list[Any], common: Mapping[str, Any],
                     tables: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of ``results.json`` that say what was trained and evaluated on: the training
    env and maps, the evaluation suites' maps, and the tables of the suite and of the others."""
    env_id = common["env_id"]
    return {
        "suite": suite, "train_env": env_id,
        "train_scenario": scenarios[0].name if env_id == "FuzzyNav-v0" else None,
        "scenarios": tables[suite]["scenarios"],
        "num_maps": common["env_kwargs"].get("num_maps"),
        "start_seed": common["env_kwargs"].get("start_seed"),
        "train_maps": common["train_maps"], "eval_maps": common["eval_maps"],
        "agents": tables[suite]["agents"],
        "also": {k: v for k, v in tables.items() if k != suite},
    }


def _trial_settings(suite: str, suites: Mapping[str, list[Any]], **settings) -> dict[str, Any]:
    """What every trial of a comparison shares: the training env for ``suite`` (its scenarios
    ``suites[suite]``), the ``settings``, and every suite's scenarios as dicts. ``max_steps``
    caps the random maps' episodes through the env's map keywords, or the training episodes."""
    env_id, env_kwargs = _training_env(suite, suites[suite])
    try:
        env_kwargs.update(random_maps(env_id, *settings.pop("maps", (None, None))))
    except ValueError as exc:
        raise CompareError(f"{exc} (suite {suite} trains on its first scenario)"
                           if env_id == "FuzzyNav-v0" else str(exc)) from None
    train_max_steps = settings["max_steps"]
    if env_id == "FuzzyNav-Random-v0" and train_max_steps is not None:
        env_kwargs["map_kwargs"]["max_steps"] = int(train_max_steps)
        train_max_steps = None
    train_maps = training_maps(env_id, env_kwargs)
    eval_maps = {k: suite_maps(v) for k, v in suites.items()}
    check_disjoint(train_maps, eval_maps, CompareError)
    return {"env_id": env_id, "env_kwargs": env_kwargs, "train_max_steps": train_max_steps,
            "train_maps": train_maps, "eval_maps": eval_maps,
            **settings, "suites": {k: [s.to_dict() for s in v] for k, v in suites.items()}}


def _trial(out: Path, algo: str, mode: str, seed: int,
           hyperparams: Mapping[str, Mapping[str, Any]] | None) -> dict[str, Any]:
    """What one (algo, mode, seed) trial adds to the settings its comparison shares."""
    label = label_of(algo, mode)
    return {"label": label, "algo": algo, "mode": mode, "seed": seed,
            "config": str(CONFIG_DIR / f"{algo}.yml"),
            "hyperparams": dict((hyperparams or {}).get(algo) or {}),
            "out": str((out / "runs" / f"{label}-s{seed}").resolve())}


def check_compare_vec_env(vec_env: Any, modes: Sequence[str]) -> None:
    """``vec_env`` of :func:`compare`: ``dummy`` or ``native``, either for every mode in
    ``modes`` (anything else a ``CompareError`` naming it)."""
    if vec_env not in ("dummy", "native"):
        raise CompareError(f"vec_env: expected dummy or native, got {vec_env!r:.40}")


def check_compare(*, n_envs, workers, algos, modes, backend, max_steps=None, scale=1.0,
                  **counts) -> None:
    """The checks of :func:`compare`'s arguments (``counts``: the positive integers), before
    any work; :class:`CompareError` naming the parameter."""
    if not (is_real(scale) and math.isfinite(scale) and scale >= 0):
        raise CompareError(f"scale: must be a finite number >= 0, got {scale!r}")
    _check_counts(**counts, **({} if n_envs is None else {"n_envs": n_envs}),
                  **({} if max_steps is None else {"max_steps": max_steps}))
    if workers is not None and int(workers) < 1:
        raise CompareError(f"workers: must be positive, got {workers}")
    for a in algos:
        if a not in ALGOS:
            raise CompareError(f"algos: unknown algorithm {a!r} (valid: {', '.join(ALGOS)})")
    for m in modes:
        if m not in MODES:
            raise CompareError(f"modes: unknown mode {m!r} (valid: {', '.join(MODES)})")
    if backend not in ("local", "ray"):
        raise CompareError(f"backend: expected local or ray, got {backend!r}")
    if backend == "ray":
        try:
            import ray  # noqa: F401  (optional: fuzzy_gym[ray])
        except ImportError:
            raise CompareError(
                "backend: ray is not installed (pip install fuzzy_gym[ray])") from None


def _baseline_episodes(suites: Mapping[str, list[Any]], baselines: Sequence[str], episodes: int,
                       workers: int, max_steps: int | None) -> list[dict[str, Any]]:
    """Every scripted agent's episodes on every suite, each tagged with its suite."""
    out: list[dict[str, Any]] = []
    if not baselines:
        return out
    for name, scens in suites.items():
        ev = evaluate(scens, list(baselines), episodes=episodes, seed=0,
                      workers=max(1, min(workers, len(baselines))), progress=False,
                      max_steps=max_steps)
        for e in ev["episodes"]:
            e["suite"] = name
        out += ev["episodes"]
    return out


def _check_counts(**counts: Any) -> None:
    for name, value in counts.items():
        if int(value) < 1:
            raise CompareError(f"{name}: must be positive, got {value}")


def load_scenarios(field: str, suite: str) -> list[Any]:
    """The scenarios of ``suite`` (a name or a file); :class:`CompareError` naming ``field``."""
    try:
        return load_suite(suite)
    except SuiteError as exc:
        raise CompareError(f"{field}: {exc}") from None
