"""Learning curves of what changes during training: at each evaluation point, the success rate,
the collision rate, SPL, the path ratio and the time to goal of the evaluation's episodes.

:class:`EpisodeMetrics` measures each episode of the evaluation env (the harness's metrics,
:mod:`agents.metrics`: path length against the oracle's shortest path from the start);
:func:`curve_point` turns one evaluation's episodes into a point, which
:func:`agents.train.train` appends to ``curves.json``. For a comparison, :func:`pool_curves`
pools each agent's curves over its training seeds (IQM and 95 % CI,
:func:`agents.stats.curve_estimates`) and :func:`plot_curves` draws them
(``learning_curves.png``: success, path ratio and time to goal over env steps). The
trajectory figures are in :mod:`agents.plots`."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import metrics
from agents.stats import curve_estimates

__all__ = ["CURVE_METRICS", "EpisodeMetrics", "curve_point", "pool_curves", "plot_curves"]

CURVE_METRICS = ("success", "collision", "spl", "path_ratio", "time_to_goal")
"""What each evaluation point records: success and collision rates, mean SPL, and the mean
path ratio and time to goal (env steps) of the successful episodes (None where none was)."""
#: the curves drawn beside success (:func:`plot_curves`), with their axis labels
_DRAWN = {"success": "eval success rate", "path_ratio": "path ratio (successful episodes)",
          "time_to_goal": "time to goal (env steps, successful)"}


class EpisodeMetrics(gym.Wrapper):
    """Adds ``info["episode_metrics"]`` at the end of each episode: ``success``, ``collision``
    (any contact), ``steps``, ``path_length``, ``optimal_length`` (the oracle's, from the start
    on the map at reset), ``path_ratio`` and ``time_to_goal`` (successful episodes; None
    otherwise), ``spl`` (Anderson et al. 2018, eq. 1) and ``map_seed``: the numbers the
    harness (:func:`agents.evaluate.run_episode`) records for an episode."""

    def reset(self, **kwargs):
        from agents.oracle import optimal_length  # the oracle's graph: loaded when measured

        obs, info = self.env.reset(**kwargs)
        u = self.env.unwrapped
        pose = np.array(u.robot_pose, dtype=float)
        self._last = pose[:2].copy()
        self._length, self._steps, self._collided = 0.0, 0, False
        self._optimal = optimal_length(u.scenario, start=pose[:2], obstacles=list(u.obstacles))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        u = self.env.unwrapped
        here = np.array(u.robot_pose[:2], dtype=float)
        self._length += float(np.linalg.norm(here - self._last))
        self._last = here
        self._steps += 1
        self._collided = self._collided or bool(info.get("collision", False))
        if terminated or truncated:
            success = bool(info.get("is_success", False))
            opt = self._optimal
            info = {**info, "episode_metrics": {
                "success": success, "collision": self._collided, "steps": self._steps,
                "path_length": self._length, "optimal_length": opt,
                "path_ratio": metrics.path_ratio(self._length, opt) if success else None,
                "spl": metrics.spl(success, opt, self._length),
                "time_to_goal": self._steps if success else None,
                "map_seed": getattr(u, "map_seed", None)}}
        return obs, reward, terminated, truncated, info


def _mean(values: Sequence[Any]) -> float | None:
    vals = [float(v) for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def curve_point(timesteps: int, episodes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One evaluation point from its episodes' ``episode_metrics``: ``timesteps``, the
    :data:`CURVE_METRICS` and the episodes themselves."""
    eps = [dict(e) for e in episodes]
    return {
        "timesteps": int(timesteps),
        "success": _mean([float(e["success"]) for e in eps]),
        "collision": _mean([float(e["collision"]) for e in eps]),
        "spl": _mean([e["spl"] for e in eps]),
        "path_ratio": _mean([e["path_ratio"] for e in eps]),
        "time_to_goal": _mean([e["time_to_goal"] for e in eps]),
        "episodes": eps,
    }


