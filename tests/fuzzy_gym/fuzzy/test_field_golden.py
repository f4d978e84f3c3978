"""The compiled field against its recording in ``tests/fuzzy_gym/data/field_golden.npz``
(first recorded from the numpy field the kernel replaced; regenerated when the guide's floor
was added, the rules' own field kept where the floor changes it, and when Rule III and the
guide took the local reach of ``fuzzy_gym.fuzzy.reach``;
``python tests/fuzzy_gym/data/regenerate_field.py`` rewrites it, for a deliberate change of
the field)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from fuzzy_gym import FuzzyPlanner

DATA = Path(__file__).parents[1] / "data"
GOLDEN = np.load(DATA / "field_golden.npz")
_spec = importlib.util.spec_from_file_location("regenerate_field", DATA / "regenerate_field.py")
regenerate_field = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(regenerate_field)

# Points where the kernel may differ from the recording, with the reason (an exact tie broken
# another way). Keyed by map label: {point index: reason}.
EXCEPTIONS: dict[str, dict[int, str]] = {}


@pytest.mark.parametrize("i", range(len(GOLDEN["labels"])), ids=list(GOLDEN["labels"]))
def test_field_matches_the_recorded_field(i):
    label = str(GOLDEN["labels"][i])
    lo, hi = GOLDEN["offsets"][i], GOLDEN["offsets"][i + 1]
    pts = GOLDEN["points"][lo:hi].astype(np.float64)
    planner = FuzzyPlanner.from_scenario(regenerate_field.scenario_for(label))
    v = planner.velocity(pts)
    w = planner.rule_weights(pts)
    got = np.c_[v, np.stack([w[name] for name in GOLDEN["weight_names"]], axis=1)]
    want = np.c_[GOLDEN["velocity"][lo:hi], GOLDEN["weights"][lo:hi]]
    bad = np.flatnonzero(np.abs(got - want).max(axis=1) > 1e-9)
    allowed = EXCEPTIONS.get(label, {})
    unexpected = [int(k) for k in bad if int(k) not in allowed]
    assert not unexpected, (f"{label}: {len(unexpected)} of {len(pts)} points differ, first "
                            f"{unexpected[:5]}: got {got[unexpected[0]].tolist()}, recorded "
                            f"{want[unexpected[0]].tolist()}")
    assert len(pts) >= 1500


@pytest.mark.parametrize("i", range(len(GOLDEN["labels"])), ids=list(GOLDEN["labels"]))
def test_rules_alone_match_the_recorded_rules_field(i):
    # guide_floor=0 is the field of eqs. 13-17 alone: the recording where the floor did not act,
    # the recorded rules' velocity where it did
    label = str(GOLDEN["labels"][i])
    lo, hi = GOLDEN["offsets"][i], GOLDEN["offsets"][i + 1]
    pts = GOLDEN["points"][lo:hi].astype(np.float64)
    planner = FuzzyPlanner.from_scenario(regenerate_field.scenario_for(label), guide_floor=0.0)
    want = GOLDEN["velocity"][lo:hi].copy()
    floored = GOLDEN["floored"][(GOLDEN["floored"] >= lo) & (GOLDEN["floored"] < hi)]
    want[floored - lo] = GOLDEN["velocity_rules"][np.searchsorted(GOLDEN["floored"], floored)]
    bad = np.flatnonzero(np.abs(planner.velocity(pts) - want).max(axis=1) > 1e-9)
    assert not len(bad), (f"{label}: {len(bad)} of {len(pts)} points differ, first "
                          f"{bad[:5].tolist()}")
    assert 0 < len(floored) < 0.2 * len(pts)  # the floor acts at some points, not most
