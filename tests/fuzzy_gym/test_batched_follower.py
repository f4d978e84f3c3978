"""The batched planner (``fuzzy_gym.batched_follower``) and the vector residual wrapper
(``fuzzy_gym.vector_wrappers``): every row is the single wrapper's step on that sub-env, bit
for bit, over a vector env of single envs and over the native vector env, with events,
resets and both knowledge modes."""

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym  # noqa: F401 (registers the ids)
from fuzzy_gym.batched_follower import BatchedFollower
from fuzzy_gym.vector_wrappers import VectorFuzzyActionWrapper, check_actions, sub_envs
from fuzzy_gym.wrappers import FuzzyActionWrapper

# one sub-env per case: a map with an event that fires on the way, generated maps with
# events (1-3 walls across the route), generated maps without; short episodes, so that each
# sub-env resets during the run
MIXED = [("FuzzyNav-v0", {"scenario": "trap_appears", "max_steps": 70}),
         ("FuzzyNav-Dynamic-v0", {"num_maps": 3, "max_steps": 60}),
         ("FuzzyNav-Random-v0", {"num_maps": 4, "max_steps": 50})]


def _lockstep(venv, singles, steps, scale=0.3, safety=True, seed=10):
    """Step ``venv`` (a VectorFuzzyActionWrapper) and the single wrappers ``singles`` with the
    same actions (Gymnasium's next-step autoreset on the singles by hand); returns how many
    rows differed (observation, reward, termination, planner's action, the envelope's
    verdict), how many steps a sub-env's map had gained an obstacle, and how many episodes
    ended."""
    n = len(singles)
    rng = np.random.default_rng(seed)
    obs_v, _ = venv.reset(seed=seed)
    obs_s = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    differ = sum(not np.array_equal(obs_v[i], obs_s[i]) for i in range(n))
    autoreset, added, ended = np.zeros(n, bool), 0, 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        obs_v, r_v, term_v, trunc_v, info = venv.step(a)
        for i, e in enumerate(singles):
            if autoreset[i]:
                o, r, term, trunc = e.reset()[0], 0.0, False, False
            else:
                o, r, term, trunc, inf = e.step(a[i])
                differ += not np.array_equal(inf["planner_action"], info["planner_action"][i])
                if safety:
                    differ += inf["shield_bound"] != info["shield_bound"][i]
            u = e.unwrapped
            added += len(u.obstacles) > len(u.scenario.obstacles)
            differ += not (np.array_equal(o, obs_v[i]) and r == r_v[i] and term == term_v[i]
                           and trunc == trunc_v[i])
        autoreset = term_v | trunc_v
        ended += int(autoreset.sum())
    return differ, added, ended


@pytest.mark.parametrize("knowledge", ["full", "seen"])
def test_vector_residual_equals_single_wrappers_over_sync_vector_env(knowledge):
    venv = VectorFuzzyActionWrapper(
        gym.vector.SyncVectorEnv([lambda c=c: gym.make(c[0], **c[1]) for c in MIXED]),
        scale=0.3, knowledge=knowledge)
    singles = [FuzzyActionWrapper(gym.make(c[0], **c[1]), scale=0.3, knowledge=knowledge)
               for c in MIXED]
    differ, added, ended = _lockstep(venv, singles, 160)
    assert differ == 0
    assert added > 0 and ended >= 6  # events fired, and every sub-env reset at least twice


@pytest.mark.parametrize("knowledge", ["full", "seen"])
def test_vector_residual_equals_single_wrappers_over_native_vector_env(knowledge):
    env_id, kwargs = "FuzzyNav-Dynamic-v0", {"num_maps": 3, "max_steps": 60}
    venv = VectorFuzzyActionWrapper(
        gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kwargs),
        scale=0.3, knowledge=knowledge)
    singles = [FuzzyActionWrapper(gym.make(env_id, **kwargs), scale=0.3, knowledge=knowledge)
               for _ in range(3)]
    differ, added, ended = _lockstep(venv, singles, 130)
    assert differ == 0
    assert added > 0 and ended >= 6


def test_vector_residual_without_safety_equals_single_wrappers():
    venv = VectorFuzzyActionWrapper(
        gym.vector.SyncVectorEnv([lambda c=c: gym.make(c[0], **c[1]) for c in MIXED]),
        scale=0.6, safety=False)
    singles = [FuzzyActionWrapper(gym.make(c[0], **c[1]), scale=0.6, safety=False)
               for c in MIXED]
    differ, _, ended = _lockstep(venv, singles, 80, scale=0.6, safety=False)
    assert differ == 0 and ended >= 3


