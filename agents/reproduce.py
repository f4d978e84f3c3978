"""The paper's figures and a comparison table (``fuzzy-gym reproduce OUTDIR``).

:func:`reproduce` writes the figures of the paper (2, 5, 8, 9), the field of the U trap,
and ``results.md``: fuzzy vs APF vs the oracle on the suites ``paper`` and ``traps`` (one
episode each: all three agents are deterministic).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from agents.evaluate import evaluate, summarize
from agents.plots import plot_trajectories
from agents.suites import load_suite
from fuzzy_gym import plots
from fuzzy_gym.fuzzy import FuzzyPlanner
from fuzzy_gym.scenario import load_scenario

__all__ = ["PLOTS", "REPRODUCE_AGENTS", "REPRODUCE_SUITES", "results_markdown", "reproduce"]

PLOTS = ("membership", "surfaces", "graph", "field", "trajectories")
REPRODUCE_AGENTS = ("fuzzy", "apf", "oracle")
REPRODUCE_SUITES = ("paper", "traps")


# --- results table -------------------------------------------------------------------------


def _cell(e: dict[str, Any]) -> str:
    if e["success"]:
        r = e.get("path_ratio")
        return f"ok, {e['path_length']:.1f} m" + (f" (×{r:.2f})" if r is not None else "")
    return "collision" if e["collision"] else "timeout"


def _f(x, fmt="{:.2f}") -> str:
    return "–" if x is None else fmt.format(x)


def results_markdown(result: dict[str, Any], suites: dict[str, list], agents) -> str:
    """Markdown: per-scenario outcome of every agent, then per-suite rates and means."""
    agents = list(agents)
    by = {(e["scenario"], e["agent"]): e for e in result["episodes"]}
    lines = [
        "# Fuzzy planner vs baselines",
        "",
        "Written by `fuzzy-gym reproduce`. One episode per scenario and agent (seed 0): "
        "the fuzzy planner, the artificial potential field (APF) and the visibility-graph "
        "oracle are deterministic. A cell is the outcome, the path length and, in "
        "brackets, the ratio to the shortest path from the start (ratios just below 1: "
        "an episode ends within the goal tolerance).",
        "",
        "| suite | scenario | shortest (m) | " + " | ".join(agents) + " |",
        "|---|---|---:|" + "---|" * len(agents),
    ]
    for suite, scen in suites.items():
        for s in scen:
            first = by[(s.name, agents[0])]
            cells = [_cell(by[(s.name, a)]) for a in agents]
            lines.append(
                f"| {suite} | {s.name} | {_f(first.get('optimal_length'), '{:.1f}')} | "
                + " | ".join(cells)
                + " |"
            )
    lines += [
        "",
        "Per suite (path ratio over successful episodes; clearance in metres to the obstacles' "
        "surfaces; planner time is wall time of `predict` per step on the machine that ran it):",
        "",
        "| suite | agent | success | collision | timeout | path ratio (median) | SPL (mean) "
        "| min clearance (m) | planner µs/step |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    pct = lambda x: "–" if x is None else f"{100 * x:.0f}%"  # noqa: E731
    for suite, scen in suites.items():
        names = {s.name for s in scen}
        summ = summarize([e for e in result["episodes"] if e["scenario"] in names], agents)
        for a in agents:
            st = summ["per_agent"][a]
            lines.append(
                f"| {suite} | {a} | {pct(st['success_rate'])} | {pct(st['collision_rate'])} | "
                f"{pct(st['timeout_rate'])} | {_f(st['path_ratio_median'])} | "
                f"{_f(st['spl_mean'])} | {_f(st['min_clearance_min'])} | "
                f"{_f(st['planner_us_per_step_mean'], '{:.0f}')} |"
            )
    return "\n".join(lines) + "\n"


# --- reproduce -----------------------------------------------------------------------------


def reproduce(outdir: str | os.PathLike, progress: bool = False, log=None) -> list[Path]:
    """Write the figures and ``results.md`` into ``outdir`` (created); the paths written."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def step(name, fn):
        t0 = time.perf_counter()
        fn(out / name)
        written.append(out / name)
        if log is not None:
            print(f"wrote {out / name} ({time.perf_counter() - t0:.1f} s)", file=log)

    step("fig2_membership.png", lambda p: plots.plot_polygon_membership(path=p))
    indoor = load_scenario("indoor")
    planner = FuzzyPlanner.from_scenario(indoor)
    step("fig5_surfaces.png", lambda p: plots.plot_surfaces(planner, scenario=indoor, path=p))
    step("fig8_fuzzy_graph.png", lambda p: plots.plot_graph(planner, scenario=indoor, path=p))
    step("field_u_trap.png", lambda p: plots.plot_field("u_trap", path=p))

    suites = {name: load_suite(name) for name in REPRODUCE_SUITES}
    scen = [s for ss in suites.values() for s in ss]
    t0 = time.perf_counter()
    result = evaluate(
        scen, list(REPRODUCE_AGENTS), episodes=1, seed=0, progress=progress, keep_trajectories=True
    )
    if log is not None:
        print(
            f"evaluated {len(scen)} scenarios x {len(REPRODUCE_AGENTS)} agents "
            f"({time.perf_counter() - t0:.1f} s)",
            file=log,
        )
    fig9 = [load_scenario("fig9_s1"), load_scenario("fig9_s2")]
    have = {e["scenario"] for e in result["episodes"]}
    reuse = result if all(s.name in have for s in fig9) else None
    step(
        "fig9_trajectories.png",
        lambda p: plot_trajectories(
            fig9,
            ["fuzzy"],
            result=reuse,
            path=p,
            title="Fig. 9: fuzzy planner from S1 and S2 (fig9_s1, fig9_s2)",
        ),
    )
    md = out / "results.md"
    md.write_text(results_markdown(result, suites, REPRODUCE_AGENTS), encoding="utf-8")
    written.append(md)
    if log is not None:
        print(f"wrote {md}", file=log)
    return written


