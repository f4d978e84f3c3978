"""``fuzzy-gym study`` end to end at a tiny budget: parts, merge, models, tables from raw JSON."""

import json

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiny_setup import SMALL, TINY, fake_trial  # noqa: E402

from agents.cli import main  # noqa: E402
from agents.report import METRICS, CompareError, aggregate  # noqa: E402
from agents.study import study  # noqa: E402


@pytest.fixture
def suites(tmp_path):
    out = []
    for name, goal in (("train", [7.0, 4.0]), ("held", [7.0, 6.5])):
        scen = tmp_path / f"{name}.yaml"
        scen.write_text(yaml.safe_dump({**SMALL, "name": f"small_{name}", "goal": goal}))
        suite = tmp_path / f"{name}_suite.yaml"
        suite.write_text(yaml.safe_dump({"description": name, "scenarios": [str(scen)]}))
        out.append(str(suite))
    return out


@pytest.mark.slow
def test_study_end_to_end_tiny(tmp_path, suites):
    # one worker (the trials in this process; compare's own tests cover the pool) and small
    # rollouts and networks: what is checked is the study's bookkeeping, not learning
    out = tmp_path / "study"
    logs = []
    kw = dict(timesteps=128, sac_timesteps=64, seeds=1, suite=suites[0], also=[suites[1]],
              workers=1, eval_episodes=1, reps=50, warm_start_steps=200, hyperparams=TINY)
    payload = study(out, **kw, log=logs.append)
    agents = ["ppo", "ppo+residual", "ppo+bc", "sac", "sac+residual", "fuzzy", "apf", "oracle",
              "random"]
    assert list(payload["agents"]) == agents
    assert (list(payload["also"]) == [suites[1]]
            and list(payload["also"][suites[1]]["agents"]) == agents)
    assert (payload["agents"]["ppo"]["timesteps"] == 128
            and payload["agents"]["sac"]["timesteps"] == 64)
    assert payload["timesteps"] == [64, 128]
    assert payload["train"]["ppo+bc-s0"]["warm_start"]["demo_steps"] == 200
    # SAC's 64 steps do not pass its learning_starts of 64: said in the merged results
    assert [c["text"].split(":")[0] for c in payload["warnings"]] == ["sac", "sac+residual"]
    assert "no gradient step was made" in (out / "results.md").read_text()
    # the tables are recomputable from the raw per-seed JSON
    raw = [json.loads(f.read_text()) for f in sorted((out / "raw").glob("*-s*.json"))]
    base = json.loads((out / "raw" / "baselines.json").read_text())
    baselines = ["fuzzy", "apf", "oracle", "random"]
    for suite, names in ((suites[0], payload["scenarios"]),
                         (suites[1], payload["also"][suites[1]]["scenarios"])):
        again = aggregate(raw, base, baselines, suite, names, reps=50)
        table = payload["agents"] if suite == suites[0] else payload["also"][suite]["agents"]
        for label in agents:
            assert again[label]["pooled"] == table[label]["pooled"]
            for metric in METRICS:
                np.testing.assert_equal(
                    np.array(again[label][metric]["per_run_scenario"], dtype=float),
                    np.array(table[label][metric]["per_run_scenario"], dtype=float))
    md = (out / "results.md").read_text()
    assert "(held out)" in md and "| ppo+bc | 1 seed x 1 scenario, 128 steps |" in md
    assert "time to goal (IQM)" in md
    models = sorted(p.name for p in (out / "models").iterdir())
    assert models == ["ppo-bc-s0", "ppo-residual-s0", "sac-residual-s0"]
    cfg = yaml.safe_load((out / "models" / "ppo-residual-s0" / "config.yml").read_text())
    assert cfg["on_top"] == "residual" and cfg["on_top_safety"] is True
    # a finished study is not run again; its models evaluate from the command line
    logs.clear()
    study(out, **kw, log=logs.append)
    assert sum("exists, not run again" in m for m in logs) == 2
    # ... unless asked with other hyperparameters: refused, naming them
    with pytest.raises(CompareError, match=r"^hyperparams: .*ppo.* was run with"):
        study(out, **{**kw, "hyperparams": {**TINY, "ppo": {"n_epochs": 2}}}, log=logs.append)
    agent = f"sb3:{out / 'models' / 'ppo-residual-s0' / 'model.zip'}"
    assert main(["evaluate", "--scenario", suites[1].replace("_suite", ""), "--agent", agent,
                 "--episodes", "1", "--json", str(tmp_path / "ev.json"), "--no-progress"]) == 0
    ev = json.loads((tmp_path / "ev.json").read_text())
    assert [e["scenario"] for e in ev["episodes"]] == ["small_held"]


