"""``fuzzy-gym compare`` end to end with tiny budgets; the statistics helpers."""

import json

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiny_setup import SMALL, TINY  # noqa: E402

from agents.cli import main  # noqa: E402
from agents.compare import (  # noqa: E402
    compare,
    interval_estimates,
    iqm,
    rerender,
    stratified_bootstrap_ci,
)

HP = {k: TINY[k] for k in ("ppo", "sac")}


@pytest.fixture
def suite(tmp_path):
    scen = tmp_path / "small.yaml"
    scen.write_text(yaml.safe_dump(SMALL))
    path = tmp_path / "tiny_suite.yaml"
    path.write_text(yaml.safe_dump({"description": "one small map", "scenarios": [str(scen)]}))
    return path


def test_iqm_and_bootstrap():
    x = np.arange(8.0)
    assert iqm(x) == pytest.approx(np.mean(x[2:6]))
    assert np.isnan(iqm([np.nan]))
    lo, hi = stratified_bootstrap_ci(np.ones((4, 2)))
    assert lo == hi == 1.0
    s = np.random.default_rng(0).random((6, 3))
    est = interval_estimates(s, reps=300)
    assert est["statistic"] == "iqm" and est["ci"][0] <= est["value"] <= est["ci"][1]
    s[0, 0] = np.nan  # undefined entries (path ratio of failed runs) take the numpy path
    assert interval_estimates(s, reps=300)["method"] == "numpy"
    # success is 0/1 per episode: 3 of 4 scenarios solved by every seed is a 75 % rate, while
    # the IQM of those 0/1 values trims the failures away and says 100 %
    wins = np.tile([1.0, 1.0, 1.0, 0.0], (5, 1))
    assert interval_estimates(wins, reps=200, statistic="mean")["value"] == pytest.approx(0.75)
    assert interval_estimates(wins, reps=200, statistic="iqm")["value"] == pytest.approx(1.0)
    wins[0, 3] = np.nan
    assert interval_estimates(wins, reps=200, statistic="mean")["value"] == pytest.approx(15 / 19)
    with pytest.raises(ValueError, match="statistic"):
        interval_estimates(wins, statistic="median")


def test_interval_estimates_print_no_deprecation_noise():
    import warnings

    pytest.importorskip("rliable")
    with warnings.catch_warnings():
        # rliable's RandomState used to reach arch: a FutureWarning per call
        warnings.simplefilter("error")
        est = interval_estimates(np.random.default_rng(0).random((5, 3)), reps=100)
    assert est["method"] == "rliable"


@pytest.mark.slow
def test_compare_end_to_end_local(tmp_path, suite):
    out = tmp_path / "cmp"
    payload = compare(str(suite), out, timesteps=256, seeds=2, episodes=1, workers=2,
                      eval_freq=128, hyperparams=HP, reps=200, scale=0.7, log=lambda *_: None)
    labels = ["ppo", "ppo+residual", "sac", "sac+residual", "fuzzy", "apf", "oracle", "random"]
    assert payload["scale"] == 0.7  # the residual's scale, recorded and given to training
    config = yaml.safe_load((out / "runs" / "ppo+residual-s0" / "config.yml").read_text())
    assert config["on_top"] == "residual" and config["on_top_scale"] == 0.7
    assert list(payload["agents"]) == labels
    assert payload["train_env"] == "FuzzyNav-v0" and payload["train_scenario"] == "small"
    for label in labels[:4]:
        a = payload["agents"][label]
        assert a["runs"] == 2 and a["runs_are"] == "seeds"
        assert a["success"]["statistic"] == "mean" and a["spl"]["statistic"] == "iqm"
        assert 0.0 <= a["success"]["value"] <= 1.0
        curve = payload["curves"][label]
        assert len(curve["iqm"]) == 3 and curve["timesteps"][0] == 0  # step 0, then 2 points
        for seed in (0, 1):
            raw = json.loads((out / "raw" / f"{label}-s{seed}.json").read_text())
            assert raw["episodes"][0]["scenario"] == "small" and raw["seed"] == seed
    base = json.loads((out / "raw" / "baselines.json").read_text())
    oracle = [e for e in base if e["agent"] == "oracle"]
    pooled = payload["agents"]["oracle"]["pooled"]
    assert pooled["episodes"] == len(oracle) == 1
    assert pooled["successes"] == sum(e["success"] for e in oracle)
    assert payload["agents"]["ppo"]["pooled"]["episodes"] == 2  # 2 seeds x 1 scenario
    md = (out / "results.md").read_text()
    assert "All episodes pooled" in md and f"| oracle | 1 | {pooled['successes']} (" in md
    assert ("| oracle | 1 episode x 1 scenario |" in md
            and "| ppo | 2 seeds x 1 scenario, 256 steps |" in md)
    for label in labels:
        assert f"| {label} |" in md
    assert (out / "learning_curves.png").stat().st_size > 1000
    assert json.loads((out / "results.json").read_text())["seeds"] == 2
    again = rerender(out, reps=200)  # same estimates from the stored matrices
    assert (again["agents"]["ppo"]["success"]["value"]
            == payload["agents"]["ppo"]["success"]["value"])
    assert (out / "results.md").read_text() == md


