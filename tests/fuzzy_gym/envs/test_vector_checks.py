"""Gymnasium's checks on the native vector env.

Gymnasium 1.x has no checker for vector envs (``check_env`` takes a ``gymnasium.Env``); its
single-env checks that hold for any vector env run here on N sub-envs, and those that read
``terminated``/``truncated`` as one bool (``check_returned_data_not_reused``,
``check_environments_match``) on one sub-env. ``check_step_determinism`` is left out: its
``truncated is False`` fails on every vector env's array (``SyncVectorEnv``'s too)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import env_checker
from gymnasium.utils.env_match import check_environments_match

import fuzzy_gym  # noqa: F401 (registers the ids)

CASES = [("FuzzyNav-v0", {"max_steps": 40}), ("FuzzyNavGoal-v0", {"max_steps": 40}),
         ("FuzzyNav-Random-v0", {"num_maps": 4, "max_steps": 40}),
         ("FuzzyNav-Dynamic-v0", {"num_maps": 2, "max_steps": 40})]


def _native(env_id, n, kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _gym_warnings(caught) -> list[str]:
    return [str(w.message) for w in caught if "WARN:" in str(w.message)]


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_gymnasium_checks_pass_on_n_sub_envs(env_id, kwargs):
    venv = _native(env_id, 3, kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_reset_return_type(venv)
        env_checker.check_reset_seed_determinism(venv)  # the vector env's np_random seeded too
        env_checker.check_reset_options(venv)
        env_checker.check_reset_return_info_deprecation(venv)
        env_checker.check_seed_deprecation(venv)
        env_checker.check_space_limit(venv.observation_space, "observation")
        env_checker.check_space_limit(venv.action_space, "action")
    assert _gym_warnings(caught) == []
    venv.reset(seed=7)
    assert venv.np_random_seed == 7  # the vector env's own generator, as VectorEnv.reset seeds it


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_gymnasium_single_env_checks_pass_on_one_sub_env(env_id, kwargs):
    """``check_environments_match`` against ``SyncVectorEnv``: 300 steps of the same random
    actions (episodes of 40 steps, reset with the seed again at each end), the same
    observations, rewards, ends and infos."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_returned_data_not_reused(_native(env_id, 1, kwargs))
        sync = gym.make_vec(env_id, num_envs=1, vectorization_mode="sync", **kwargs)
        # "superset": every key of the native env's info equal in the sync env's, which may
        # also carry ``TimeLimit.truncated`` (set by a replaced ``TimeLimit``, as rl-zoo3's,
        # where another test's imports left one in place)
        check_environments_match(_native(env_id, 1, kwargs), sync, 300, seed=0,
                                 info_comparison="superset")
    assert _gym_warnings(caught) == []


def test_the_determinism_checks_catch_an_unseeded_vector_env():
    # the checks can fail here: a vector env whose reset ignores the seed is caught
    venv = _native("FuzzyNav-Random-v0", 2, {"num_maps": 4})
    real_reset = venv.reset

    def unseeded(*, seed=None, options=None):
        out = real_reset(seed=None, options=options)
        gym.vector.VectorEnv.reset(venv, seed=seed)  # its own generator seeded, not the maps
        return out

    venv.reset = unseeded
    with pytest.raises(AssertionError, match="not equivalent|not equal"):
        env_checker.check_reset_seed_determinism(venv)
    assert np.isfinite(venv.robot_pose).all()
