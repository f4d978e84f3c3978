"""The tables of a comparison (``agents.report``): episodes aggregated per agent and suite,
several runs merged into one."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from tiny_setup import TINY  # noqa: E402

from agents.compare import compare  # noqa: E402
from agents.report import CompareError, aggregate, merge  # noqa: E402

HP = {k: TINY[k] for k in ("ppo", "sac")}


def _episode(agent, scenario, success, steps, seed=None, suite=None, ratio=1.2):
    e = {"agent": agent, "scenario": scenario, "success": success, "collision": not success,
         "steps": steps, "path_ratio": ratio if success else None, "spl": 0.8 if success else 0.0,
         "episode": 0}
    if seed is not None:
        e["train_seed"] = seed
    if suite is not None:
        e["suite"] = suite
    return e


def test_aggregate_time_to_goal_and_suites():
    """Time to goal is the IQM of successful episodes' steps; each suite counts its own episodes."""
    results = [{"label": "ppo", "seed": s, "timesteps": 1000, "episodes": [
        _episode("ppo", "a", True, 100 + 10 * s, s, "gen"),
        _episode("ppo", "b", False, 500, s, "gen"),
        _episode("ppo", "a", True, 300, s, "held")]} for s in range(4)]
    base = [_episode("fuzzy", "a", True, 120, suite="gen"),
            _episode("fuzzy", "b", True, 140, suite="gen")]
    agg = aggregate(results, base, ["fuzzy"], "gen", ["a", "b"], reps=100)
    ppo = agg["ppo"]
    assert ppo["timesteps"] == 1000 and ppo["runs"] == 4
    mat = np.array(ppo["time_to_goal"]["per_run_scenario"], dtype=float)
    # b: no success
    assert mat[:, 0].tolist() == [100.0, 110.0, 120.0, 130.0] and np.isnan(mat[:, 1]).all()
    assert ppo["time_to_goal"]["value"] == pytest.approx(115.0)  # IQM of 100, 110, 120, 130
    assert ppo["success"]["value"] == pytest.approx(0.5)
    assert ppo["pooled"]["time_to_goal_median"] == pytest.approx(115.0)
    assert agg["fuzzy"]["time_to_goal"]["value"] == pytest.approx(130.0)
    held = aggregate(results, base, ["fuzzy"], "held", ["a"], reps=100)
    assert held["ppo"]["time_to_goal"]["value"] == pytest.approx(300.0)
    assert held["fuzzy"]["runs"] == 0


def test_merge_pools_sources_and_refuses_a_seed_twice(tmp_path, suite):
    """A comparison split in two runs merges into the tables one run would give."""
    kw = dict(timesteps=128, algos=["ppo"], eval_freq=64, hyperparams=HP, reps=50, workers=1,
              log=lambda *_: None)
    a = compare(str(suite), tmp_path / "a", seeds=1, modes=["none"], baselines=["fuzzy"], **kw)
    compare(str(suite), tmp_path / "b", seeds=1, modes=["residual"], baselines=(), **kw)
    merged = merge([tmp_path / "a", tmp_path / "b"], tmp_path / "m", reps=50, log=lambda *_: None)
    assert list(merged["agents"]) == ["ppo", "ppo+residual", "fuzzy"]
    assert (merged["agents"]["ppo"]["success"]["per_run_scenario"]
            == a["agents"]["ppo"]["success"]["per_run_scenario"])
    assert merged["agents"]["fuzzy"]["pooled"] == a["agents"]["fuzzy"]["pooled"]
    assert sorted(p.name for p in (tmp_path / "m" / "raw").glob("*.json")) == [
        "baselines.json", "ppo+residual-s0.json", "ppo-s0.json"]
    with pytest.raises(CompareError, match="ppo seed 0 is in more than one source"):
        merge([tmp_path / "a", tmp_path / "a"], tmp_path / "m2", log=lambda *_: None)
    with pytest.raises(CompareError, match="sources: cannot read"):
        merge([tmp_path / "nope"], tmp_path / "m3", log=lambda *_: None)
    assert merged["scale"] == 1.0
    # residuals trained at another scale are not pooled with these
    results = json.loads((tmp_path / "b" / "results.json").read_text())
    (tmp_path / "b" / "results.json").write_text(json.dumps({**results, "scale": 0.5}))
    with pytest.raises(CompareError, match="trained its residuals at scale 0.5"):
        merge([tmp_path / "a", tmp_path / "b"], tmp_path / "m4", log=lambda *_: None)


def test_merge_reads_only_the_trials_a_run_lists(tmp_path, suite):
    """A second compare into the same folder (resumed, so allowed; another budget, so nothing
    kept) leaves the first one's raw files there; a merge counts the trials of the last run
    only, and a broken results.json is one error line."""
    kw = dict(algos=["ppo"], modes=["none"], eval_freq=64, hyperparams=HP, reps=50, workers=1,
              baselines=(), log=lambda *_: None)
    compare(str(suite), tmp_path / "a", timesteps=64, seeds=2, **kw)
    compare(str(suite), tmp_path / "a", timesteps=128, seeds=1, resume=True, **kw)
    assert (tmp_path / "a" / "raw" / "ppo-s1.json").is_file()  # the first run's, stale
    merged = merge([tmp_path / "a"], tmp_path / "m", reps=50, log=lambda *_: None)
    assert merged["agents"]["ppo"]["runs"] == 1 and merged["timesteps"] == [128]
    (tmp_path / "a" / "results.json").write_text("{}")
    with pytest.raises(CompareError, match=r"^sources: .*not a finished compare run"):
        merge([tmp_path / "a"], tmp_path / "m2", log=lambda *_: None)
