"""Warnings where a table would mislead: said as Python warnings (:class:`TableWarning`) and
written into the results (``warnings`` in ``config.yml`` and ``results.json``, a section of
``results.md``).

- a training budget that never passes the algorithm's ``learning_starts``: no gradient step
  was made, the model is its initialisation (:func:`budget_caveats`);
- a ``max_steps`` cap below what the scripted planner or oracle needs on a suite: the suite
  and how many of their episodes it cut (:func:`max_steps_caveats`);
- a confidence interval over identical runs (a deterministic agent on fixed maps: every
  episode of a scenario the same), which is no spread at all (:func:`identical_caveats`).

- training maps that hold seeds of a bundled suite (:func:`agents.seed_ranges.overlap_caveats`;
  an evaluation suite of the run itself is refused instead).

Each caveat is ``{"kind", "text"}`` (``kind``: ``budget``, ``max_steps``, ``identical_runs``,
``train_maps``).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["TableWarning", "LEARNING_STARTS", "budget_caveats", "max_steps_caveats",
           "identical_caveats", "identical_runs", "warn", "merged", "show"]

#: Stable-Baselines3's default ``learning_starts`` of the off-policy algorithms
LEARNING_STARTS = {"sac": 100, "td3": 100}
#: the scripted agents whose episodes tell what a suite needs (the planner and the oracle)
_NEEDS = {"fuzzy": "the planner's (fuzzy)", "oracle": "the oracle's"}


class TableWarning(UserWarning):
    """A result that a table would show as something it is not (module doc)."""


def budget_caveats(algo: str, timesteps: int, hyperparams: Mapping[str, Any],
                   label: str | None = None) -> list[dict[str, str]]:
    """The budget caveat of an off-policy run whose ``timesteps`` do not pass its
    ``learning_starts`` (SB3 trains once ``num_timesteps > learning_starts``)."""
    if algo not in LEARNING_STARTS:
        return []
    starts = hyperparams.get("learning_starts", LEARNING_STARTS[algo])
    try:
        starts = int(starts)
    except (TypeError, ValueError):
        return []
    if int(timesteps) > starts:
        return []
    return [{"kind": "budget",
             "text": f"{label or algo}: a budget of {int(timesteps):,} env steps does not pass "
                     f"learning_starts {starts:,}: no gradient step was made (the model is its "
                     "random initialisation)"}]


def max_steps_caveats(episodes: Sequence[Mapping[str, Any]],
                      suites: Mapping[str, Sequence[Mapping[str, Any]]],
                      max_steps: int | None) -> list[dict[str, str]]:
    """Per suite, the planner's and the oracle's episodes (``episodes``, tagged with their
    ``suite``) that the ``max_steps`` cap cut: timed out at the cap on a scenario whose own
    limit (``suites``: name -> scenario dicts) is longer."""
    if max_steps is None:
        return []
    out = []
    for suite, scens in suites.items():
        longer = {s["name"] for s in scens if int(s.get("max_steps") or 0) > int(max_steps)}
        cuts = []
        for agent, whose in _NEEDS.items():
            mine = [e for e in episodes if e["agent"] == agent and e.get("suite") == suite]
            cut = [e for e in mine if e["timeout"] and e["scenario"] in longer]
            if cut:
                cuts.append(f"{len(cut)} of {whose} {len(mine)} episodes")
        if cuts:
            out.append({"kind": "max_steps",
                        "text": f"max_steps {int(max_steps)} is below what the scripted agents "
                                f"need on {suite}: it cut {' and '.join(cuts)} (timed out at the "
                                "cap, below the scenarios' own limits)"})
    return out


def identical_runs(episodes: Iterable[Mapping[str, Any]], key: str) -> bool:
    """Whether more than one run (``key``: ``episode`` or ``train_seed``) was run and every run
    of every scenario ended the same (outcome, steps, path length)."""
    by: dict[str, set[tuple]] = {}
    runs = set()
    for e in episodes:
        runs.add(e[key])
        by.setdefault(e["scenario"], set()).add(
            (bool(e["success"]), bool(e["collision"]), e.get("steps"),
             None if e.get("path_length") is None else round(float(e["path_length"]), 9)))
    return len(runs) > 1 and bool(by) and all(len(v) == 1 for v in by.values())


def identical_caveats(tables: Mapping[str, Mapping[str, Any]]) -> list[dict[str, str]]:
    """Per suite (``tables``: name -> ``{"agents": ...}`` of :func:`agents.report.aggregate`),
    the agents whose confidence intervals are over identical runs."""
    out = []
    for suite, table in tables.items():
        same = [label for label, a in table["agents"].items() if a.get("identical_runs")]
        if same:
            out.append({"kind": "identical_runs",
                        "text": f"{suite}: {', '.join(same)}: every run of each scenario is "
                                "identical (deterministic on fixed maps): the CI is over seeds "
                                "of identical runs, not a spread"})
    return out


def merged(*lists: Iterable[Mapping[str, str]]) -> list[dict[str, str]]:
    """The caveats of several lists, each once, in order."""
    seen, out = set(), []
    for caveats in lists:
        for c in caveats:
            if c["text"] not in seen:
                seen.add(c["text"])
                out.append(dict(c))
    return out


def warn(caveats: Iterable[Mapping[str, str]]) -> None:
    """Each caveat as a :class:`TableWarning`."""
    for c in caveats:
        warnings.warn(c["text"], TableWarning, stacklevel=3)


def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
         file: Any = None, line: str | None = None) -> None:
    """``warnings.showwarning`` of the command line: a :class:`TableWarning` as one line
    ``warning: ...`` on stderr, any other warning as Python shows it."""
    import sys

    out = file if file is not None else sys.stderr
    if issubclass(category, TableWarning):
        text = " ".join(str(message).split())
        out.write(f"warning: {text}\n")
    else:
        out.write(warnings.formatwarning(message, category, filename, lineno, line))
