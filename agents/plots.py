"""Plots of episodes: trajectories of every agent over a map (``fuzzy-gym evaluate --plot``,
``fuzzy-gym plot trajectories``, ``fuzzy-gym reproduce``). The figures of the planner itself
(membership, surfaces, graph, field) are in :mod:`fuzzy_gym.plots`."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from agents.evaluate import evaluate
from fuzzy_gym import plots
from fuzzy_gym.scenario import load_scenario

__all__ = ["draw_runs", "plot_episodes", "plot_trajectories"]


def _same_map(a, b) -> bool:
    return a.arena == b.arena and a.obstacles == b.obstacles and a.goal == b.goal


def plot_trajectories(
    scenarios,
    agents=("fuzzy",),
    seed: int = 0,
    *,
    result=None,
    ax=None,
    path=None,
    title: str | None = None,
):
    """Run every agent once on every scenario and draw all paths over their (shared) map.

    ``scenarios`` must share the arena, the obstacles and the goal (e.g.
    ``fig9_s1`` and ``fig9_s2``); each start is marked ``S1``, ``S2``, ...
    ``result`` reuses an :func:`agents.evaluate.evaluate` result made with
    ``keep_trajectories=True`` instead of running the episodes again.
    """
    scen = [
        load_scenario(s)
        for s in (
            [scenarios]
            if isinstance(scenarios, (str, dict)) or hasattr(scenarios, "arena")
            else scenarios
        )
    ]
    if not scen:
        raise ValueError("plot_trajectories: no scenario given")
    for s in scen[1:]:
        if not _same_map(scen[0], s):
            raise ValueError(
                f"plot_trajectories: {s.name} does not share the map of {scen[0].name}"
            )
    agents = list(dict.fromkeys(agents))
    if result is None:
        result = evaluate(
            scen, agents, episodes=1, seed=seed, progress=False, keep_trajectories=True
        )
    lookup = {
        (e["scenario"], e["agent"]): (e, t)
        for e, t in zip(result["episodes"], result["trajectories"], strict=True)
    }
    runs = []
    for i, s in enumerate(scen):
        for a in agents:
            e, t = lookup[(s.name, a)]
            label = a if len(scen) == 1 else f"{a} from S{i + 1}"
            runs.append((label, e, t))
    if ax is None:
        fig = plots.new_figure((6.4, 6.4))
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure
    draw_runs(ax, scen[0], runs, starts=[s.start[:2] for s in scen])
    for i, s in enumerate(scen):
        ax.annotate(
            f"S{i + 1}" if len(scen) > 1 else "S",
            s.start[:2],
            xytext=(5, 5),
            textcoords="offset points",
            fontsize=10,
            weight="bold",
        )
    ax.annotate(
        "G", scen[0].goal, xytext=(6, 6), textcoords="offset points", fontsize=10, weight="bold"
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"Trajectories: {', '.join(s.name for s in scen)}")
    plots.save(fig, path)
    return fig


def file_stem(name: str) -> str:
    """A file name from a scenario name that stays in its folder: every character outside
    letters, digits, ``_ - + .`` and spaces replaced by ``_``, no leading dot, at most 100
    characters (a loaded scenario's name has no path separator: ``fuzzy_gym.scenario.check_name``;
    a ``Scenario`` built in code may not be)."""
    stem = re.sub(r"[^\w .+-]", "_", str(name))[:100].lstrip(". ") or "scenario"
    return stem.replace("..", "__")


def plot_episodes(
    result: dict[str, Any],
    scenarios: list,
    agents: list[str],
    episodes: int,
    directory: str | os.PathLike,
) -> list[Path]:
    """One PNG per (scenario, episode): the map and every agent's trajectory over it."""
    import matplotlib  # matplotlib: loaded only to draw

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use("Agg"): no GUI backend

    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    eps, trajs = result["episodes"], result["trajectories"]
    found = result.get("discoveries") or [[] for _ in eps]
    files: list[Path] = []
    per_scenario = len(agents) * episodes
    used: set[str] = set()  # the stems given so far, case-folded (one file per stem anywhere)
    for si, sc in enumerate(scenarios):
        base = stem = file_stem(sc.name)  # names that differ can clean to the same stem
        k = 0
        while stem.casefold() in used:
            k += 1
            stem = f"{base}_{k}"
        used.add(stem.casefold())
        for ei in range(episodes):
            fig, ax = plt.subplots(figsize=(6, 6))
            runs = []
            for ai, name in enumerate(agents):
                idx = si * per_scenario + ai * episodes + ei
                runs.append((name, eps[idx], trajs[idx], found[idx]))
            draw_runs(ax, sc, runs)
            ax.set_title(f"{sc.name}, episode {ei} (seed {eps[si * per_scenario + ei]['seed']})")
            path = out_dir / f"{stem}_ep{ei:03d}.png"
            try:
                fig.savefig(path, dpi=90, bbox_inches="tight")
            finally:
                plt.close(fig)
            files.append(path)
    return files


def draw_runs(ax, scenario, runs, starts=None) -> None:
    """Draw the map of ``scenario`` and trajectories ``runs`` = ``[(label, episode, (T, 2)), ...]``
    (a fourth item, a seen-mode run's discoveries ``[(obstacle, step, x, y, cx, cy), ...]``, marks
    where the robot was when each obstacle became known, with a line to it).

    ``starts`` are the start points to mark (default: the scenario's start). A scenario's
    events are drawn hatched (obstacles that appear during the episode).
    """
    from matplotlib.patches import Circle  # matplotlib: loaded only to draw
    from matplotlib.patches import Polygon as MplPolygon

    sc = scenario
    x0, y0, x1, y1 = sc.arena
    ax.add_patch(
        MplPolygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], closed=True, fill=False, lw=2)
    )
    if sc.map is not None:  # traced from an occupancy grid: the grid under the polygons
        plots.draw_grid(ax, sc.map, zorder=0)
    for o in sc.obstacles:
        ax.add_patch(MplPolygon(o, closed=True, color="0.55", alpha=0.6 if sc.map else None))
    for e in sc.events:
        ax.add_patch(MplPolygon(e.add, closed=True, facecolor="none", edgecolor="0.35", hatch="///",
                                lw=0.8))
    ax.add_patch(Circle(sc.goal, sc.goal_tolerance, color="tab:green", alpha=0.4))
    for st in starts if starts is not None else [sc.start[:2]]:
        ax.plot(st[0], st[1], "ko", ms=5)
    for label, e, t, *rest in runs:
        tag = "ok" if e["success"] else ("collision" if e["collision"] else "timeout")
        (line,) = ax.plot(t[:, 0], t[:, 1], lw=1.5,
                          label=f"{label} ({tag}, {e['path_length']:.1f} m)")
        for _i, _step, x, y, cx, cy in (rest[0] if rest else []):
            ax.plot([x, cx], [y, cy], ":", color=line.get_color(), lw=0.8)
            ax.plot(x, y, "x", color=line.get_color(), ms=5)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=8)