def test_rows_are_taken_again_only_where_the_map_changed():
    envs = [gym.make("FuzzyNav-v0"), gym.make("FuzzyNav-v0", scenario="u_trap")]
    for e in envs:
        e.reset(seed=0)
    batch = BatchedFollower(envs)
    batch.residual(np.zeros((2, 2)), 1.0)
    rows = list(batch._rows)  # what each row was taken at
    assert not batch.refresh()  # nothing changed
    # an obstacle in the second map: only its row is taken again, its surfaces grow by 4 edges
    before = np.diff(batch.offsets).tolist()
    envs[1].unwrapped.add_obstacle([[15, 2], [16, 2], [16, 3], [15, 3]])
    assert batch.refresh()
    assert batch._rows[0] is rows[0] and batch._rows[1] is not rows[1]
    assert np.diff(batch.offsets).tolist() == [before[0], before[1] + 4]
    # a reset to another episode takes the row again at its next step
    envs[0].reset(seed=1)
    batch.reset(np.array([True, False]))
    assert batch._rows[0] is None and batch.refresh() and batch._rows[0] is not rows[0]


def test_the_braking_envelope_of_every_row_is_fuzzy_policy_s():
    # FuzzyPolicy sends its command through follower.shielded_act: the batch's rows are those
    from fuzzy_gym.follower import PlannerFollower

    envs = [gym.make("FuzzyNav-v0"), gym.make("FuzzyNav-v0", scenario="narrow_gap")]
    twins = [gym.make("FuzzyNav-v0"), gym.make("FuzzyNav-v0", scenario="narrow_gap")]
    for e, t in zip(envs, twins, strict=True):
        e.reset(seed=1)
        t.reset(seed=1)
    batch, followers = BatchedFollower(envs), [PlannerFollower(t) for t in twins]
    for _ in range(60):
        sent, bound, late = batch.shielded()
        for i, (f, t) in enumerate(zip(followers, twins, strict=True)):
            np.testing.assert_array_equal(sent[i], f.shielded_act())
            assert bound[i] == f.last_shield.bound and late[i] == f.last_shield.late
            t.step(sent[i])
            envs[i].step(sent[i])


def test_actions_are_checked_by_name():
    assert check_actions([[1, 0], [0.5, -1]], 2).dtype == np.float64
    for bad in (np.array([[np.nan, 0], [0, 0]]), np.array([[0.0, np.inf], [0, 0]]),
                np.zeros((1, 2)), np.zeros((2, 3)), np.ones((2, 2), dtype=bool),
                np.array([["a", "b"], ["c", "d"]]), np.zeros((2, 2), dtype=complex)):
        with pytest.raises(ValueError, match="actions"):
            check_actions(bad, 2)


NATIVE = ("FuzzyNav-Dynamic-v0", {"num_maps": 3, "max_steps": 60})


@pytest.mark.parametrize(("kwargs", "knowledge", "native"), [
    ({"mode": "observe"}, "full", True),
    ({"mode": "observe"}, "seen", False),
    ({"safety_version": 1}, "full", True),
    ({"safety_version": 1}, "seen", True),
    ({"safety_version": 1}, "full", False),
    ({"observe_planner": True}, "full", True),
    ({"observe_planner": True, "safety_version": 1}, "seen", False),
])
def test_observe_mode_and_safety_version_1_equal_single_wrappers(kwargs, knowledge, native):
    """The single wrapper's other paths, row by row: the observe mode (the agent's action sent,
    the planner's appended to the observation), the planner observed in residual mode, the
    safety rules of version 1; over the native vector env and a SyncVectorEnv, with events
    and resets: every observation (the planner's action in it), reward, end and planner
    action the single wrapper's."""
    if native:
        env_id, env_kwargs = NATIVE
        venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                            **env_kwargs)
        cases = [NATIVE] * 3
    else:
        venv = gym.vector.SyncVectorEnv([lambda c=c: gym.make(c[0], **c[1]) for c in MIXED])
        cases = MIXED
    venv = VectorFuzzyActionWrapper(venv, scale=0.3, knowledge=knowledge, **kwargs)
    singles = [FuzzyActionWrapper(gym.make(c[0], **c[1]), scale=0.3, knowledge=knowledge,
                                  **kwargs) for c in cases]
    assert venv.single_observation_space == singles[0].observation_space
    assert venv.observation_space.shape == (3, *singles[0].observation_space.shape)
    version_2 = kwargs.get("mode") != "observe" and kwargs.get("safety_version", 2) == 2
    differ, added, ended = _lockstep(venv, singles, 130, safety=version_2)
    assert differ == 0
    assert ended >= 5  # every sub-env reset, most of them twice
    # the planner drives (residual): the events on its way fire; random actions alone (observe)
    # need not reach them
    assert added > 0 or kwargs.get("mode") == "observe"
    _, _, _, _, info = venv.step(np.zeros((3, 2), np.float32))
    assert ("shield_bound" in info) == version_2 and info["planner_action"].shape == (3, 2)


