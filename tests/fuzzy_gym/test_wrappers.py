"""The residual wrapper (``fuzzy_gym.wrappers.FuzzyActionWrapper``) and the safety it applies
to the combined command (:mod:`fuzzy_gym.control`: keep_progress, limit_inward, limit_approach,
residual_safety)."""

import gymnasium as gym
import numpy as np
import pytest
import shapely

import fuzzy_gym
from fuzzy_gym.follower import planner_for_env
from fuzzy_gym.wrappers import FuzzyActionWrapper


def test_residual_is_added_scaled_and_clipped():
    w = FuzzyActionWrapper(gym.make("FuzzyNav-v0"), scale=0.5)
    w.reset(seed=0)
    base = w.planner_action
    np.testing.assert_allclose(w.action(np.array([1.0, -1.0])), np.clip(base + [0.5, -0.5], -1, 1),
                               atol=1e-7)


def test_observe_mode_appends_the_planner_action():
    w = FuzzyActionWrapper(gym.make("FuzzyNav-v0"), mode="observe")
    obs, _ = w.reset(seed=0)
    assert w.observation_space.shape[0] == w.env.observation_space.shape[0] + 2
    assert obs.shape == w.observation_space.shape and obs.dtype == np.float32
    np.testing.assert_allclose(obs[-2:], w.planner_action)
    assert w.observation_space.contains(obs)


def test_wrapper_rejects_bad_arguments():
    with pytest.raises(ValueError, match="mode"):
        FuzzyActionWrapper(gym.make("FuzzyNav-v0"), mode="sum")
    with pytest.raises(ValueError, match="scale"):
        FuzzyActionWrapper(gym.make("FuzzyNav-v0"), scale=-1)
    with pytest.raises(ValueError, match="sigma"):
        FuzzyActionWrapper(gym.make("FuzzyNav-v0"), sigma=-1.0)  # at construction, not at reset


def test_wrapper_records_its_arguments():
    from gymnasium.utils.env_checker import check_env

    w = FuzzyActionWrapper(gym.make("FuzzyNav-v0"), scale=np.float32(0.3))
    again = gym.make(w.spec)
    assert isinstance(again, FuzzyActionWrapper) and again.scale == pytest.approx(0.3)
    check_env(w)


def test_safe_residual_never_drives_further_into_a_surface_than_the_planner():
    """Hypothesis over poses near the walls and obstacles and random residuals: within the
    contact band the combined command's forward motion into each of the two nearest surfaces
    exceeds the planner's own by at most (1 - f) of what the residual added; at contact, not at
    all; outside the band and for a zero residual the command is untouched."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from fuzzy_gym.control import limit_inward

    env = gym.make("FuzzyNav-v0", scenario="clutter_a")
    env.reset(seed=0)
    planner = planner_for_env(env)
    band = 0.25 * planner.sigma
    free = fuzzy_gym.load_scenario("clutter_a").free_space(margin=0.0)

    @settings(max_examples=300, deadline=None)
    @given(st.floats(0.3, 19.7), st.floats(0.3, 19.7), st.floats(-np.pi, np.pi),
           st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
    def check(x, y, heading, p0, p1, a0, a1):
        if not free.covers(shapely.Point(x, y)):
            return
        r, alpha = planner.nearest_surfaces([x, y])
        p = np.array([p0, p1], np.float32)
        combined = np.clip(p + np.array([a0, a1], np.float32), -1, 1)
        out = limit_inward(p, combined, heading, r, alpha, band)
        np.testing.assert_array_equal(limit_inward(p, p, heading, r, alpha, band), p)
        h = np.array([np.cos(heading), np.sin(heading)])
        for rj, aj in zip(r, alpha, strict=True):
            into = -float(h @ aj)
            turning_in = float(h[1] * aj[0] - h[0] * aj[1])
            f = min(max(1 - rj / band, 0.0), 1.0)
            added, kept = (combined[0] - p0) * into, (out[0] - p0) * into
            if f == 0.0:
                continue
            # the band's share of what it asked, at most
            assert kept <= (1.0 - f) * max(added, 0.0) + 1e-6
            # a turn that takes the motion further in keeps at most the same share (head-on,
            # |turning_in| < 1e-9, either turn takes it out)
            if abs(turning_in) >= 1e-9 and (out[1] - p1) * out[0] * turning_in > 0:
                assert abs(out[1] - p1) <= (1.0 - f) * abs(combined[1] - p1) + 1e-6
            assert abs(out[1] - p1) <= abs(combined[1] - p1) + 1e-6
        if all(rj >= band for rj in r):
            assert out.tolist() == combined.tolist()

    check()


def test_safe_residual_at_contact_keeps_the_planners_command():
    from fuzzy_gym.control import limit_inward

    # a wall at x = 0 (outward normal +x), the robot touching it, heading into it
    out = limit_inward(np.array([0.1, 0.0]), np.array([1.0, 0.3]), np.pi, np.array([0.0]),
                       np.array([[1.0, 0.0]]), 0.25)
    assert out.tolist() == pytest.approx([0.1, 0.3])
    half = limit_inward(np.array([0.1, 0.0]), np.array([1.0, 0.3]), np.pi, np.array([0.125]),
                        np.array([[1.0, 0.0]]), 0.25)
    # half-way through the band: half of the added part
    assert half[0] == pytest.approx(0.1 + 0.5 * 0.9)
    away = limit_inward(np.array([0.1, 0.0]), np.array([1.0, 0.3]), 0.0, np.array([0.0]),
                        np.array([[1.0, 0.0]]), 0.25)
    assert away[0] == pytest.approx(1.0)  # driving away from the wall: untouched


def test_safe_residual_keeps_the_planners_turn_away_from_a_wall():
    """The study's residual collisions: along a wall at y = 20 (outward normal -y), heading a
    little into it, the planner turns away (left) and the residual holds the heading; within
    the band the planner's turn comes back in proportion, all of it at contact."""
    from fuzzy_gym.control import limit_inward

    planner, combined = np.array([0.1, 0.31]), np.array([0.45, 0.0])
    wall = (np.array([[0.0, -1.0]]), 0.25)
    at_contact = limit_inward(planner, combined, 2.944, np.array([0.0]), *wall)
    assert at_contact.tolist() == pytest.approx([0.1, 0.31], abs=1e-6)
    half = limit_inward(planner, combined, 2.944, np.array([0.125]), *wall)
    assert half[1] == pytest.approx(0.155, abs=1e-6)
    # turning left harder than the planner (further away from the wall) is the residual's own
    right = limit_inward(planner, np.array([0.45, 0.6]), 2.944, np.array([0.0]), *wall)
    assert right[1] == pytest.approx(0.6)
    outside = limit_inward(planner, combined, 2.944, np.array([0.3]), *wall)
    assert outside.tolist() == pytest.approx(combined.tolist())


