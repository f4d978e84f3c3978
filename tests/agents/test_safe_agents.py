"""The planner agents under the braking envelope (oracle), sb3: models with the planner's
knowledge and their safety rules' version, models without their config.yml, and the safety
benchmark."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import fuzzy_gym  # noqa: F401
from agents.bench import BenchError
from agents.bench import safety as bench_safety
from agents.cli import main
from agents.evaluate import run_episode
from agents.oracle import OraclePolicy
from agents.registry import AgentError, agent_reads_map, make_agent, sb3_safety_version
from agents.suites import generated_scenarios
from agents.train import resolve_config


def test_the_oracle_in_seen_mode_no_longer_grazes_a_wall_it_knows():
    """dynamic_10 of dynamic-100, seen mode: pure pursuit turned the robot in place while its
    lagging speed carried it into an event's wall it already knew (step 218); under the
    envelope it reaches the goal. In full mode the envelope never binds: the same episode."""
    s = generated_scenarios(1, seed=10, n_obstacles=10, concave_fraction=0.3, n_events=[1, 3])[0]
    assert s.name == "dynamic_10"
    records = {}
    for knowledge in ("seen", "full"):
        for shield in (False, True):
            env = gym.make("FuzzyNav-v0", scenario=s)
            records[knowledge, shield] = run_episode(
                env, OraclePolicy(env, knowledge=knowledge, shield=shield), 0)
    bare = records["seen", False]
    assert bare["collision"] and bare["steps"] == 218
    assert records["seen", True]["success"] and not records["seen", True]["collision"]
    assert records["full", True]["steps"] == records["full", False]["steps"] == 232
    assert records["full", True]["path_length"] == records["full", False]["path_length"]


def test_the_oracle_refuses_a_bad_shield_flag():
    env = gym.make("FuzzyNav-v0")
    with pytest.raises(TypeError, match="shield"):
        OraclePolicy(env, shield="yes")


# --- sb3: models -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def residual_model(tmp_path_factory):
    """An untrained PPO on FuzzyNav-v0's observations saved as fuzzy-gym train lays it out,
    with config.yml saying it acts on top of the planner (residual, scale 1)."""
    from stable_baselines3 import PPO

    folder = tmp_path_factory.mktemp("residual")
    model = PPO("MlpPolicy", gym.make("FuzzyNav-v0"), n_steps=64, batch_size=32, device="cpu",
                seed=0)
    model.save(folder / "model.zip")
    return folder


def _config(folder, **fields):
    base = {"algo": "ppo", "env_id": "FuzzyNav-v0", "on_top": "residual", "on_top_scale": 1.0,
            "on_top_safety": True}
    (folder / "config.yml").write_text(yaml.safe_dump({**base, **fields}))
    return str(folder / "model.zip")


def test_a_residual_model_gets_the_planners_knowledge_and_records_it(residual_model, tmp_path):
    path = _config(residual_model)
    assert agent_reads_map(f"sb3:{path}")
    out = tmp_path / "r.json"
    rc = main(["evaluate", "--scenario", "trap_appears", "--agent", f"sb3:{path}",
               "--knowledge", "seen", "--max-steps", "40", "--json", str(out), "--no-progress"])
    assert rc == 0
    episode = json.loads(out.read_text())["episodes"][0]
    assert episode["knowledge"] == "seen"
    known = {}
    for knowledge in ("seen", "full"):
        env = gym.make("FuzzyNav-v0", scenario="clutter_a")
        agent = make_agent(f"sb3:{path}", env, knowledge=knowledge)
        assert agent.fuzzy.knowledge == agent.knowledge == knowledge
        obs, _ = env.reset(seed=0)
        agent.reset(0)
        agent.predict(obs)
        known[knowledge] = len(agent.fuzzy.planner.obstacles)
        assert len(agent.known_obstacles()) == known[knowledge]
    # seen mode: the planner holds only what the lidar hit from the start
    assert 0 < known["seen"] < known["full"] == len(env.unwrapped.obstacles)


def test_the_safety_version_comes_from_config_yml(residual_model):
    assert sb3_safety_version(_config(residual_model)) == 1  # trained before the versions
    assert sb3_safety_version(_config(residual_model, on_top_safety_version=2)) == 2
    assert sb3_safety_version(_config(residual_model, on_top_safety=False)) is None
    assert sb3_safety_version(_config(residual_model, on_top="observe")) is None
    for bad in (7, "2", True):
        with pytest.raises(AgentError, match="on_top_safety_version"):
            sb3_safety_version(_config(residual_model, on_top_safety_version=bad))


def test_the_committed_residual_models_select_the_version_they_trained_with():
    # both studies' models record version 2 in their config.yml (a config without the key,
    # as older models have, selects version 1: above)
    assert sb3_safety_version("docs/study/approach/models/ppo-residual-s0/model.zip") == 2
    assert sb3_safety_version("docs/study/approach/sac/models/sac-residual-s0/model.zip") == 2


def test_a_trained_model_without_its_config_is_refused_in_one_line(residual_model, capsys):
    path = _config(residual_model)
    (residual_model / "config.yml").unlink()
    rc = main(["evaluate", "--scenario", "u_trap", "--agent", f"sb3:{path}", "--episodes", "1",
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert "config.yml is missing" in err and "model.zip" in err
    with pytest.raises(AgentError, match="config.yml is missing"):
        make_agent(f"sb3:{path}", gym.make("FuzzyNav-v0"))


def test_training_records_the_safety_version():
    residual = resolve_config("ppo", "FuzzyNav-v0", on_top="residual", timesteps=10)
    assert residual["on_top_safety"] and residual["on_top_safety_version"] == 2
    assert resolve_config("ppo", "FuzzyNav-v0", timesteps=10)["on_top_safety_version"] is None


# --- the benchmark -------------------------------------------------------------------------


def test_the_safety_benchmark_counts_collisions():
    out = bench_safety.run(episodes=2, steps=20, seed=0, log=lambda line: None)
    for agent in ("residual", "fuzzy"):
        tally = out[agent]
        assert tally["episodes"] == 2 and tally["collisions"] == 0 and tally["steps"] == 40
    # under the version-1 rules the adversary collides (narrow_gap, max_accel 0.05)
    hit = bench_safety.residual_episode("narrow_gap", {"max_accel": 0.05}, 300, version=1)
    assert hit["collision"] == 279
    rng = np.random.default_rng(0)
    for _ in range(50):
        d = bench_safety.random_dynamics(rng)
        assert all(lo <= d[k] <= hi for k, (lo, hi) in bench_safety.RANGES.items())


@pytest.mark.parametrize(("kw", "name"), [({"episodes": 0}, "episodes"), ({"steps": 1.5}, "steps"),
                                          ({"version": 3}, "version"), ({"seed": -1}, "seed")])
def test_the_safety_benchmark_refuses_bad_input(kw, name):
    with pytest.raises(BenchError, match=f"^{name}: "):
        bench_safety.run(**kw, log=lambda line: None)


def test_bench_safety_on_the_command_line(capsys):
    assert main(["bench", "safety", "--version", "0"]) == 2
    assert capsys.readouterr().err.startswith("error: --version: ")


def test_a_plain_sb3_eval_callback_model_runs_without_a_config(residual_model, tmp_path, capsys):
    # SB3's EvalCallback writes best_model.zip and evaluations.npz: no fuzzy-gym layout
    import shutil

    shutil.copy(residual_model / "model.zip", tmp_path / "best_model.zip")
    (tmp_path / "evaluations.npz").write_bytes(b"")
    rc = main(["evaluate", "--scenario", "u_trap", "--agent", f"sb3:{tmp_path / 'best_model.zip'}",
               "--episodes", "1", "--max-steps", "5", "--no-progress"])
    assert rc == 0, capsys.readouterr().err
