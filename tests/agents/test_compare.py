"""``fuzzy-gym compare`` end to end with tiny budgets: train, evaluate, write the tables."""

import json

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiny_setup import TINY, fake_trial  # noqa: E402

from agents.cli import main  # noqa: E402
from agents.compare import compare, rerender  # noqa: E402

HP = {k: TINY[k] for k in ("ppo", "sac")}


def test_the_comparison_api_is_importable_from_agents_compare():
    """``agents.compare`` keeps the documented entry points and the names it always exported,
    each the very object of the module that now holds it."""
    import agents.compare as c
    from agents import curves, report, stats

    assert c.rerender is report.rerender and c.merge is report.merge
    assert c.aggregate is report.aggregate and c.CompareError is report.CompareError
    assert c.iqm is stats.iqm and c.interval_estimates is stats.interval_estimates
    assert c.pool_curves is curves.pool_curves
    assert all(hasattr(c, name) for name in c.__all__)


@pytest.mark.slow
def test_compare_end_to_end_local(tmp_path, suite):
    # the trials in this process (workers=1); the pool of spawned workers is the local side of
    # test_compare_ray_backend_matches_local
    out = tmp_path / "cmp"
    payload = compare(str(suite), out, timesteps=256, seeds=2, episodes=1, workers=1,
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
    one thread, so the Ray sweep gives the local pool's (two spawned workers) results exactly."""
    pytest.importorskip("ray", reason="ray is not installed (pip install fuzzy_gym[ray])")
    kw = dict(timesteps=128, seeds=1, algos=["ppo"], modes=["none", "residual"], eval_freq=64,
              hyperparams=HP, reps=50, baselines=["fuzzy"], workers=2, log=lambda *_: None)
    ray_out = compare(str(suite), tmp_path / "ray", backend="ray", **kw)
    local_out = compare(str(suite), tmp_path / "local", backend="local", **kw)
    assert ray_out["backend"] == "ray" and local_out["backend"] == "local"
    for label in ("ppo", "ppo+residual"):
        assert ray_out["agents"][label]["runs"] == 1
        for seed in (0,):
            a = json.loads((tmp_path / "ray" / "raw" / f"{label}-s{seed}.json").read_text())
            b = json.loads((tmp_path / "local" / "raw" / f"{label}-s{seed}.json").read_text())
            timing = ("planner_us_per_step", "wall_s", "fps")
            strip = [{k: v for k, v in e.items() if k not in timing}
                     for e in a["episodes"] + b["episodes"]]
            assert strip[:len(a["episodes"])] == strip[len(a["episodes"]):]
            assert a["curve"]["success"] == b["curve"]["success"]
            assert a["curve"]["timesteps"] == b["curve"]["timesteps"]


def test_compare_resume_runs_only_the_trials_it_lacks(tmp_path, suite, monkeypatch):
    """``fuzzy-gym compare --resume`` keeps the trials a stopped run finished with the same
    settings (the fingerprint of :func:`agents.compare.fingerprint`), as a resumed study does;
    another budget keeps none."""
    import agents.compare

    calls, calls_stop = [], []
    out = tmp_path / "cmp"

    def args(timesteps=128):
        return ["compare", "--suite", str(suite), "--out", str(out), "--timesteps",
                str(timesteps), "--seeds", "2", "--algos", "ppo", "--modes", "none",
                "--workers", "1", "--reps", "20"]

    base = args()

    def stop_at_seed_1(trial):
        calls_stop.append(trial["seed"])
        if trial["seed"] == 1:
            raise KeyboardInterrupt
        return fake_trial(calls)(trial)

    monkeypatch.setattr(agents.compare, "_run_trial", stop_at_seed_1)
    assert main(base) != 0  # stopped (the command line says "error: interrupted")
    assert calls_stop == [0, 1] and [p.name for p in (out / "raw").glob("*.json")] == [
        "ppo-s0.json"]
    calls.clear()
    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial(calls))
    assert main(base + ["--resume"]) == 0
    assert calls == ["ppo-s1"]  # seed 0 kept
    assert json.loads((out / "results.json").read_text())["seeds"] == 2
    calls.clear()
    assert main(args(timesteps=256) + ["--resume"]) == 0
    assert calls == ["ppo-s0", "ppo-s1"]  # another budget: another fingerprint, nothing kept