def test_keep_progress_floor_and_zero_residual_exact():
    """Hypothesis over planner commands, combined commands and fractions: a zero residual is
    returned bit for bit; otherwise the forward command keeps ``fraction`` of the planner's
    (and, where the planner turns in place, the turn keeps ``fraction`` of its turn), a short
    component is moved only toward the planner's, and everything else is untouched (all of it
    with ``fraction`` 0)."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from fuzzy_gym.control import keep_progress

    unit = st.floats(-1, 1, width=32)

    @settings(max_examples=500, deadline=None)
    @given(st.floats(0, 1, width=32), unit, unit, unit, st.floats(0, 1),
           st.booleans())
    def check(p0, p1, a0, a1, x, in_place):
        p = np.array([0.0 if in_place else p0, p1], np.float32)
        a = np.array([a0, a1], np.float32)
        assert keep_progress(p, p, x).tobytes() == p.tobytes()
        out = keep_progress(p, a, x)
        if x == 0:  # the rule off
            assert out.tobytes() == a.tobytes()
            return
        acted = [p[0] > 0, p[0] <= 0]  # the forward floor; the turn floor (turning in place)
        if acted[0]:
            assert out[0] >= x * p[0] - 1e-6
        else:
            assert out[1] * np.sign(p[1]) >= x * abs(p[1]) - 1e-6
        for i in range(2):
            assert abs(out[i] - p[i]) <= abs(a[i] - p[i]) + 1e-6  # toward the planner's only
            if not acted[i] or a[i] * np.sign(p[i]) >= np.float32(x * p[i]) * np.sign(p[i]):
                assert out[i] == a[i]

    check()
    # turning in place (no forward command), a residual that holds the heading turns on
    out = keep_progress(np.array([0.0, -1.0]), np.array([-0.3, 0.0]), 0.2)
    assert out.tolist() == pytest.approx([-0.3, -0.2])
    with pytest.raises(ValueError, match="fraction"):
        keep_progress(np.zeros(2), np.zeros(2), 1.5)


def test_safe_residual_keeps_progress_and_the_contact_band():
    """Hypothesis over poses of clutter_a, planner commands and residuals: the follower's
    safety (keep_progress, then limit_inward) keeps the planner's guide_floor share of its
    progress, still adds nothing inward beyond the band's share of what the residual asked,
    and returns a zero residual bit for bit."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from fuzzy_gym.control import keep_progress, limit_inward

    env = gym.make("FuzzyNav-v0", scenario="clutter_a")
    env.reset(seed=0)
    planner = planner_for_env(env)
    band, x = 0.25 * planner.sigma, planner.params.guide_floor
    free = fuzzy_gym.load_scenario("clutter_a").free_space(margin=0.0)

    @settings(max_examples=300, deadline=None)
    @given(st.floats(0.3, 19.7), st.floats(0.3, 19.7), st.floats(-np.pi, np.pi),
           st.floats(0, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.booleans())
    def check(px, py, heading, p0, p1, a0, a1, in_place):
        if not free.covers(shapely.Point(px, py)):
            return
        r, alpha = planner.nearest_surfaces([px, py])
        p = np.array([0.0 if in_place else p0, p1], np.float32)
        combined = np.clip(p + np.array([a0, a1], np.float32), -1, 1)

        def safe(a):
            return limit_inward(p, keep_progress(p, a, x), heading, r, alpha, band)

        assert safe(p).tobytes() == p.tobytes()
        out = safe(combined)
        if p[0] > 0:
            assert out[0] >= x * p[0] - 1e-6
        else:  # turning in place
            assert out[1] * np.sign(p[1]) >= x * abs(p[1]) - 1e-6
        h = np.array([np.cos(heading), np.sin(heading)])
        for rj, aj in zip(r, alpha, strict=True):
            f = min(max(1 - rj / band, 0.0), 1.0)
            into = -float(h @ aj)
            if f > 0.0:
                added = (combined[0] - p[0]) * into
                assert (out[0] - p[0]) * into <= (1.0 - f) * max(added, 0.0) + 1e-6

    check()


def _stall_env(safety):
    """generated_54 of the generated-100 suite, the robot at rest where the study's
    ppo-residual-s0 held it for 2,900 steps (nearest surfaces 0.48 and 0.72 m: outside the
    contact band; the planner's field at its floor, 0.1 m/s, the robot aligned with it)."""
    import dataclasses

    scenario = fuzzy_gym.generate_scenario(54, name="generated_54", n_obstacles=10,
                                           concave_fraction=0.3)
    scenario = dataclasses.replace(scenario, start=(6.7247, 4.3659, 0.8308))
    return FuzzyActionWrapper(gym.make("FuzzyNav-v0", scenario=scenario), safety=safety)


def test_a_residual_that_cancels_the_planner_cannot_hold_the_robot_still():
    """The residual timeouts: the residual learned to cancel the planner's command (forward
    0.10 and a turn) in both components, away from any surface. Without the liveness floor the
    robot does not move; with it the forward command keeps 0.2 (guide_floor) of the planner's
    and the robot drives on."""
    moved = {}
    for safety in (False, True):
        w = _stall_env(safety)
        w.reset(seed=0)
        start = w.unwrapped.robot_pose[:2].copy()
        for step in range(300):
            p = w.planner_action
            residual = -p / w.scale  # what the model adds there: the planner's command, undone
            sent = w.action(residual)
            if step == 0:
                assert p[0] == pytest.approx(0.1, abs=0.01) and abs(p[1]) > 0.05
                expected = [0.0, 0.0] if not safety else [0.2 * p[0], 0.0]
                assert sent.tolist() == pytest.approx(expected, abs=1e-7)
            w.step(residual)
        moved[safety] = float(np.hypot(*(w.unwrapped.robot_pose[:2] - start)))
    assert moved[False] < 1e-3
    assert moved[True] > 0.3  # 30 s at no less than 0.2 x 0.1 m/s


def test_safe_residual_within_the_band_keeps_progress():
    """sac-residual-s0 on generated_0: 0.20 m from a wall (band 0.25), the residual cancelled
    the planner's forward 0.087 and turned against its turn -0.144; the band took back 80 % of
    that turn, and the robot stood still (forward 0.002) for 2,500 steps. With the floor the
    forward keeps 0.2 of the planner's and the band acts on the turn as before."""
    from fuzzy_gym.control import keep_progress, limit_inward

    p = np.array([0.08661259, -0.14357822], np.float32)
    combined = np.array([0.00204635, 0.01381041], np.float32)
    heading, r = 1.4237407684, np.array([0.2012987128, 3.2555494448])
    alpha = np.array([[0.4354829370, -0.9001969849], [0.8924076449, -0.4512300912]])
    before = limit_inward(p, combined, heading, r, alpha, 0.25)
    assert before[0] == pytest.approx(0.002, abs=1e-3) and abs(before[1]) < 0.02  # the stall
    live = keep_progress(p, combined, 0.2)
    assert live.tolist() == pytest.approx([0.2 * p[0], combined[1]], abs=1e-7)
    out = limit_inward(p, live, heading, r, alpha, 0.25)
    f = 1 - r[0] / 0.25
    assert out[0] == pytest.approx(0.2 * p[0], abs=1e-7)
    assert out[1] == pytest.approx(p[1] + (1 - f) * (combined[1] - p[1]), abs=1e-6)


def test_limit_approach_keeps_the_robot_within_half_its_braking_distance():
    """A wall at x = 0 (outward normal +x), max_speed 1, max_accel 2, dt 0.1: the approach
    speed at a gap r is min(sqrt(2 r), 5 r); driving away, or a turn, is untouched."""
    from fuzzy_gym.control import approach_speed, limit_approach

    wall = (np.array([[1.0, 0.0]]),)
    dyn = (1.0, 2.0, 2.0, 0.1)  # max_speed, max_turn_rate, max_accel, dt
    assert approach_speed(0.02, 2.0, 0.1) == pytest.approx(0.1)  # 5 r: half the gap per step
    assert approach_speed(0.18, 2.0, 0.1) == pytest.approx(0.6)  # sqrt(2 r)
    assert approach_speed(-0.01, 2.0, 0.1) == 0.0  # touching
    head_on = limit_approach(np.array([1.0, 0.0]), np.pi, np.array([0.02]), *wall, *dyn)
    assert head_on.tolist() == pytest.approx([0.1, 0.0])
    # 60 degrees off the normal: the motion into the wall is half the forward speed
    slanted = limit_approach(np.array([1.0, 0.0]), np.pi - np.pi / 3, np.array([0.18]), *wall,
                             *dyn)
    assert slanted[0] == 1.0  # 1.2 m/s allowed, more than the command
    slanted = limit_approach(np.array([1.0, 0.0]), np.pi - np.pi / 3, np.array([0.02]), *wall,
                             *dyn)
    assert slanted[0] == pytest.approx(0.1 / 0.5)
    # reversing into the wall behind (heading away from it) is bounded the same way
    back = limit_approach(np.array([-1.0, 0.3]), 0.0, np.array([0.02]), *wall, *dyn)
    assert back.tolist() == pytest.approx([-0.1, 0.3])
    away = limit_approach(np.array([1.0, 0.0]), 0.0, np.array([0.0]), *wall, *dyn)
    assert away.tolist() == [1.0, 0.0]
    # the heading after the commanded turn counts: parallel now, 0.2 rad into it after the step
    turning = limit_approach(np.array([1.0, 1.0]), np.pi / 2, np.array([0.02]), *wall, *dyn)
    assert turning[0] == pytest.approx(0.1 / np.sin(0.2), rel=1e-5)


@pytest.mark.parametrize(("name", "seed"), [("clutter_a", 1), ("narrow_gap", 3)])
def test_full_scale_residual_that_drives_flat_out_never_touches_a_surface(name, seed):
    """Scale 1: a residual that asks for full forward speed at every step, with random turns,
    on top of the planner. Without the approach bound (``limit_approach``) the planner's own
    tracking, at the headings such a residual leaves, drives into walls (checked: clutter_a
    seed 1 and narrow_gap seed 3 collide without it); with the safety on, none touches."""
    rng = np.random.default_rng(seed)
    env = FuzzyActionWrapper(gym.make("FuzzyNav-v0", scenario=name), scale=1.0)
    env.reset(seed=seed)
    for _ in range(300):
        a = np.array([1.0, rng.uniform(-1.0, 1.0)], np.float32)
        _, _, terminated, truncated, info = env.step(a)
        assert not info["collision"], env.unwrapped.step_count
        if terminated or truncated:
            break


def test_where_the_approach_bound_holds_the_forward_command_the_turn_keeps_its_share():
    """5 mm from a wall at x = 0 (outward normal +x), heading straight into it, the planner's
    command (forward 0.43, turning right). A residual that holds the heading at full speed:
    head-on, the contact band leaves the turn alone (either turn takes the motion out), the
    approach bound cuts the forward command below the liveness floor, and so the turn keeps
    the floor's share of the planner's turn. Slanted, the band already keeps the turn away; a
    zero residual is the planner's command; farther out the command is the residual's."""
    from fuzzy_gym.control import residual_safety

    p = np.array([0.43, -0.5], np.float32)
    wall = (np.array([[1.0, 0.0]]), 0.25, 0.2, 1.0, 2.0, 2.0, 0.1)  # alpha, band, fraction, dyn
    hold = np.array([1.0, 0.0], np.float32)
    out = residual_safety(p, hold, np.pi, np.array([0.005]), *wall)
    assert out[0] == pytest.approx(0.5 * 0.005 / 0.1, rel=1e-5)  # half the gap per step
    assert out[0] < 0.2 * p[0]
    assert out[1] == pytest.approx(0.2 * p[1], rel=1e-6)  # turning away, the floor's share
    slanted = residual_safety(p, hold, 2 * np.pi / 3, np.array([0.005]), *wall)
    assert slanted[1] == pytest.approx(p[1] + 0.02 * (0.0 - p[1]), rel=1e-5)  # the band: 2 %
    assert residual_safety(p, p, np.pi, np.array([0.005]), *wall).tobytes() == p.tobytes()
    far = residual_safety(p, np.array([1.0, 1.0], np.float32), np.pi, np.array([0.6]), *wall)
    assert far.tolist() == [1.0, 1.0]  # outside the band and slow enough to stop: untouched


def test_the_approach_bound_holds_for_the_turn_the_step_will_have():
    """The heading the step ends on is the env's: the turn rate moves toward the command by
    at most max_angular_accel * dt. Turning left at 2 rad/s along a wall at x = 0 (outward normal
    +x), a command to turn right still turns left at 1.2 rad/s this step, into the wall; and
    where the liveness turn floor changes the turn, the bound holds for the new one."""
    from fuzzy_gym.control import approach_speed, limit_approach, residual_safety

    wall, r = np.array([[1.0, 0.0]]), np.array([0.02])
    dyn = (1.0, 2.0, 2.0, 0.1)  # max_speed, max_turn_rate, max_accel, dt
    cmd = np.array([1.0, -1.0], np.float32)
    assert limit_approach(cmd, np.pi / 2, r, wall, *dyn)[0] == 1.0  # as commanded: away
    lagged = limit_approach(cmd, np.pi / 2, r, wall, *dyn, turn_rate=2.0, max_angular_accel=8.0)
    assert lagged[0] == pytest.approx(approach_speed(0.02, 2.0, 0.1) / np.sin(0.12), rel=1e-5)
    # the planner turns left (toward the wall, its reference lies there), the residual right:
    # the turn floor gives back 0.2 of the planner's turn, and the forward command is bounded
    # for that turn
    p, h, tiny = np.array([0.43, 0.5], np.float32), np.pi / 2 + 0.01, np.array([1e-4])
    out = residual_safety(p, cmd, h, tiny, wall, 0.25, 0.2, *dyn)
    assert out[1] == pytest.approx(0.1, rel=1e-6)
    end = h + out[1] * 2.0 * 0.1
    into = max(-np.cos(a) for a in (h, end))
    assert out[0] * into <= approach_speed(1e-4, 2.0, 0.1) * (1 + 1e-5)



def test_reading_the_planner_action_changes_nothing_the_residual_sends():
    """The planner's action is found with the agent's action where nothing reads it first;
    reading it at each observation (or observing it) gives the same steps, bit for bit, and
    the info's planner action is the one the property gave."""
    runs = []
    for read in ("never", "property", "observed"):
        w = FuzzyActionWrapper(gym.make("FuzzyNav-Dynamic-v0"),
                               observe_planner=read == "observed")
        obs, _ = w.reset(seed=1)
        rng = np.random.default_rng(5)
        trace = []
        for _ in range(120):
            seen = w.planner_action if read == "property" else None
            obs, reward, terminated, truncated, info = w.step(rng.uniform(-1, 1, 2))
            if seen is not None:
                assert np.array_equal(info["planner_action"], seen)
            trace.append((obs[:-2] if read == "observed" else obs, reward,
                          info["planner_action"], info["shield_bound"]))
            if terminated or truncated:
                break
        runs.append(trace)
    for other in runs[1:]:
        assert len(other) == len(runs[0])
        for a, b in zip(runs[0], other, strict=True):
            assert np.array_equal(a[0], b[0]) and a[1] == b[1]
            assert np.array_equal(a[2], b[2]) and a[3] == b[3]


def test_a_stepped_residual_wrapper_copies_and_pickles_and_the_copy_acts_alike():
    import copy
    import pickle

    env = FuzzyActionWrapper(gym.make("FuzzyNav-v0"))
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    for _ in range(20):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        out = env.step(a)
        for twin in twins:
            got = twin.step(a)
            np.testing.assert_array_equal(got[0], out[0])
            np.testing.assert_array_equal(got[4]["planner_action"], out[4]["planner_action"])
