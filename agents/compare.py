"""Pure RL vs RL on top of the fuzzy planner: train over seeds, evaluate, aggregate, plot.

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
  95% CI (rliable when installed, else the numpy version here; path ratios,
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

import json
import math
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.evaluate import THREAD_VARS, evaluate, init_worker, jsonable, run_in_pool
from agents.suites import SUITE_DIR, SuiteError, load_suite
from agents.train import ALGOS, CONFIG_DIR, ON_TOP, package_versions, train
from fuzzy_gym.checks import is_real

__all__ = [
    "compare", "rerender", "merge", "aggregate", "check_compare", "load_scenarios", "pool_curves",
    "iqm", "stratified_bootstrap_ci", "interval_estimates", "label_of",
    "CompareError", "STATISTIC", "METRICS", "MODES", "BASELINES",
]

MODES = (*ON_TOP, "bc")
"""Comparison modes: the planner wrapper's (:data:`agents.train.ON_TOP`) and ``bc``."""
METRICS = ("success", "collision", "path_ratio", "spl", "time_to_goal")
BASELINES = ("fuzzy", "apf", "oracle", "random")


class CompareError(ValueError):
    """Bad comparison input (one-line message)."""


def label_of(algo: str, mode: str) -> str:
    """``ppo``, ``ppo+residual``, ``ppo+bc``: the algorithm and its mode (``none`` left out)."""
    return algo if mode == "none" else f"{algo}+{mode}"


def _mode_args(mode: str) -> tuple[str, str]:
    """``(on_top, warm_start)`` of a comparison mode: ``bc`` is a pure policy warm-started by
    behaviour cloning of the planner, the others are :data:`agents.train.ON_TOP` modes."""
    return ("none", "bc") if mode == "bc" else (mode, "none")


