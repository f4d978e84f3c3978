"""PlannerFollower: the planner kept in step with the map at the cost of a look, and the
command and nearest surfaces of one compiled call at the robot's state."""

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym  # noqa: F401  (registers the ids)
from fuzzy_gym.control import velocity_to_action
from fuzzy_gym.follower import NEAREST, PlannerFollower
from fuzzy_gym.geometry import arena_segments, polygon_segments

# a 1 m square on the default map, clear of its start and goal
SQUARE = [[9.0, 14.0], [10.0, 14.0], [10.0, 15.0], [9.0, 15.0]]


def _follower(knowledge="full"):
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    return env, PlannerFollower(env, knowledge)


def test_the_command_is_the_unicycle_tracking_of_the_reference_velocity():
    env, f = _follower()
    u = env.unwrapped
    for _ in range(40):
        a = f.act()
        want = velocity_to_action(f.reference_velocity(), u.robot_pose, u.max_speed,
                                  u.max_turn_rate)
        np.testing.assert_allclose(a, want, rtol=0, atol=1e-6)
        assert a.dtype == np.float32 and a is not f.act()  # a new array each time
        env.step(a)


def test_an_added_obstacle_is_noticed_and_the_nearest_surfaces_follow_it():
    env, f = _follower()
    u = env.unwrapped
    f.observe(nearest=True)
    planner = f.planner
    before = f.inputs()
    assert f.in_step() and len(before.r) == NEAREST
    r, alpha = planner.nearest_surfaces(u.robot_pose[:2])
    assert np.array_equal(before.r, r) and np.array_equal(before.alpha, alpha)
    x, y = u.robot_pose[:2]
    block = [[x + 0.6, y - 0.5], [x + 1.2, y - 0.5], [x + 1.2, y + 0.5], [x + 0.6, y + 0.5]]
    u.add_obstacle(block)
    assert not f.in_step()
    assert f.refresh() and not f.refresh()  # extended once, then in step
    # the addition goes to a copy: the env's map cache keeps the planner as built
    extended = f.planner
    assert extended is not planner and len(extended.obstacles) == len(u.obstacles)
    assert len(planner.obstacles) == len(u.obstacles) - 1
    after = f.inputs()  # the look before the obstacle is not reused
    r, alpha = extended.nearest_surfaces(u.robot_pose[:2])
    assert np.array_equal(after.r, r) and np.array_equal(after.alpha, alpha)
    assert after.r[0] < before.r[0]  # the block is 0.6 m ahead: nearer than anything before
    segs = np.concatenate([polygon_segments(u.obstacles), arena_segments(u.scenario.arena)])
    assert np.array_equal(f.segments(), segs)


def test_a_reset_keeps_the_planner_of_the_same_map_and_rebuilds_after_an_addition():
    env, f = _follower()
    f.act()
    planner = f.planner
    env.reset(seed=0)
    f.reset()
    f.act()
    assert f.planner is planner  # the same scenario and the same obstacle arrays
    env.unwrapped.add_obstacle(SQUARE)
    f.act()
    extended = f.planner  # a copy extended; the cached planner stays as built
    assert extended is not planner and len(extended.obstacles) == len(env.unwrapped.obstacles)
    assert len(planner.obstacles) == len(env.unwrapped.obstacles) - 1
    env.reset(seed=0)  # the added square is gone: one obstacle fewer
    f.reset()
    assert not f.in_step()
    f.act()
    assert f.planner is planner  # the map's planner as built, from the env's map cache
    assert len(f.planner.obstacles) == len(env.unwrapped.obstacles)


def test_seen_mode_sees_each_hit_once_per_step():
    env, f = _follower("seen")
    f.act()
    first_hit = list(dict.fromkeys(i for i in env.unwrapped.lidar_hits.tolist() if i >= 0))
    assert first_hit and [d[0] for d in f.map.discoveries] == first_hit
    assert len(f.planner.obstacles) == len(first_hit)
    f.shielded_act()
    assert len(f.map.discoveries) == len(first_hit)  # the same step: nothing new


def test_the_one_call_steps_send_what_the_separate_calls_send():
    """The residual's step (the planner's command, its nearest surfaces and the safety rules of
    version 2 in one compiled call) and the scripted policy's (the command and the braking
    envelope in one) agree bit for bit with the look, the inputs and the rules taken apart,
    on a path that an added obstacle and random residuals push into the rules."""
    env, f = _follower()
    _, twin = _follower()  # the same map and start: the separate calls
    u, v = env.unwrapped, twin.env.unwrapped
    rng = np.random.default_rng(3)
    changed = 0
    for t in range(150):
        if t == 20:
            x, y = u.robot_pose[:2]
            block = [[x + 1.0, y - 0.5], [x + 1.6, y - 0.5], [x + 1.6, y + 0.5], [x + 1.0, y + 0.5]]
            u.add_obstacle(block)
            v.add_obstacle(block)
        a = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        scale = 1.0 if t % 2 else 0.37  # a scale that rounds in float32, and the default
        got, planner_action = f._residual_at(float(a[0]), float(a[1]), scale)
        p = twin.observe(nearest=True)
        combined = np.clip(p + scale * a, -1.0, 1.0)  # float32, as the wrapper adds them
        want = twin.residual_safe(p, combined, 2)
        assert np.array_equal(planner_action, p)
        assert np.array_equal(got.action, want.action) and got[1:] == want[1:]
        changed += not np.array_equal(got.action, combined)
        f.commit(got)
        twin.commit(want)
        env.step(got.action)
        twin.env.step(want.action)
    assert changed >= 5  # the rules were at work
    sent = f.shielded_act()
    look = twin.act()
    want = twin._envelope(look, twin.inputs(nearest=False))
    assert np.array_equal(sent, want.action) and f.last_shield[1:] == want[1:]


