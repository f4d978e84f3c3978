"""The native vector env's one exception to bit-for-bit equality (docs/env.md, "The vector
env"): a step with a contact right after compiled steps resolves the contact in a pymunk world
whose broadphase pair cache is not the single env's, so its observation and reward may differ
by the stated tolerance. Collision, ``terminated`` and ``truncated`` never differ: a contact
the single env sees, the vector env sees in the same step. Checked over many starts, goals and
maps on an occupancy-grid map (whose traced walls make such steps frequent) and on generated
maps, against ``SyncVectorEnv`` of the single envs."""

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym  # noqa: F401 (registers the ids)

#: docs/env.md's tolerance on a contact step's observation entries and reward (measured at
#: most 0.0065 and 0.0056 on the office map, 0.01 and 6e-4 on generated maps)
OBS_TOL, REWARD_TOL = 0.02, 0.02

CASES = [
    # each reset draws its own start and goal on the office map: ~35 routes, ~35 contacts,
    # 4 of them resolved apart (the exception: checked against the tolerance)
    ("FuzzyNav-Office-v0", {"random_start_goal": "both"}, 8, 300, 1, 1),
    # each reset its own generated map: ~40 maps
    ("FuzzyNav-Random-v0", {"max_steps": 150}, 16, 300, 0, 0),
]


@pytest.mark.parametrize(("env_id", "kwargs", "n", "steps", "seed", "apart"), CASES)
def test_no_contact_is_missed_and_a_contact_step_is_within_the_tolerance(
        env_id, kwargs, n, steps, seed, apart):
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    obs_n, _ = native.reset(seed=seed)
    obs_s, _ = sync.reset(seed=seed)
    assert np.array_equal(obs_n, obs_s)
    rng = np.random.default_rng(seed)
    contacts = after_compiled = inexact = 0
    compiled = np.zeros(n, dtype=bool)
    for t in range(steps):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        a[:, 0] = np.abs(a[:, 0]) * 0.9 + 0.1  # mostly forward: walls are hit
        obs_n, r_n, term_n, trunc_n, info_n = native.step(a)
        obs_s, r_s, term_s, trunc_s, info_s = sync.step(a)
        hit_n, hit_s = info_n["collision"], info_s["collision"]
        missed = np.flatnonzero(hit_s & ~hit_n).tolist()
        assert not missed, f"step {t}: sub-envs {missed} touched in the single env, not here"
        assert np.array_equal(hit_n, hit_s), f"step {t}: a contact the single env has not"
        assert np.array_equal(term_n, term_s) and np.array_equal(trunc_n, trunc_s), t
        free = ~hit_s  # no contact: every bit the single env's
        assert np.array_equal(obs_n[free], obs_s[free]) and np.array_equal(r_n[free], r_s[free])
        assert np.abs(obs_n[hit_s] - obs_s[hit_s]).max(initial=0.0) <= OBS_TOL, t
        assert np.abs(r_n[hit_s] - r_s[hit_s]).max(initial=0.0) <= REWARD_TOL, t
        contacts += int(hit_s.sum())
        inexact += int((obs_n != obs_s).any(axis=1).sum())
        after_compiled += int((hit_s & compiled).sum())
        compiled = native.unwrapped._buf["stepped"].copy()  # this step's compiled rows
        assert not (compiled & hit_n).any()  # a step with a contact is never compiled
    # contacts, many of them right after a compiled step (the case the exception is about)
    assert contacts >= 20 and after_compiled >= 10, (contacts, after_compiled)
    assert inexact >= apart