def test_study_bad_input(tmp_path, capsys):
    assert main(["study", "--out", str(tmp_path / "o"), "--parts", "dqn"]) == 2
    assert "--parts: unknown part 'dqn'" in capsys.readouterr().err
    assert main(["study", "--out", str(tmp_path / "o"), "--warm-start-steps", "0", "--parts",
                 "ppo"]) == 2
    assert "--warm-start-steps: must be positive" in capsys.readouterr().err
    assert main(["study", "--out", str(tmp_path / "o"), "--scale", "-1"]) == 2
    assert "--scale: must be a finite number >= 0" in capsys.readouterr().err
    assert main(["train", "--algo", "ppo", "--out", str(tmp_path / "t"), "--warm-start",
                 "dagger"]) == 2
    assert "--warm-start: expected one of none, bc" in capsys.readouterr().err


def test_study_checks_everything_before_the_first_trial(tmp_path, capsys, suites):
    out = str(tmp_path / "o")
    for extra, needle in ((["--sac-timesteps", "0"], "--sac-timesteps: must be positive"),
                          (["--max-steps", "0"], "--max-steps: must be positive"),
                          (["--also", "nosuchsuite"], "--also:")):
        assert main(["study", "--out", out, "--suite", suites[0], "--seeds", "1", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").rglob("*.json"))


def test_study_refuses_to_resume_a_part_run_with_other_settings(tmp_path, suites):
    part = tmp_path / "s" / "ppo"
    part.mkdir(parents=True)
    (part / "results.json").write_text(json.dumps(
        {"suite": suites[0], "also": {}, "seeds": 5, "max_steps": None, "timesteps": 200000,
         "scale": 1.0}))
    with pytest.raises(CompareError, match=r"^timesteps: .* was run with 200000, not 1000"):
        study(tmp_path / "s", timesteps=1000, seeds=5, suite=suites[0], also=(), parts=["ppo"])
    with pytest.raises(CompareError, match=r"^seeds: .* was run with 5, not 2"):
        study(tmp_path / "s", timesteps=200000, seeds=2, suite=suites[0], also=(), parts=["ppo"])
    # a part recorded before the residual's scale was (at 0.5 then) is not merged with 1.0
    (part / "results.json").write_text(json.dumps(
        {"suite": suites[0], "also": {}, "seeds": 5, "max_steps": None, "timesteps": 200000}))
    with pytest.raises(CompareError, match=r"^scale: .* was run with 0.5, not 1.0"):
        study(tmp_path / "s", timesteps=200000, seeds=5, suite=suites[0], also=(), parts=["ppo"])
    (part / "results.json").write_text('{"suite": "trunc')
    with pytest.raises(CompareError, match=r"^out: .*unreadable"):
        study(tmp_path / "s", seeds=5, suite=suites[0], also=(), parts=["ppo"])


def test_a_resumed_study_runs_only_the_trials_it_lacks(tmp_path, suites, monkeypatch):
    import agents.compare

    calls = []
    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial(calls, stop_at="ppo+bc"))
    out = tmp_path / "s"
    kw = dict(timesteps=128, seeds=1, suite=suites[0], also=(), parts=["ppo"], workers=1, reps=20)
    with pytest.raises(KeyboardInterrupt):
        study(out, **kw, log=lambda *_: None)
    assert calls == ["ppo-s0", "ppo+residual-s0", "ppo+bc-s0"]
    assert not (out / "ppo" / "results.json").exists()
    assert sorted(p.name for p in (out / "ppo" / "raw").glob("*.json")) == [
        "ppo+residual-s0.json", "ppo-s0.json"]
    # of the two finished trials, one is kept; the other (its record now says it ran with other
    # settings) is run again, with the one that never finished
    raw = out / "ppo" / "raw" / "ppo+residual-s0.json"
    record = json.loads(raw.read_text())
    record["fingerprint"] = "0" * 64
    raw.write_text(json.dumps(record))
    calls.clear()
    logs = []
    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial(calls))
    payload = study(out, **kw, log=logs.append)
    assert calls == ["ppo+residual-s0", "ppo+bc-s0"]
    assert any(m.startswith("kept ppo seed 0") for m in logs)
    assert payload["agents"]["ppo"]["pooled"]["episodes"] == 1
    assert payload["agents"]["ppo+bc"]["path_ratio"]["value"] == pytest.approx(1.25)
    # the maps trained on and evaluated on, recorded in the merged results
    assert payload["train_maps"] == {"env_id": "FuzzyNav-v0", "scenario": "small_train"}
    assert payload["eval_maps"] == {suites[0]: {"seeds": [], "scenarios": ["small_train"]}}
    assert json.loads((out / "results.json").read_text())["train_maps"] == payload["train_maps"]
    # a kept trial whose model is gone is run again too
    (out / "ppo" / "results.json").unlink()
    (out / "ppo" / "runs" / "ppo-s0" / "model.zip").unlink()
    calls.clear()
    study(out, **kw, log=logs.append)
    assert calls == ["ppo-s0"]
