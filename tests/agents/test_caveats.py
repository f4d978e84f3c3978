"""Warnings where a table would mislead (``agents.caveats``): said, and written into the results."""

import json

import pytest
import yaml
from tiny_setup import SMALL, fake_trial

from agents.caveats import (
    TableWarning,
    budget_caveats,
    identical_caveats,
    identical_runs,
    max_steps_caveats,
)
from agents.cli import main
from agents.evaluate import evaluate
from agents.report import aggregate
from agents.suites import load_suite


def test_budget_below_learning_starts_is_said_and_no_gradient_step_was_made(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    scen = tmp_path / "small.yaml"
    scen.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "sac"
    argv = ["train", "--algo", "sac", "--on-top", "residual", "--scenario", str(scen),
            "--timesteps", "64", "--eval-freq", "0", "--out", str(out), "--no-progress",
            "--hyperparams", "learning_starts=64", "batch_size=32", "buffer_size=1000"]
    assert main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    said = [line for line in err if line.startswith("warning: ")]
    assert said == ["warning: sac+residual: a budget of 64 env steps does not pass "
                    "learning_starts 64: no gradient step was made (the model is its random "
                    "initialisation)"]
    cfg = yaml.safe_load((out / "config.yml").read_text())
    assert [c["kind"] for c in cfg["warnings"]] == ["budget"]
    from stable_baselines3 import SAC

    assert SAC.load(str(out / "model.zip"), device="cpu")._n_updates == 0  # what it says
    # one step past learning_starts trains, and nothing is said; the config's 1,000 is read
    assert budget_caveats("sac", 65, {"learning_starts": 64}) == []
    assert budget_caveats("ppo", 10, {}) == []
    from agents.train import resolve_config

    assert "learning_starts 1,000" in resolve_config("sac", "FuzzyNav-v0",
                                                     timesteps=1000)["warnings"][0]["text"]
    assert resolve_config("sac", "FuzzyNav-v0", timesteps=1001)["warnings"] == []


def test_a_max_steps_cap_that_cuts_the_planners_episodes_names_the_suite_and_the_count():
    traps = load_suite("traps")
    ev = evaluate(traps, ["fuzzy", "oracle"], episodes=1, seed=0, progress=False, max_steps=150)
    eps = [{**e, "suite": "traps"} for e in ev["episodes"]]
    suites = {"traps": [s.to_dict() for s in traps]}
    cut = {a: sum(e["timeout"] for e in eps if e["agent"] == a) for a in ("fuzzy", "oracle")}
    assert cut["fuzzy"] >= 1 and all(s.max_steps > 150 for s in traps)
    (c,) = max_steps_caveats(eps, suites, 150)
    assert c["kind"] == "max_steps" and "on traps: it cut " in c["text"]
    assert f"{cut['fuzzy']} of the planner's (fuzzy) 4 episodes" in c["text"]
    assert (f"{cut['oracle']} of the oracle's 4 episodes" in c["text"]) == (cut["oracle"] > 0)
    assert max_steps_caveats(eps, suites, None) == []
    # a cap above every scenario's own limit cuts nothing
    assert max_steps_caveats(eps, suites, max(s.max_steps for s in traps)) == []


def test_confidence_intervals_over_identical_episodes_are_said():
    scen = load_suite("traps")[:1]
    ev = evaluate(scen, ["fuzzy", "random"], episodes=3, seed=0, progress=False, max_steps=200)
    eps = [{**e, "suite": "traps", "episode": e["seed"]} for e in ev["episodes"]]
    assert identical_runs([e for e in eps if e["agent"] == "fuzzy"], "episode")
    assert not identical_runs([e for e in eps if e["agent"] == "random"], "episode")
    assert not identical_runs([e for e in eps if e["agent"] == "fuzzy"][:1], "episode")
    table = aggregate([], eps, ["fuzzy", "random"], "traps", [scen[0].name], reps=20)
    assert table["fuzzy"]["identical_runs"] and not table["random"]["identical_runs"]
    (c,) = identical_caveats({"traps": {"agents": table}})
    assert c["text"].startswith("traps: fuzzy: every run of each scenario is identical")
    assert "the CI is over seeds of identical runs" in c["text"]


def test_compare_writes_its_warnings_into_results(tmp_path, monkeypatch, recwarn):
    """With the trials faked (no training), the baselines' real episodes on the small map: a
    cap of 20 steps cuts the planner's and the oracle's, and their two episodes are identical."""
    import agents.compare

    monkeypatch.setattr(agents.compare, "_run_trial", fake_trial([]))
    scen = tmp_path / "small.yaml"
    scen.write_text(yaml.safe_dump(SMALL))
    suite = tmp_path / "one.yaml"
    suite.write_text(yaml.safe_dump({"scenarios": [str(scen)]}))
    out = tmp_path / "cmp"
    payload = agents.compare.compare(str(suite), out, 128, seeds=1, algos=["ppo"],
                                     modes=["none"], episodes=2, max_steps=20, workers=1,
                                     reps=20, log=lambda *_: None)
    kinds = [c["kind"] for c in payload["warnings"]]
    assert kinds == ["max_steps", "identical_runs"]
    said = [str(w.message) for w in recwarn if issubclass(w.category, TableWarning)]
    assert said == [c["text"] for c in payload["warnings"]]
    md = (out / "results.md").read_text()
    assert "## Warnings" in md and "- max_steps 20 is below what the scripted agents need on " in md
    assert "2 of the planner's (fuzzy) 2 episodes and 2 of the oracle's 2 episodes" in md
    assert json.loads((out / "results.json").read_text())["warnings"] == payload["warnings"]
    assert payload["train_maps"] == {"env_id": "FuzzyNav-v0", "scenario": "small"}
    assert payload["eval_maps"] == {str(suite): {"seeds": [], "scenarios": ["small"]}}