def _stopped_run(tmp_path, suite, monkeypatch):
    """A comparison of two trials stopped after the first (``raw/ppo-s0.json`` written), its
    command line and the folder."""
    import agents.compare

    out = tmp_path / "cmp"
    base = ["compare", "--suite", str(suite), "--out", str(out), "--timesteps", "128",
            "--seeds", "2", "--algos", "ppo", "--modes", "none", "--workers", "1", "--reps", "20"]
    calls: list[str] = []

    def stop_at_seed_1(trial):
        if trial["seed"] == 1:
            raise KeyboardInterrupt
        return fake_trial(calls)(trial)

    monkeypatch.setattr(agents.compare, "_run_trial", stop_at_seed_1)
    assert main(base) != 0
    return base, out


def test_compare_without_resume_refuses_a_folder_that_holds_a_run(tmp_path, suite,
                                                                   monkeypatch, capsys):
    """``--out`` holding a stopped or a finished run, without ``--resume``: one line naming
    ``--out`` and the ways out, exit 2, nothing trained and the record there untouched."""
    import agents.compare

    base, out = _stopped_run(tmp_path, suite, monkeypatch)
    record = (out / "raw" / "ppo-s0.json").read_bytes()
    calls: list[str] = []
    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial(calls))
    capsys.readouterr()
    assert main(base) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"error: --out: {out} holds")
    assert "1 trial record in raw/" in err and "--resume" in err and "new folder" in err
    assert calls == [] and (out / "raw" / "ppo-s0.json").read_bytes() == record
    assert main(base + ["--resume"]) == 0 and calls == ["ppo-s1"]
    assert main(base) == 2  # finished now: refused as well
    assert "results.json" in capsys.readouterr().err and calls == ["ppo-s1"]


def test_compare_resume_says_when_a_record_does_not_read(tmp_path, suite, monkeypatch, capsys):
    """A ``raw/`` record that is not JSON (or not an object) is named in one ``warning:`` line
    and its trial runs again; the readable one is kept."""
    import agents.compare

    base, out = _stopped_run(tmp_path, suite, monkeypatch)
    calls: list[str] = []
    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial(calls))
    (out / "raw" / "ppo-s1.json").write_text("[1, 2]")  # JSON, not a record
    assert main(base + ["--resume"]) == 0 and calls == ["ppo-s1"]
    (out / "raw" / "ppo-s0.json").write_text('{"label": "ppo", ')  # cut short
    capsys.readouterr()
    assert main(base + ["--resume"]) == 0 and calls == ["ppo-s1", "ppo-s0"]
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1 and str(out / "raw" / "ppo-s0.json") in lines[0]
    assert "ppo seed 0 runs again" in lines[0]


def test_compare_refuses_an_out_that_holds_a_run_before_any_work(tmp_path, suite):
    """The library call: ``out`` with a ``results.json`` and ``resume=False`` is a
    ``CompareError`` naming ``out``; nothing is written there."""
    from agents.compare import CompareError

    out = tmp_path / "done"
    out.mkdir()
    (out / "results.json").write_text("{}")
    with pytest.raises(CompareError, match=r"^out: .* holds a comparison run \(results\.json\)"):
        compare(str(suite), out, 128, seeds=1, algos=["ppo"], modes=["none"], workers=1)
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]


@pytest.mark.parametrize("sub", ["raw", "runs"])
def test_compare_refuses_an_out_whose_record_folder_is_a_file(tmp_path, suite, sub, capsys):
    """``--out`` whose ``raw`` or ``runs`` is a file (with ``--resume`` too): one line naming
    it, exit 2, no traceback, nothing written."""
    out = tmp_path / "o"
    out.mkdir()
    (out / sub).write_text("x")
    for resume in ([], ["--resume"]):
        assert main(["compare", "--suite", str(suite), "--timesteps", "128", "--seeds", "1",
                     "--algos", "ppo", "--modes", "none", "--workers", "1", "--out", str(out),
                     *resume]) == 2
        err = capsys.readouterr().err
        assert err == f"error: --out: {out / sub} exists and is not a directory\n", err
    assert sorted(p.name for p in out.iterdir()) == [sub]