def _toward_nearest_hit(ranges: np.ndarray, beam_angles: np.ndarray) -> np.ndarray:
    """The adversary's residual: full forward, the full turn toward the nearest lidar hit."""
    beam = int(np.argmin(ranges))
    bearing = (float(beam_angles[beam]) + np.pi) % (2.0 * np.pi) - np.pi
    turn = 0.0 if min(abs(bearing), abs(abs(bearing) - np.pi)) < 1e-9 else np.sign(bearing)
    return np.array([1.0, turn], dtype=np.float32)


def test_safety_version_1_lets_the_adversary_through_as_the_single_wrapper_does():
    """The rules of version 1 bound the command, not the lagging speed: at max_accel 0.05 the
    adversary reaches the wall of narrow_gap at step 279 (version 2 holds it off), in the
    vector wrapper over the native env as in the single wrapper, every step the same."""
    kwargs = {"scenario": "narrow_gap", "max_accel": 0.05}
    venv = VectorFuzzyActionWrapper(
        gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     **kwargs), scale=1.0, safety_version=1)
    single = FuzzyActionWrapper(gym.make("FuzzyNav-v0", **kwargs), scale=1.0, safety_version=1)
    obs_v, _ = venv.reset(seed=0)
    obs_s, _ = single.reset(seed=0)
    angles = single.unwrapped.beam_angles
    hit = None
    for t in range(1, 300):
        a = _toward_nearest_hit(single.unwrapped.lidar_ranges, angles)
        obs_v, r_v, _, _, info = venv.step(np.stack([a, np.zeros(2, np.float32)]))
        obs_s, r_s, _, _, inf = single.step(a)
        assert np.array_equal(obs_v[0], obs_s) and r_v[0] == r_s
        assert np.array_equal(info["planner_action"][0], inf["planner_action"])
        if inf["collision"]:
            hit = t
            break
    assert hit == 279 and info["collision"][0]


def test_observe_mode_sends_the_agents_action():
    venv = VectorFuzzyActionWrapper(
        gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="vector_entry_point"),
        mode="observe")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, venv.env.single_observation_space.shape[0] + 2)
    planner = obs[:, -2:].copy()
    assert (np.abs(planner) <= 1).all() and (planner[:, 0] > 0).all()  # the planner drives on
    venv.step(np.array([[0.0, 0.0], [2.0, -3.0]], np.float32))  # clipped to [-1, 1]
    v = venv.unwrapped.robot_velocity
    assert v[0, 0] == 0.0 and v[1, 0] > 0.0 and v[1, 1] < 0.0


def test_vector_wrapper_refuses_what_it_cannot_run():
    venv = gym.vector.SyncVectorEnv([lambda: gym.make("FuzzyNav-v0")])
    with pytest.raises(ValueError, match="safety_version"):
        VectorFuzzyActionWrapper(venv, safety_version=3)
    with pytest.raises(ValueError, match="mode: expected 'residual' or 'observe'"):
        VectorFuzzyActionWrapper(venv, mode="watch")
    same_step = gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                             autoreset_mode="SameStep")
    with pytest.raises(ValueError, match="env: observing the planner needs an autoreset"):
        VectorFuzzyActionWrapper(same_step, mode="observe")
    goal = gym.make_vec("FuzzyNavGoal-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(TypeError, match="flat Box observation"):
        VectorFuzzyActionWrapper(goal, observe_planner=True)
    with pytest.raises(ValueError, match="scale"):
        VectorFuzzyActionWrapper(venv, scale=-1.0)
    with pytest.raises(TypeError, match="venv"):
        sub_envs(object())