def pool_curves(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per label, the learning curve pooled over its runs (``results``: trial records with
    ``label`` and ``curve``): the eval points every run has, the IQM and 95 % CI of the success
    rate at each, and the per-run values; under ``metrics``, the same for every other
    :data:`CURVE_METRICS` curve all its runs have (NaN where a run had no successful episode
    at a point: left out of the IQM)."""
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
        pt, lo, hi = curve_estimates(mat)
        out[label] = {"timesteps": steps, "iqm": pt.tolist(), "lo": lo.tolist(),
                      "hi": hi.tolist(), "per_seed": mat.tolist()}
        more = {}
        for metric in CURVE_METRICS[1:]:
            if not all(metric in c for c in mine):
                continue
            at = [dict(zip(c["timesteps"], c[metric], strict=True)) for c in mine]
            mat = np.array([[np.nan if run[t] is None else run[t] for t in steps] for run in at],
                           dtype=float)
            pt, lo, hi = curve_estimates(mat)
            more[metric] = {"iqm": pt.tolist(), "lo": lo.tolist(), "hi": hi.tolist(),
                            "per_seed": mat.tolist()}
        if more:
            out[label]["metrics"] = more
    return out


def plot_curves(curves: Mapping[str, Any], path: str | os.PathLike,
                reference: Mapping[str, float] | None = None,
                metric_reference: Mapping[str, Mapping[str, float]] | None = None) -> Path | None:
    """Success rate vs env steps, IQM line and 95% CI band per agent, one panel per algorithm
    (``ppo``, ``ppo+residual`` and ``ppo+bc`` share one); below it, where the curves have them
    (``metrics``), the path ratio and the time to goal over env steps the same way; PNG at
    ``path``.

    The scripted agents' values (``reference``: success; ``metric_reference``: metric -> name
    -> value) are horizontal lines drawn above the curves (a learned curve at 1.0 does not hide
    the planner's line there), each in its own colour and dash, with its value written at the
    right edge."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[str]] = {}
    for label in curves:
        groups.setdefault(label.split("+")[0], []).append(label)
    groups = groups or {"": []}
    rows = ["success", *(m for m in _DRAWN if m != "success"
                         and any(m in (c.get("metrics") or {}) for c in curves.values()))]
    fig, axes = plt.subplots(len(rows), len(groups),
                             figsize=(6.4 * len(groups), 4.0 * len(rows)), dpi=120, squeeze=False)
    for row, metric in zip(axes, rows, strict=True):
        refs = reference if metric == "success" else (metric_reference or {}).get(metric)
        for ax, (algo, labels) in zip(row, groups.items(), strict=True):
            _panel(ax, metric, {label: curves[label] for label in labels}, refs)
            title = ("learning curves (95% stratified-bootstrap CI)" if metric == "success"
                     else f"{_DRAWN[metric]} over training")
            ax.set_title(f"{algo.upper() + ': ' if algo else ''}{title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def _panel(ax: Any, metric: str, curves: Mapping[str, Any],
           reference: Mapping[str, float] | None) -> None:
    """One panel: ``metric``'s IQM line and CI band of each curve, the scripted lines above."""
    dashes = ["--", ":", "-.", (0, (5, 1, 1, 1))]
    shown = [(n, v) for n, v in (reference or {}).items() if v is not None and np.isfinite(v)]
    drawn = 0
    for label, c in curves.items():
        est = c if metric == "success" else (c.get("metrics") or {}).get(metric)
        if est is None:
            continue
        x = np.asarray(c["timesteps"])
        y = np.asarray(est["iqm"], dtype=float)
        (line,) = ax.plot(x, y, label=label, marker="o", ms=3, color=f"C{drawn % 10}")
        ax.fill_between(x, np.asarray(est["lo"], dtype=float), np.asarray(est["hi"], dtype=float),
                        color=line.get_color(), alpha=0.2)
        drawn += 1
    for k, (name, value) in enumerate(shown):
        colour = f"C{(len(curves) + k) % 10}"
        ax.axhline(value, ls=dashes[k % len(dashes)], lw=1.8, color=colour, zorder=5,
                   label=f"{name} (scripted)")
        text = f"{name} {value:.0f}" if metric == "time_to_goal" else f"{name} {value:.2f}"
        ax.annotate(text, xy=(1.0, value), xycoords=("axes fraction", "data"),
                    xytext=(4, 0), textcoords="offset points", va="center", fontsize=7,
                    color=colour, annotation_clip=False)
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"{_DRAWN[metric]} (IQM over seeds)")
    if metric == "success":
        ax.set_ylim(-0.05, 1.1)
    ax.grid(alpha=0.3)
    if drawn or shown:
        ax.legend(loc="best", fontsize=8)
