"""The tables of a comparison and their files: episodes aggregated per agent
(:func:`aggregate`), ``results.md`` (:func:`format_markdown`), ``results.json``, ``raw/`` and
``learning_curves.png`` written (:func:`write_results`, :func:`write_raw`); a finished run's
estimates recomputed (:func:`rerender`) and several runs merged into one (:func:`merge`).

:func:`agents.compare.compare` trains and evaluates; what it writes goes through here.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.caveats import identical_caveats, identical_runs, merged
from agents.curves import plot_curves, pool_curves
from agents.evaluate import jsonable
from agents.seed_ranges import describe
from agents.stats import STATISTIC, interval_estimates
from fuzzy_gym.files import is_inside, printable, shown

__all__ = ["aggregate", "format_markdown", "write_raw", "write_results", "rerender", "merge",
           "CompareError", "METRICS", "trial_key", "split_trial_key", "inside"]

METRICS = ("success", "collision", "path_ratio", "spl", "time_to_goal")
"""The metrics of every table, each estimated with its :data:`agents.stats.STATISTIC`."""


class CompareError(ValueError):
    """Bad comparison input, or a source that is not a finished comparison (one-line message
    that starts with the parameter's name)."""


#: what :func:`agents.compare.label_of` makes of an algorithm and a mode (``ppo``, ``sac+residual``)
_LABEL = re.compile(r"[a-z0-9]+(?:\+[a-z0-9]+)?\Z")
_SEED = re.compile(r"[0-9]{1,9}\Z")


def trial_key(label: Any, seed: Any, field: str = "sources") -> str:
    """``LABEL-sSEED`` (a file or folder name) of a trial's label and seed as read from a file;
    :class:`CompareError` naming ``field`` unless the label is one a comparison gives
    (``ALGO`` or ``ALGO+MODE``, lower-case letters and digits) and the seed an int >= 0 of at
    most 9 digits."""
    if not isinstance(label, str) or not _LABEL.match(label):
        raise CompareError(f"{field}: trial label {shown(label, 60)} is not an agent's "
                           "label (ALGO or ALGO+MODE, lower-case letters and digits)")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 10**9:
        raise CompareError(f"{field}: {label}: seed {shown(seed, 40)} is not an integer from 0 "
                           "to 999999999")
    return f"{label}-s{seed}"


def split_trial_key(key: Any, field: str = "sources") -> tuple[str, int]:
    """The label and seed of a ``LABEL-sSEED`` key read from a file (:func:`trial_key`'s
    checks, :class:`CompareError` naming ``field``)."""
    label, sep, seed = key.rpartition("-s") if isinstance(key, str) else ("", "", "")
    if not sep or not _SEED.match(seed):
        raise CompareError(f"{field}: trial {shown(key, 60)} is not LABEL-sSEED")
    trial_key(label, int(seed), field)
    return label, int(seed)


def inside(path: Path, folder: Path, field: str = "sources") -> Path:
    """``path``, built from a file's content, when it stays inside ``folder`` (symbolic links
    followed); :class:`CompareError` naming ``field`` otherwise."""
    if not is_inside(path, folder):
        raise CompareError(f"{field}: {printable(str(path), 200)} is outside "
                           f"{printable(str(folder), 200)}")
    return path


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
            "timesteps": timesteps, "identical_runs": identical_runs(eps, key),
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


def _metric(e: Mapping[str, Any], metric: str) -> float | None:
    if metric in ("success", "collision"):
        return float(bool(e[metric]))
    if metric == "path_ratio":
        return e.get("path_ratio") if e["success"] else None
    if metric == "time_to_goal":
        return float(e["steps"]) if e["success"] else None
    v = e.get(metric)
    return None if v is None else float(v)


def write_raw(out: Path, results: Sequence[Mapping[str, Any]],
               base_eps: Sequence[Mapping[str, Any]]) -> None:
    """``raw/LABEL-sSEED.json`` per trial and ``raw/baselines.json``: what the tables are
    computed from."""
    for r in results:
        path = inside(out / "raw" / f"{trial_key(r['label'], r['seed'])}.json", out / "raw")
        path.write_text(json.dumps(jsonable(r), indent=2) + "\n")
    (out / "raw" / "baselines.json").write_text(json.dumps(jsonable(base_eps), indent=2) + "\n")


def write_results(out: Path, payload: dict[str, Any], log) -> dict[str, Any]:
    """``results.md``, ``learning_curves.png``, then ``results.json`` (last, and whole: a run
    stopped while writing leaves no ``results.json`` that says it is done)."""
    (out / "results.md").write_text(format_markdown(payload))
    fuzzy = payload["agents"].get("fuzzy", {})
    ref = fuzzy.get("success", {}).get("value")
    more = {m: {"fuzzy": fuzzy[m]["value"]} for m in ("path_ratio", "time_to_goal")
            if (fuzzy.get(m) or {}).get("value") is not None}
    png = plot_curves(payload["curves"], out / "learning_curves.png",
                      reference={"fuzzy": ref} if ref is not None else None,
                      metric_reference=more)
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
    return write_results(out, payload, lambda *_: None)


def _read_source(p: Path) -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
    """A finished ``compare`` run: its ``results.json``, the raw trials it lists (files of
    earlier runs into the same folder are not its own) and its baselines' episodes."""
    try:
        pl = json.loads((p / "results.json").read_text(encoding="utf-8"))
        trials = [_read_trial(p, key) for key in pl["train"]]
        base_file = p / "raw" / "baselines.json"
        base = json.loads(base_file.read_text(encoding="utf-8")) if base_file.is_file() else []
        missing = [k for k in ("suite", "scenarios", "agents", "timesteps", "seeds", "algos",
                               "modes", "wall_s", "curves") if k not in pl]
        if missing:
            raise KeyError(", ".join(missing))
    except CompareError:
        raise
    except OSError as exc:
        raise CompareError(f"sources: cannot read {exc.filename or p} "
                           f"({exc.strerror or exc})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise CompareError(f"sources: {p / 'results.json'}: not a finished compare run "
                           f"({type(exc).__name__}: {exc})") from None
    return pl, trials, base


def _read_trial(p: Path, key: Any) -> dict[str, Any]:
    """``raw/KEY.json`` of source ``p``, a key of its ``results.json``: the key and the trial's
    own label and seed checked (:func:`trial_key`), the file inside ``raw/``."""
    split_trial_key(key)
    path = inside(p / "raw" / f"{key}.json", p / "raw")
    trial = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(trial, dict):
        raise CompareError(f"sources: {printable(str(path), 200)}: expected a trial (a mapping)")
    if trial_key(trial.get("label"), trial.get("seed")) != key:
        raise CompareError(f"sources: {printable(str(path), 200)}: holds "
                           f"{shown(trial.get('label'), 40)} seed "
                           f"{shown(trial.get('seed'), 20)}, not {key}")
    return trial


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
        if pl.get("train_maps") != first.get("train_maps"):
            raise CompareError(f"sources: {p} trained on other maps than {srcs[0]} "
                               f"({pl.get('train_maps')} vs {first.get('train_maps')})")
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
    write_raw(out, results, base_eps)
    tables = {k: {"scenarios": v, "agents": aggregate(results, base_eps, baselines, k, v, reps)}
              for k, v in suites.items()}
    payload = {
        **{k: first[k] for k in ("suite", "train_env", "train_scenario", "episodes", "backend",
                                 "max_steps")},
        **{k: first[k] for k in ("train_maps", "eval_maps") if k in first},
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
        "warnings": merged(*([c for c in pl.get("warnings", []) if c["kind"] != "identical_runs"]
                             for pl in payloads), identical_caveats(tables)),
        "merged_from": [str(p) for p in srcs],
        "models": models,
        "versions": first.get("versions", {}),
    }
    return write_results(out, payload, log)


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
        *_maps_lines(p),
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
    if p.get("warnings"):
        lines += ["", "## Warnings", "", *(f"- {c['text']}" for c in p["warnings"])]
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


def _maps_lines(p: Mapping[str, Any]) -> list[str]:
    """The line of the training maps and the suites' maps, by seed (none for a run recorded
    before they were)."""
    train, suites = p.get("train_maps"), p.get("eval_maps")
    if not train or suites is None:
        return []
    parts = []
    for name, maps in suites.items():
        ranges = ", ".join(f"{a}..{b}" for a, b in maps["seeds"])
        held = [f"seeds {ranges}"] if ranges else []
        if maps["scenarios"]:
            held.append(f"{len(maps['scenarios'])} listed scenario(s)")
        parts.append(f"`{name}` ({'; '.join(held)})")
    return [f"- maps: training on {describe(train)}; evaluation on {', '.join(parts)}; no seed "
            "in both"]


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
