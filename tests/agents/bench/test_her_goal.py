"""``benchmarks/her_goal.py``'s stated test: Fisher's exact p and the verdict over seeds."""

from __future__ import annotations

import math
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
HER = runpy.run_path(str(ROOT / "benchmarks" / "her_goal.py"), run_name="her_goal")


def _row(trained: int, untrained: int, episodes: int = 50) -> dict:
    return {"episodes": episodes, "trained": {"successes": trained},
            "untrained": {"successes": untrained}}


def test_fisher_one_sided_from_the_hypergeometric():
    # 3 of 3 against 0 of 3: only the observed table is as extreme, 1 / C(6, 3)
    assert HER["fisher_greater"](3, 0, 3) == pytest.approx(1 / math.comb(6, 3))
    # equal counts: the observed table and every more extreme one, at least one half
    assert HER["fisher_greater"](5, 5, 50) > 0.5


def test_verdict_pools_the_seeds_and_needs_every_seed_above():
    test = HER["verdict"]([_row(26, 0), _row(29, 0), _row(23, 0)])
    assert (test["trained"], test["untrained"], test["episodes"]) == (78, 0, 150)
    assert test["every_seed_above"] and test["fisher_p"] < 1e-20
    assert not HER["verdict"]([_row(26, 0), _row(2, 2)])["every_seed_above"]


def test_normalize_needs_no_goal_frame(capsys):
    with pytest.raises(SystemExit) as done:
        HER["main"](["--normalize", "--seeds", "0"])
    assert done.value.code == 2
    assert "--normalize" in capsys.readouterr().err
