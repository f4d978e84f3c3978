"""Registration: ids, entry points, idempotence, fresh interpreters."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest

import fuzzy_gym
from fuzzy_gym.envs import ENTRY_POINT, env_ids, register_envs, scenario_env_id


def test_core_ids_registered():
    for env_id in ("FuzzyNav-v0", "FuzzyNav-Random-v0", "FuzzyNavGoal-v0", "FuzzyNav-UTrap-v0",
                   "FuzzyNav-Indoor-v0"):
        assert env_id in gym.envs.registry
        assert gym.spec(env_id).entry_point == ENTRY_POINT
        # the entry point applies the TimeLimit of the scenario it reads (test_time_limits.py)
        assert gym.spec(env_id).max_episode_steps is None


def test_one_id_per_bundled_scenario():
    names = [n for n in fuzzy_gym.bundled_scenarios() if n != "default"]
    assert names, "no bundled scenarios found"
    for name in names:
        env_id = scenario_env_id(name)
        assert env_id in gym.envs.registry
        env = gym.make(env_id)
        assert env.unwrapped.scenario.name == name
        env.close()
    assert "FuzzyNav-Default-v0" not in gym.envs.registry


@pytest.mark.parametrize(
    "name, env_id",
    [("u_trap", "FuzzyNav-UTrap-v0"), ("indoor", "FuzzyNav-Indoor-v0"),
     ("fig9_s1", "FuzzyNav-Fig9S1-v0"), ("narrow_gap", "FuzzyNav-NarrowGap-v0")],
)
def test_scenario_env_id(name, env_id):
    assert scenario_env_id(name) == env_id


def test_register_is_idempotent():
    before = {k: v for k, v in gym.envs.registry.items() if k.startswith("FuzzyNav")}
    register_envs()
    register_envs()
    after = {k: v for k, v in gym.envs.registry.items() if k.startswith("FuzzyNav")}
    assert before == after
    assert set(env_ids()) <= set(after)


def test_kwargs_pass_through_make():
    env = gym.make("FuzzyNav-v0", scenario="u_trap", n_beams=8, reward_type="sparse",
                   obs_type="goal")
    u = env.unwrapped
    assert u.scenario.name == "u_trap" and u.n_beams == 8 and u.reward_type == "sparse"
    assert env.observation_space["observation"].shape == (12,)  # 8 beams, heading cos/sin, v, w
    env.close()


def test_make_with_module_prefix_in_fresh_interpreter():
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('fuzzy_gym:FuzzyNav-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "print(type(env.unwrapped).__name__, obs.shape[0])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["FuzzyNavEnv", "37"]