def _reference_command(twin, env, scale, a, held_turn):
    """The command sent by the public, checked pieces taken one by one, for the residual
    ``a`` (``None``: the scripted policy's command under the envelope): the planner the twin
    follower holds for the map known now, eq. 17 at the robot through
    ``velocity_to_action``, its nearest surfaces, ``residual_safety`` of version 2 with
    ``shield`` as the envelope; returns that ``ShieldResult``, the planner's command and the
    combined command the rules were given (None for the scripted policy's)."""
    from fuzzy_gym.safety import residual_safety
    from fuzzy_gym.shield import Dynamics, ShieldResult, shield

    u = env.unwrapped
    planner = twin.sync()
    pose, velocity = u.robot_pose, u.robot_velocity
    p = velocity_to_action(planner.velocity(pose[:2]), pose, u.max_speed, u.max_turn_rate)
    p = np.asarray(p, dtype=np.float32)
    segments = twin.segments()
    verdicts = []

    def envelope(command):
        verdicts.append(shield(command, pose, velocity, segments, Dynamics.of(u), held_turn))
        return verdicts[-1]

    if a is None:
        return envelope(p), p, None
    combined = np.clip(p + scale * a, -1.0, 1.0)  # float32, as the wrapper adds them
    r, alpha = planner.nearest_surfaces(pose[:2])
    sent = residual_safety(p, combined, float(pose[2]), r, alpha, 0.25 * planner.sigma,
                           planner.params.guide_floor, u.max_speed, u.max_turn_rate,
                           u.max_accel, u.dt, version=2, envelope=envelope)
    bound = verdicts[-1].bound or len(verdicts) > 1 and not np.array_equal(sent, combined)
    return ShieldResult(sent, bound, verdicts[-1].late), p, combined


@pytest.mark.parametrize("knowledge", ["full", "seen"])
@pytest.mark.parametrize("scenario", ["u_trap", "trap_appears", "default"])
def test_the_one_call_steps_keep_the_actions_of_the_public_pieces(scenario, knowledge):
    """Recorded against the public, checked functions (the planner's velocity and nearest
    surfaces, ``velocity_to_action``, ``residual_safety`` of version 2 with ``shield``), in
    lockstep on a second env of the same map: the residual wrapper under random residuals and
    ``FuzzyPolicy`` send the same commands (within 1e-6), see the same planner's command, and
    end their episodes alike, on a trap, a trap that appears mid-episode (a scenario event)
    and the default map, knowing the full map or only what the lidar hit."""
    from agents.fuzzy_policy import FuzzyPolicy
    from fuzzy_gym.wrappers import FuzzyActionWrapper

    rng = np.random.default_rng(11)
    for residual in (True, False):
        env = gym.make("FuzzyNav-v0", scenario=scenario)
        ref_env = gym.make("FuzzyNav-v0", scenario=scenario)
        if residual:
            fast = FuzzyActionWrapper(env, scale=0.37 if scenario == "trap_appears" else 1.0,
                                      knowledge=knowledge)
        else:
            fast = FuzzyPolicy(env, knowledge=knowledge)
        twin = PlannerFollower(ref_env, knowledge)
        obs, _ = (fast if residual else env).reset(seed=0)
        ref_env.reset(seed=0)
        if not residual:
            fast.reset()
        held, events, steps, changed = 0.0, 0, 0, 0
        for _ in range(300 if residual else 400):
            a = rng.uniform(-1.0, 1.0, 2).astype(np.float32) if residual else None
            want, p, combined = _reference_command(twin, ref_env, getattr(fast, "scale", 1.0), a,
                                                   held)
            if residual:
                obs, reward, term, trunc, info = fast.step(a)
                np.testing.assert_allclose(info["planner_action"], p, rtol=0, atol=1e-6)
                assert (info["shield_bound"], info["shield_late"]) == tuple(want[1:])
                got = fast.follower.last_shield
            else:
                sent, _ = fast.predict(obs)
                got = fast.last_shield
                assert got.action is sent
                obs, reward, term, trunc, info = env.step(sent)
            np.testing.assert_allclose(got.action, want.action, rtol=0, atol=1e-6)
            assert got[1:] == want[1:]
            held = float(want.action[1])
            changed += a is not None and not np.array_equal(want.action, combined)
            ref = ref_env.step(want.action)
            assert (reward, term, trunc) == ref[1:4]
            assert (info["is_success"], info["collision"]) == (ref[4]["is_success"],
                                                               ref[4]["collision"])
            events += len(info["events"])
            steps += 1
            if term or trunc:
                break
        assert env.unwrapped.step_count == ref_env.unwrapped.step_count == steps
        if residual:
            assert changed >= 5  # the rules were at work
        if scenario == "trap_appears" and not residual:
            assert events == 1  # the trap appeared on the way, and was driven around


def test_a_compiled_entry_is_the_kernel_run_for_those_types_only():
    from numba import njit

    from fuzzy_gym.follower import compiled_entry

    @njit
    def weighted(a, w):
        return a * w

    assert weighted(3.0, 0.5) == 1.5
    entry = compiled_entry(weighted, (3.0, 0.5))
    assert entry is not weighted and entry(4.0, 0.25) == 1.0
    assert compiled_entry(weighted, (3, 2)) is weighted  # int64 arguments: never compiled