def test_compare_bad_input(tmp_path, suite, capsys):
    base = ["compare", "--suite", str(suite), "--out", str(tmp_path / "o"), "--seeds", "1"]
    for extra, needle in (
        (["--timesteps", "0"], "--timesteps"),
        (["--timesteps", "8", "--algos", "dqn"], "--algos"),
        (["--timesteps", "8", "--backend", "slurm"], "--backend"),
        (["--timesteps", "8", "--n-envs", "0"], "--n-envs"),
        (["--timesteps", "8", "--workers", "-1"], "--workers"),
        (["--timesteps", "8", "--scale", "-1"], "--scale: must be a finite number >= 0"),
        (["--timesteps", "8", "--scale", "nan"], "--scale: must be a finite number >= 0"),
    ):
        assert main(base + extra) == 2
        assert needle in capsys.readouterr().err
    assert main(["compare", "--suite", "nope", "--timesteps", "8", "--out", str(tmp_path)]) == 2
    assert "unknown suite" in capsys.readouterr().err


@pytest.mark.slow
def test_compare_ray_backend_matches_local(tmp_path, suite):
    """Each trial a task on a local ``ray.init(num_cpus=2)``; seeded training is deterministic on
    one thread, so the Ray sweep gives the local pool's per-seed results exactly."""
    pytest.importorskip("ray", reason="ray is not installed (pip install fuzzy_gym[ray])")
    kw = dict(timesteps=128, seeds=2, algos=["ppo"], modes=["none", "residual"], eval_freq=64,
              hyperparams=HP, reps=50, baselines=["fuzzy"], workers=2, log=lambda *_: None)
    ray_out = compare(str(suite), tmp_path / "ray", backend="ray", **kw)
    local_out = compare(str(suite), tmp_path / "local", backend="local", **kw)
    assert ray_out["backend"] == "ray" and local_out["backend"] == "local"
    for label in ("ppo", "ppo+residual"):
        assert ray_out["agents"][label]["runs"] == 2
        for seed in (0, 1):
            a = json.loads((tmp_path / "ray" / "raw" / f"{label}-s{seed}.json").read_text())
            b = json.loads((tmp_path / "local" / "raw" / f"{label}-s{seed}.json").read_text())
            timing = ("planner_us_per_step", "wall_s", "fps")
            strip = [{k: v for k, v in e.items() if k not in timing}
                     for e in a["episodes"] + b["episodes"]]
            assert strip[:len(a["episodes"])] == strip[len(a["episodes"]):]
            assert a["curve"]["success"] == b["curve"]["success"]
            assert a["curve"]["timesteps"] == b["curve"]["timesteps"]


def test_scripted_reference_lines_are_drawn_above_the_learned_curves(tmp_path, monkeypatch):
    """A learned curve at 1.0 hid the planner's dashed line there: the reference lines now sit
    above the curves, in their own colours, with their values written beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.compare import plot_curves

    saved = {}
    real_savefig = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kw):
        saved["fig"] = fig
        return real_savefig(fig, path, *args, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    curves = {"ppo-residual": {"timesteps": [0, 1000, 2000], "iqm": [1.0, 1.0, 1.0],
                               "lo": [1.0] * 3, "hi": [1.0] * 3}}
    assert plot_curves(curves, tmp_path / "c.png", {"fuzzy": 1.0, "apf": 0.25}).stat().st_size > 0
    ax = saved["fig"].axes[0]
    learned = [ln for ln in ax.lines if ln.get_label() == "ppo-residual"][0]
    refs = [ln for ln in ax.lines if ln.get_label().endswith("(scripted)")]
    assert len(refs) == 2 and all(r.get_zorder() > learned.get_zorder() for r in refs)
    assert len({r.get_color() for r in refs} | {learned.get_color()}) == 3
    assert {t.get_text() for t in ax.texts} == {"fuzzy 1.00", "apf 0.25"}
    assert ax.get_ylim()[1] > 1.05  # a line at 1.0 is not on the frame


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
    from agents.compare import aggregate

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
    from agents.compare import CompareError, merge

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
    """A second compare into the same folder leaves the first one's raw files there; a merge
    counts the trials of the last run only, and a broken results.json is one error line."""
    from agents.compare import CompareError, merge

    kw = dict(algos=["ppo"], modes=["none"], eval_freq=64, hyperparams=HP, reps=50, workers=1,
              baselines=(), log=lambda *_: None)
    compare(str(suite), tmp_path / "a", timesteps=64, seeds=2, **kw)
    compare(str(suite), tmp_path / "a", timesteps=128, seeds=1, **kw)
    assert (tmp_path / "a" / "raw" / "ppo-s1.json").is_file()  # the first run's, stale
    merged = merge([tmp_path / "a"], tmp_path / "m", reps=50, log=lambda *_: None)
    assert merged["agents"]["ppo"]["runs"] == 1 and merged["timesteps"] == [128]
    (tmp_path / "a" / "results.json").write_text("{}")
    with pytest.raises(CompareError, match=r"^sources: .*not a finished compare run"):
        merge([tmp_path / "a"], tmp_path / "m2", log=lambda *_: None)


def test_curves_pool_the_eval_points_every_seed_has():
    from agents.compare import pool_curves

    runs = [{"label": "ppo", "curve": {"timesteps": [0, 100, 200], "success": [0.0, 0.5, 1.0]}},
            {"label": "ppo", "curve": {"timesteps": [100, 200], "success": [0.25, 0.75]}}]
    c = pool_curves(runs)["ppo"]
    assert c["timesteps"] == [100, 200]
    assert c["per_seed"] == [[0.5, 1.0], [0.25, 0.75]]
