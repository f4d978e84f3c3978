"""No map of an evaluation suite can be drawn by a training env: every suite's generated seeds
against every seed a random id draws by default."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from agents.suites import SUITE_DIR, available_suites, load_suite
from fuzzy_gym.envs import TRAIN_SEED_START, TRAIN_SEED_STOP, env_ids
from fuzzy_gym.files import read_yaml

RANDOM_IDS = [i for i in env_ids() if gym.spec(i).kwargs.get("random_map")]


def _suite_seeds() -> dict[str, range]:
    """The generated maps' seeds of every suite: ``seed .. seed + n - 1``."""
    out = {}
    for name in available_suites():
        gen = read_yaml(SUITE_DIR / f"{name}.yaml").get("generated")
        if gen:
            out[name] = range(int(gen.get("seed", 0)), int(gen.get("seed", 0)) + int(gen["n"]))
    return out


def _signature(s) -> tuple:
    return (s.start, s.goal, s.obstacles)


def test_the_suites_seeds_lie_below_the_training_range():
    seeds = _suite_seeds()
    assert set(seeds) >= {"generated-100", "dynamic-100"}
    assert seeds["generated-100"] == range(0, 100) == seeds["dynamic-100"]
    for name, r in seeds.items():
        assert r.stop <= TRAIN_SEED_START, name  # disjoint from [START, STOP)
    assert TRAIN_SEED_START < TRAIN_SEED_STOP


def test_a_default_training_env_draws_only_training_seeds():
    assert set(RANDOM_IDS) == {"FuzzyNav-Random-v0", "FuzzyNav-Dynamic-v0",
                               "FuzzyNavGoal-Random-v0"}
    suite = {_signature(s) for s in load_suite("generated-100")}
    suite_seeds = set().union(*_suite_seeds().values())
    for env_id in RANDOM_IDS:
        # a new map at every reset: seeds from TRAIN_SEED_START up
        env = gym.make(env_id)
        drawn = []
        for seed in range(8):  # the seeds make_vec_env(..., seed=0, n_envs=8) gives its envs
            env.reset(seed=seed)
            drawn.append(env.unwrapped.map_seed)
            if env_id == "FuzzyNav-Random-v0":  # the generated-100 maps' kind
                assert _signature(env.unwrapped.scenario) not in suite
        assert all(TRAIN_SEED_START <= s < TRAIN_SEED_STOP for s in drawn)
        assert not suite_seeds & set(drawn)
        # num_maps=N: the maps of seeds TRAIN_SEED_START .. + N - 1 unless start_seed says
        env = gym.make(env_id, num_maps=100)
        for seed in range(20):
            env.reset(seed=seed)
            assert TRAIN_SEED_START <= env.unwrapped.map_seed < TRAIN_SEED_START + 100
        assert env.unwrapped.start_seed == TRAIN_SEED_START


def test_an_explicit_start_seed_still_chooses():
    env = gym.make("FuzzyNav-Random-v0", num_maps=3, start_seed=0)
    seeds = set()
    for seed in range(12):
        env.reset(seed=seed)
        seeds.add(env.unwrapped.map_seed)
    assert seeds == {0, 1, 2}  # the user's choice: the test maps, if asked for
    np.testing.assert_equal(env.unwrapped.scenario.obstacles,
                            load_suite("generated-100")[env.unwrapped.map_seed].obstacles)