# --- statistics ----------------------------------------------------------------------------


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all finite entries (scipy's ``trim_mean(x, 0.25)``; NaN if none)."""
    x = np.sort(np.asarray(scores, dtype=float).ravel())
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    cut = int(0.25 * x.size)
    return float(x[cut : x.size - cut].mean())


def _mean(scores: np.ndarray) -> float:
    x = np.asarray(scores, dtype=float).ravel()
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


_STATS = {"iqm": iqm, "mean": _mean}
STATISTIC = {"success": "mean", "collision": "mean", "path_ratio": "iqm", "spl": "iqm",
             "time_to_goal": "iqm"}
"""Point estimate per metric. Success and collision are 0/1 per episode, and the IQM of 0/1
values is 0 or 1 (it trims the failures away), so they are rates (means); path ratio, SPL
and time to goal (env steps of a successful episode) are continuous scores and get the
interquartile mean that Agarwal et al. (2021) recommend."""


def stratified_bootstrap_ci(
    scores: np.ndarray, reps: int = 2000, alpha: float = 0.05, seed: int = 0, statistic: str = "iqm"
) -> tuple[float, float]:
    """Percentile CI of ``statistic`` (``iqm`` or ``mean``) of ``scores`` (runs x tasks),
    resampling runs within each task."""
    stat = _STATS[statistic]
    s = np.asarray(scores, dtype=float)
    if s.ndim == 1:
        s = s[:, None]
    rng = np.random.default_rng(seed)
    n = s.shape[0]
    idx = rng.integers(0, n, size=(reps, n, s.shape[1]))
    cols = np.arange(s.shape[1])
    stats = np.array([stat(s[i, cols]) for i in idx])
    stats = stats[np.isfinite(stats)]
    if stats.size == 0:
        return float("nan"), float("nan")
    return float(np.quantile(stats, alpha / 2)), float(np.quantile(stats, 1 - alpha / 2))


def _rliable():
    try:
        from rliable import library as rly
        from rliable import metrics as rmetrics
    except Exception:  # noqa: BLE001
        # not installed, or broken (arch 7.2 fails to import with pandas 3)
        return None
    return rly, rmetrics


def interval_estimates(scores: np.ndarray, reps: int = 2000, seed: int = 0,
                       statistic: str = "iqm") -> dict[str, Any]:
    """``{"statistic", "value", "ci": [lo, hi], "method"}`` for a runs x tasks matrix (NaN =
    undefined): the IQM or the mean with a stratified-bootstrap 95 % CI, by rliable when it
    is installed and every entry is defined, else by the numpy bootstrap above."""
    if statistic not in _STATS:
        raise ValueError(f"statistic: expected one of {', '.join(_STATS)}, got {statistic!r}")
    s = np.asarray(scores, dtype=float)
    lib = _rliable()
    if lib is not None and np.all(np.isfinite(s)) and s.size:
        rly, rmetrics = lib
        agg = rmetrics.aggregate_iqm if statistic == "iqm" else rmetrics.aggregate_mean
        with warnings.catch_warnings():
            # rliable hands its RandomState on to arch, which deprecates it (a FutureWarning on
            # every call that is rliable's to fix, not the caller's)
            warnings.filterwarnings("ignore", category=FutureWarning, module=r"arch(\.|$)")
            point, ci = rly.get_interval_estimates(
                {"x": s}, lambda x: np.array([agg(x)]), reps=reps,
                random_state=np.random.RandomState(seed),  # noqa: NPY002 - rliable's API
            )
        return {"statistic": statistic, "value": float(point["x"][0]),
                "ci": [float(ci["x"][0, 0]), float(ci["x"][1, 0])], "method": "rliable"}
    lo, hi = stratified_bootstrap_ci(s, reps=reps, seed=seed, statistic=statistic)
    return {"statistic": statistic, "value": _STATS[statistic](s), "ci": [lo, hi],
            "method": "numpy"}


def _curve_estimates(curves: np.ndarray, reps: int = 1000, seed: int = 0):
    """IQM and CI per eval point of ``curves`` (runs x points), with the numpy bootstrap (fast)."""
    pts, lo, hi = [], [], []
    for j in range(curves.shape[1]):
        pts.append(iqm(curves[:, j]))
        a, b = stratified_bootstrap_ci(curves[:, j : j + 1], reps=reps, seed=seed)
        lo.append(a)
        hi.append(b)
    return np.array(pts), np.array(lo), np.array(hi)


# --- trials --------------------------------------------------------------------------------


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
        eval_freq=trial["eval_freq"], eval_episodes=trial["eval_episodes"],
        progress_bar=False, vec_env="dummy", args={"compare_trial": trial["label"]},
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
    return {"label": trial["label"], "algo": trial["algo"], "mode": trial["mode"], "on_top": on_top,
            "seed": trial["seed"], "timesteps": trial["timesteps"], "train": res,
            "eval_seconds": time.perf_counter() - t0, "episodes": episodes, "curve": curve}


def _run_local(trials: list[dict[str, Any]], workers: int, log) -> list[dict[str, Any]]:
    if workers <= 1 or len(trials) == 1:
        out = []
        for t in trials:
            out.append(_run_trial(t))
            log(f"done {t['label']} seed {t['seed']}")
        return out
    return run_in_pool(_run_trial, trials, workers,
                       lambda t: log(f"done {t['label']} seed {t['seed']}"))


def _run_ray(trials: list[dict[str, Any]], address: str | None, workers: int,
             log) -> list[dict[str, Any]]:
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
            done, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(done[0])
            out[i] = ray.get(done[0])
            log(f"done {trials[i]['label']} seed {trials[i]['seed']}")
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
    (:class:`fuzzy_gym.wrappers.FuzzyActionWrapper`).
    """
    check_compare(timesteps=timesteps, seeds=seeds, episodes=episodes, reps=reps,
                  warm_start_steps=warm_start_steps, n_envs=n_envs, workers=workers,
                  algos=algos, modes=modes, backend=backend, max_steps=max_steps, scale=scale)
    scenarios = load_scenarios("suite", suite)
    suites = {suite: scenarios,
              **{name: load_scenarios("also", name) for name in also if name != suite}}
    common = _trial_settings(
        suite, suites, timesteps=int(timesteps), n_envs=None if n_envs is None else int(n_envs),
        eval_freq=eval_freq if eval_freq is not None else max(int(timesteps) // 10, 1),
        eval_episodes=int(eval_episodes), episodes=int(episodes), max_steps=max_steps,
        warm_start_steps=int(warm_start_steps), scale=float(scale))
    env_id = common["env_id"]
    out = Path(out)
    (out / "raw").mkdir(parents=True, exist_ok=True)
    trials = [{**common, **_trial(out, algo, mode, seed, hyperparams)}
              for algo in algos for mode in modes for seed in range(int(seeds))]
    workers = int(workers) if workers else min(len(trials), os.cpu_count() or 1)
    where = scenarios[0].name if env_id == "FuzzyNav-v0" else "random maps"
    log(f"{len(trials)} trials on {env_id} ({where}), {timesteps} steps each, backend {backend}, "
        f"{workers if backend == 'local' or address is None else 'cluster'} workers")
    t0 = time.perf_counter()
    results = (_run_ray(trials, address, workers, log) if backend == "ray"
               else _run_local(trials, workers, log))
    train_wall = time.perf_counter() - t0
    base_eps = _baseline_episodes(suites, baselines, int(episodes), workers, max_steps)
    _write_raw(out, results, base_eps)
    tables = {name: {"scenarios": [s.name for s in scens],
                     "agents": aggregate(results, base_eps, baselines, name,
                                         [s.name for s in scens], reps)}
              for name, scens in suites.items()}
    payload = {
        "suite": suite, "train_env": env_id,
        "train_scenario": scenarios[0].name if env_id == "FuzzyNav-v0" else None,
        "scenarios": tables[suite]["scenarios"], "timesteps": int(timesteps), "seeds": int(seeds),
        "episodes": int(episodes), "algos": list(algos), "modes": list(modes), "backend": backend,
        "scale": float(scale), "wall_s": train_wall, "max_steps": max_steps,
        "agents": tables[suite]["agents"],
        "also": {k: v for k, v in tables.items() if k != suite}, "curves": pool_curves(results),
        "train": {f"{r['label']}-s{r['seed']}": r["train"] for r in results},
        "versions": package_versions(),
    }
    return _write_results(out, payload, log)


def _trial_settings(suite: str, suites: Mapping[str, list[Any]], **settings) -> dict[str, Any]:
    """What every trial of a comparison shares: the training env for ``suite`` (its scenarios
    ``suites[suite]``), the ``settings``, and every suite's scenarios as dicts. ``max_steps``
    caps the random maps' episodes through the env's map keywords, or the training episodes."""
    env_id, env_kwargs = _training_env(suite, suites[suite])
    train_max_steps = settings["max_steps"]
    if env_id == "FuzzyNav-Random-v0" and train_max_steps is not None:
        env_kwargs["map_kwargs"]["max_steps"] = int(train_max_steps)
        train_max_steps = None
    return {"env_id": env_id, "env_kwargs": env_kwargs, "train_max_steps": train_max_steps,
            **settings, "suites": {k: [s.to_dict() for s in v] for k, v in suites.items()}}


def _trial(out: Path, algo: str, mode: str, seed: int,
           hyperparams: Mapping[str, Mapping[str, Any]] | None) -> dict[str, Any]:
    """What one (algo, mode, seed) trial adds to the settings its comparison shares."""
    label = label_of(algo, mode)
    return {"label": label, "algo": algo, "mode": mode, "seed": seed,
            "config": str(CONFIG_DIR / f"{algo}.yml"),
            "hyperparams": dict((hyperparams or {}).get(algo) or {}),
            "out": str((out / "runs" / f"{label}-s{seed}").resolve())}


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


def _write_raw(out: Path, results: Sequence[Mapping[str, Any]],
               base_eps: Sequence[Mapping[str, Any]]) -> None:
    """``raw/LABEL-sSEED.json`` per trial and ``raw/baselines.json``: what the tables are
    computed from."""
    for r in results:
        name = f"{r['label']}-s{r['seed']}.json"
        (out / "raw" / name).write_text(json.dumps(jsonable(r), indent=2) + "\n")
    (out / "raw" / "baselines.json").write_text(json.dumps(jsonable(base_eps), indent=2) + "\n")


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


def aggregate(results: Sequence[Mapping[str, Any]], base_eps: Sequence[Mapping[str, Any]],
              baselines: Sequence[str], suite: str, names: Sequence[str],
              reps: int = 2000) -> dict[str, Any]:
    """Per agent on ``suite``'s scenarios ``names``: the runs, the pooled counts and, per metric,
    the estimate over a runs x scenarios matrix (:func:`interval_estimates`, the matrix kept as
    ``per_run_scenario`` so that :func:`rerender` can recompute it). Episodes without a
    ``suite`` tag belong to every suite (raw files of runs before ``also`` existed)."""
    def here(e: Mapping[str, Any]) -> bool:
        return e.get("suite", suite) == suite

    agg: dict[str, Any] = {}
    for label in [*dict.fromkeys(r["label"] for r in results), *baselines]:
        if label in baselines:
            eps = [e for e in base_eps if e["agent"] == label and here(e)]
            key, timesteps = "episode", None
        else:
            mine = [r for r in results if r["label"] == label]
            eps = [e for r in mine for e in r["episodes"] if here(e)]
            key, timesteps = "train_seed", mine[0].get("timesteps")
        runs = sorted({e[key] for e in eps})
        ratios = [e["path_ratio"] for e in eps if e["success"] and e.get("path_ratio") is not None]
        steps = [e["steps"] for e in eps if e["success"]]
        a: dict[str, Any] = {
            "runs": len(runs), "runs_are": "episodes" if key == "episode" else "seeds",
            "timesteps": timesteps,
            "pooled": {
                "episodes": len(eps), "successes": sum(bool(e["success"]) for e in eps),
                "collisions": sum(bool(e["collision"]) for e in eps),
                "path_ratio_median": float(np.median(ratios)) if ratios else None,
                "time_to_goal_median": float(np.median(steps)) if steps else None,
            },
        }
        for metric in METRICS:
            mat = np.full((len(runs), len(names)), np.nan)
            for i, run_id in enumerate(runs):
                for j, s in enumerate(names):
                    vals = [_metric(e, metric) for e in eps
                            if e[key] == run_id and e["scenario"] == s]
                    vals = [v for v in vals if v is not None and np.isfinite(v)]
                    if vals:
                        mat[i, j] = float(np.mean(vals))
            est = interval_estimates(mat, reps=reps, statistic=STATISTIC[metric])
            est["per_run_scenario"] = mat.tolist()
            a[metric] = est
        agg[label] = a
    return agg


def _write_results(out: Path, payload: dict[str, Any], log) -> dict[str, Any]:
    """``results.md``, ``learning_curves.png``, then ``results.json`` (last, and whole: a run
    stopped while writing leaves no ``results.json`` that says it is done)."""
    (out / "results.md").write_text(format_markdown(payload))
    ref = payload["agents"].get("fuzzy", {}).get("success", {}).get("value")
    png = plot_curves(payload["curves"], out / "learning_curves.png",
                      reference={"fuzzy": ref} if ref is not None else None)
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(jsonable(payload), indent=2) + "\n")
    os.replace(tmp, out / "results.json")
    payload["learning_curves"] = str(png) if png else None
    log(f"wrote {out / 'results.md'}, {out / 'learning_curves.png'}, {out / 'results.json'}")
    return payload


def rerender(out: str | os.PathLike, reps: int = 2000) -> dict[str, Any]:
    """Recompute the estimates of a finished ``compare`` run from its ``results.json`` (the
    per-run, per-scenario matrices kept there) and rewrite ``results.md``/``results.json``
    and the learning curves; no training or evaluation is repeated."""
    out = Path(out)
    payload = json.loads((out / "results.json").read_text(encoding="utf-8"))
    for agents in [payload["agents"], *(t["agents"] for t in payload.get("also", {}).values())]:
        for a in agents.values():
            for metric in METRICS:
                if metric not in a:  # a results.json from before the metric existed
                    continue
                mat = np.array(a[metric]["per_run_scenario"], dtype=float)
                a[metric] = {**interval_estimates(mat, reps=reps, statistic=STATISTIC[metric]),
                             "per_run_scenario": a[metric]["per_run_scenario"]}
    return _write_results(out, payload, lambda *_: None)


def _read_source(p: Path) -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
    """A finished ``compare`` run: its ``results.json``, the raw trials it lists (files of
    earlier runs into the same folder are not its own) and its baselines' episodes."""
    try:
        pl = json.loads((p / "results.json").read_text(encoding="utf-8"))
        trials = [json.loads((p / "raw" / f"{key}.json").read_text(encoding="utf-8"))
                  for key in pl["train"]]
        base_file = p / "raw" / "baselines.json"
        base = json.loads(base_file.read_text(encoding="utf-8")) if base_file.is_file() else []
        missing = [k for k in ("suite", "scenarios", "agents", "timesteps", "seeds", "algos",
                               "modes", "wall_s", "curves") if k not in pl]
        if missing:
            raise KeyError(", ".join(missing))
    except OSError as exc:
        raise CompareError(f"sources: cannot read {exc.filename or p} "
                           f"({exc.strerror or exc})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise CompareError(f"sources: {p / 'results.json'}: not a finished compare run "
                           f"({type(exc).__name__}: {exc})") from None
    return pl, trials, base


def merge(sources: Sequence[str | os.PathLike], out: str | os.PathLike, reps: int = 2000,
          log=print, models: str | None = None) -> dict[str, Any]:
    """One comparison from several ``compare`` runs on the same suite (a study split by
    algorithm, budget or seed): the learned agents' runs of every source, the scripted
    agents of the first source that has them, the curves and training records of all.
    The estimates are recomputed from the sources' ``raw/`` episodes (seeds of one agent in
    several sources are pooled; the same seed twice is refused). ``wall_s`` is the sum;
    ``models`` names the folder of ``out`` that holds copies of the models (``results.md``
    points there instead of the sources' ``runs/``)."""
    srcs = [Path(p) for p in sources]
    if not srcs:
        raise CompareError("sources: none given")
    read = [_read_source(p) for p in srcs]
    payloads = [pl for pl, _, _ in read]
    first = payloads[0]
    suites = {first["suite"]: first["scenarios"],
              **{k: v["scenarios"] for k, v in first.get("also", {}).items()}}
    results, base_eps, baselines, seen = [], [], [], set()
    for p, (pl, trials, base) in zip(srcs, read, strict=True):
        if (pl["suite"] != first["suite"]
                or set(pl.get("also", {})) != set(suites) - {first["suite"]}):
            raise CompareError(f"sources: {p} compares on other suites than {srcs[0]}")
        if pl.get("scale", 0.5) != first.get("scale", 0.5):  # 0.5: before the scale was recorded
            raise CompareError(f"sources: {p} trained its residuals at scale "
                               f"{pl.get('scale', 0.5)}, {srcs[0]} at {first.get('scale', 0.5)}")
        if base and not baselines:
            base_eps, baselines = base, list(dict.fromkeys(e["agent"] for e in base))
        for r in trials:
            if (r["label"], r["seed"]) in seen:
                raise CompareError(f"sources: {r['label']} seed {r['seed']} is in more than one "
                                   "source")
            seen.add((r["label"], r["seed"]))
            r.setdefault("timesteps", pl["timesteps"])
            results.append(r)
    order = {label: i for i, label in
             enumerate(dict.fromkeys(a for pl in payloads for a in pl["agents"]))}
    results.sort(key=lambda r: (order.get(r["label"], len(order)), r["seed"]))
    out = Path(out)
    (out / "raw").mkdir(parents=True, exist_ok=True)
    _write_raw(out, results, base_eps)
    tables = {k: {"scenarios": v, "agents": aggregate(results, base_eps, baselines, k, v, reps)}
              for k, v in suites.items()}
    payload = {
        **{k: first[k] for k in ("suite", "train_env", "train_scenario", "episodes", "backend",
                                 "max_steps")},
        "scenarios": suites[first["suite"]],
        "timesteps": sorted({int(r["timesteps"]) for r in results}) or first["timesteps"],
        "seeds": max((pl["seeds"] for pl in payloads), default=0),
        "algos": list(dict.fromkeys(a for pl in payloads for a in pl["algos"])),
        "modes": list(dict.fromkeys(m for pl in payloads for m in pl["modes"])),
        "scale": float(first.get("scale", 0.5)),
        "wall_s": float(sum(pl["wall_s"] for pl in payloads)),
        "agents": tables[first["suite"]]["agents"],
        "also": {k: v for k, v in tables.items() if k != first["suite"]},
        "curves": pool_curves(results),
        "train": {f"{r['label']}-s{r['seed']}": r["train"] for r in results},
        "merged_from": [str(p) for p in srcs],
        "models": models,
        "versions": first.get("versions", {}),
    }
    return _write_results(out, payload, log)


def _metric(e: Mapping[str, Any], metric: str) -> float | None:
    if metric in ("success", "collision"):
        return float(bool(e[metric]))
    if metric == "path_ratio":
        return e.get("path_ratio") if e["success"] else None
    if metric == "time_to_goal":
        return float(e["steps"]) if e["success"] else None
    v = e.get(metric)
    return None if v is None else float(v)


def pool_curves(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per label, the learning curve pooled over its runs (``results``: trial records with
    ``label`` and ``curve``): the eval points every run has, the IQM and 95 % CI of the success
    rate at each, and the per-run values."""
    out: dict[str, Any] = {}
    for label in dict.fromkeys(r["label"] for r in results):
        mine = [r["curve"] for r in results
                if r["label"] == label and r["curve"] and "success" in r["curve"]]
        if not mine:
            continue
        # the eval points every seed has (a run resumed or merged may have more or fewer)
        steps = sorted(set.intersection(*(set(c["timesteps"]) for c in mine)))
        if not steps:
            continue
        at = [dict(zip(c["timesteps"], c["success"], strict=True)) for c in mine]
        mat = np.array([[run[t] for t in steps] for run in at])
        pt, lo, hi = _curve_estimates(mat)
        out[label] = {"timesteps": steps, "iqm": pt.tolist(), "lo": lo.tolist(),
                      "hi": hi.tolist(), "per_seed": mat.tolist()}
    return out


def plot_curves(curves: Mapping[str, Any], path: str | os.PathLike,
                reference: Mapping[str, float] | None = None) -> Path | None:
    """Success rate vs env steps, IQM line and 95% CI band per agent, one panel per algorithm
    (``ppo``, ``ppo+residual`` and ``ppo+bc`` share one); PNG at ``path``.

    The scripted agents' success (``reference``) are horizontal lines drawn above the curves
    (a learned curve at 1.0 does not hide the planner's line there), each in its own colour
    and dash, with its value written at the right edge."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[str]] = {}
    for label in curves:
        groups.setdefault(label.split("+")[0], []).append(label)
    groups = groups or {"": []}
    fig, axes = plt.subplots(1, len(groups), figsize=(6.4 * len(groups), 4.0), dpi=120,
                             squeeze=False)
    dashes = ["--", ":", "-.", (0, (5, 1, 1, 1))]
    shown = [(n, v) for n, v in (reference or {}).items() if v is not None and np.isfinite(v)]
    for ax, (algo, labels) in zip(axes[0], groups.items(), strict=True):
        for label in labels:
            c = curves[label]
            x = np.asarray(c["timesteps"])
            (line,) = ax.plot(x, c["iqm"], label=label, marker="o", ms=3)
            ax.fill_between(x, c["lo"], c["hi"], color=line.get_color(), alpha=0.2)
        for k, (name, value) in enumerate(shown):
            colour = f"C{(len(labels) + k) % 10}"
            ax.axhline(value, ls=dashes[k % len(dashes)], lw=1.8, color=colour, zorder=5,
                       label=f"{name} (scripted)")
            ax.annotate(f"{name} {value:.2f}", xy=(1.0, value), xycoords=("axes fraction", "data"),
                        xytext=(4, 0), textcoords="offset points", va="center", fontsize=7,
                        color=colour, annotation_clip=False)
        ax.set_xlabel("env steps")
        ax.set_ylabel("eval success rate (IQM over seeds)")
        ax.set_ylim(-0.05, 1.1)
        ax.grid(alpha=0.3)
        if labels or shown:
            ax.legend(loc="best", fontsize=8)
        ax.set_title(f"{algo.upper() + ': ' if algo else ''}learning curves "
                     "(95% stratified-bootstrap CI)",
                     fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def format_markdown(p: Mapping[str, Any]) -> str:
    """``results.md``: the header, one table per suite (the trained-on suite's first), the
    pooled counts, the versions."""
    tables = {p["suite"]: {"scenarios": p["scenarios"], "agents": p["agents"]}, **p.get("also", {})}
    methods = sorted({a[m]["method"] for t in tables.values() for a in t["agents"].values()
                      for m in METRICS if m in a})
    budgets = p["timesteps"] if isinstance(p["timesteps"], list) else [p["timesteps"]]
    lines = [
        f"# Comparison on suite `{p['suite']}`"
        + (f" (and {', '.join(f'`{k}`' for k in p['also'])})" if p.get("also") else ""),
        "",
        f"- training env: `{p['train_env']}`"
        + (f" with scenario `{p['train_scenario']}`" if p.get("train_scenario")
           else " (a new random map every reset)"),
        f"- {p['episodes']} episode(s) per scenario; {'/'.join(map(str, budgets))} env steps "
        f"per run (the runs column says which), {_seeds_text(p)} per learned agent; "
        f"max_steps {p['max_steps'] or 'from the scenarios'}; wall {p['wall_s']:.0f} s "
        f"({p['backend']})",
        "- cells: over runs x scenarios, success and collision as rates (means: each episode is 0 "
        "or 1, and an IQM of 0/1 values is 0 or 1), path ratio, SPL and time to goal (env steps) "
        f"as interquartile means; [95% stratified-bootstrap CI] ({', '.join(methods)}); learned "
        "agents' runs are seeds, scripted agents' runs are episodes; path ratio and time to goal "
        "over successful runs only",
    ]
    for name, t in tables.items():
        lines += ["", *_suite_table(name, t["scenarios"], t["agents"], trained=name == p["suite"])]
    lines += ["", f"All episodes pooled (every seed and scenario of `{p['suite']}`):", "",
              "| agent | episodes | success | collision | path ratio (median, successful) | "
              "time to goal (median steps) |",
              "|---|---:|---:|---:|---:|---:|"]
    for label, a in p["agents"].items():
        q = a.get("pooled")
        if not q:
            continue
        n = max(q["episodes"], 1)
        med = "-" if q["path_ratio_median"] is None else f"{q['path_ratio_median']:.3f}"
        ttg = q.get("time_to_goal_median")
        lines.append(f"| {label} | {q['episodes']} | "
                     f"{q['successes']} ({100 * q['successes'] / n:.0f}%) | "
                     f"{q['collisions']} ({100 * q['collisions'] / n:.0f}%) | {med} | "
                     f"{'-' if ttg is None else f'{ttg:.0f}'} |")
    models = f"`{p['models']}`" if p.get("models") else "`runs/`"
    lines += ["", "Learning curves: `learning_curves.png`; raw episodes: `raw/`; "
              f"models: {models}.", ""]
    v = p.get("versions", {})
    lines.append("Versions: " + ", ".join(f"{k} {v[k]}" for k in v if k != "platform") + ".")
    return "\n".join(lines) + "\n"


def _seeds_text(p: Mapping[str, Any]) -> str:
    """``5 seed(s)``, or ``2-5 seeds`` when the learned agents differ (a merge)."""
    counts = sorted({a["runs"] for a in p["agents"].values() if a.get("runs_are") == "seeds"})
    if len(counts) > 1:
        return f"{counts[0]}-{counts[-1]} seeds"
    return f"{counts[0] if counts else p['seeds']} seed(s)"


def _cell(est: Mapping[str, Any] | None, kind: str) -> str:
    if not est or est["value"] is None or not np.isfinite(est["value"]):
        return "-"
    v, (lo, hi) = est["value"], est["ci"]
    if kind == "pct":
        return f"{100 * v:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"
    if kind == "steps":
        return f"{v:.0f} [{lo:.0f}, {hi:.0f}]"
    return f"{v:.3f} [{lo:.3f}, {hi:.3f}]"


def _suite_table(name: str, names: Sequence[str], agents: Mapping[str, Any],
                 trained: bool) -> list[str]:
    shown = names if len(names) <= 8 else [*names[:3], "...", names[-1]]
    lines = [
        f"## `{name}`" + ("" if trained else " (held out)"),
        "",
        f"{len(names)} scenario(s): {', '.join(x if x == '...' else f'`{x}`' for x in shown)}",
        "",
        "| agent | runs | success (mean) | collision (mean) | path ratio (IQM) | SPL (IQM) | "
        "time to goal (IQM) |",
        "|---|---|---|---|---|---|---|",
    ]
    n_scen = len(names)
    for label, a in agents.items():
        unit = (a["runs_are"][:-1] if a["runs"] == 1 and a["runs_are"].endswith("s")
                else a["runs_are"])
        runs = f"{a['runs']} {unit} x {n_scen} scenario{'s' if n_scen != 1 else ''}"
        if a.get("timesteps"):
            runs += (f", {a['timesteps'] / 1000:g}k steps" if a["timesteps"] >= 1000
                     else f", {a['timesteps']} steps")
        lines.append(
            f"| {label} | {runs} | {_cell(a['success'], 'pct')} | {_cell(a['collision'], 'pct')} | "
            f"{_cell(a['path_ratio'], 'x')} | {_cell(a['spl'], 'x')} | "
            f"{_cell(a.get('time_to_goal'), 'steps')} |"
        )
    return lines
