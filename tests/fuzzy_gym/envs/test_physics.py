"""pymunk physics: walls, thin walls, concave obstacles, goals, time limits."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

FORWARD = np.array([1.0, 0.0], dtype=np.float32)


def drive(env, action=FORWARD, steps=200):
    """Step with a fixed action until the episode ends; returns the step results."""
    out = []
    for _ in range(steps):
        out.append(env.step(action))
        if out[-1][2] or out[-1][3]:
            break
    return out


def first_contact(results):
    return next(i for i, r in enumerate(results) if r[4]["collision"])


@pytest.mark.parametrize("max_speed", [1.0, 3.0])
def test_thin_wall_stops_the_robot(make_world, max_speed):
    # a 0.05 m thick wall at x = 5 .. 5.05; the robot (radius 0.2) drives at it from x = 2
    wall = [[5.0, 1.0], [5.05, 1.0], [5.05, 9.0], [5.0, 9.0]]
    env = gym.make("FuzzyNav-v0", scenario=make_world([wall]), max_speed=max_speed, max_accel=50.0,
                   collision="penalize")
    env.reset(seed=0)
    xs = []
    for _ in range(60):
        *_, info = env.step(FORWARD)
        xs.append(env.unwrapped.robot_pose[0])
    assert info["collision"] and info["cost"] == 1.0
    assert max(xs) < 5.0  # the centre never reached the wall, let alone passed it
    assert xs[-1] == pytest.approx(5.0 - 0.2, abs=5e-3)  # resting against the wall's near face
    assert info["clearance"] == pytest.approx(0.0, abs=5e-3)


def test_collision_terminates_by_default(make_world):
    env = gym.make("FuzzyNav-v0", scenario=make_world([[[5, 1], [6, 1], [6, 9], [5, 9]]]))
    env.reset(seed=0)
    results = drive(env)
    _, reward, terminated, truncated, info = results[-1]
    assert terminated and not truncated and info["collision"] and not info["is_success"]
    assert info["rewards"]["collision"] == env.unwrapped.collision_penalty
    assert env.unwrapped.collision_penalty < env.unwrapped.COLLISION_PENALTY
    assert env.unwrapped.robot_pose[0] == pytest.approx(5.0 - 0.2, abs=0.05)


def test_penalize_keeps_going(make_world):
    env = gym.make("FuzzyNav-v0", scenario=make_world([[[5, 1], [6, 1], [6, 9], [5, 9]]]),
                   collision="penalize")
    env.reset(seed=0)
    results = [env.step(FORWARD) for _ in range(60)]
    hits = [r[4]["collision"] for r in results]
    assert sum(hits) > 10 and not any(r[2] for r in results)


def test_straight_to_goal_in_empty_arena(make_world):
    env = gym.make("FuzzyNav-v0", scenario=make_world(start=(2, 5, 0), goal=(8, 5)))
    env.reset(seed=0)
    results = drive(env)
    obs, reward, terminated, truncated, info = results[-1]
    assert terminated and not truncated
    assert info["is_success"] and not info["collision"]
    assert info["distance_to_goal"] <= env.unwrapped.scenario.goal_tolerance
    assert info["rewards"]["success"] == env.unwrapped.SUCCESS_BONUS
    # progress rewards add up to the distance covered
    progress = sum(r[4]["rewards"]["progress"] for r in results)
    assert progress == pytest.approx(6.0 - info["distance_to_goal"], abs=1e-9)
    assert not any(r[2] for r in results[:-1])
    # x advanced at max_speed after the acceleration ramp (2 m/s^2 -> 5 steps), heading kept
    pose = env.unwrapped.robot_pose
    assert pose[1] == pytest.approx(5.0, abs=1e-9) and pose[2] == pytest.approx(0.0, abs=1e-9)


def test_unicycle_has_no_sideways_slip(make_world):
    # constant speed and turn rate: a circle of radius v / omega
    env = gym.make("FuzzyNav-v0", scenario=make_world(start=(5, 3, 0), goal=(9, 9)),
                   max_accel=1e3, max_angular_accel=1e3)
    env.reset(seed=0)
    a = np.array([0.5, 0.25], dtype=np.float32)  # v = 0.5 m/s, omega = 0.5 rad/s -> R = 1 m
    centre = np.array([5.0, 4.0])
    for _ in range(40):
        env.step(a)
        x, y, _ = env.unwrapped.robot_pose
        assert np.hypot(x - centre[0], y - centre[1]) == pytest.approx(1.0, abs=1e-6)
    assert env.unwrapped.robot_velocity == pytest.approx((0.5, 0.5))
    # 40 steps of 0.1 s at 0.5 rad/s: 2 rad of heading
    assert env.unwrapped.robot_pose[2] == pytest.approx(2.0, abs=1e-6)


def test_concave_pocket_is_not_its_hull(make_world):
    # a U opening west: pocket x 6 .. 11.4, y 6.6 .. 13.4; its hull is the box 6..12 x 6..14
    u = [[6, 6], [12, 6], [12, 14], [6, 14], [6, 13.4], [11.4, 13.4], [11.4, 6.6], [6, 6.6]]
    env = gym.make("FuzzyNav-v0",
                   scenario=make_world([u], start=(7, 10, 0), goal=(17, 10), arena=(0, 0, 20, 20)))
    _, info = env.reset(seed=0)
    assert info["clearance"] == pytest.approx(3.4 - 0.2)  # inside the hull, yet free
    results = drive(env)
    i = first_contact(results)
    assert i > 20  # 4.2 m to the back wall at 1 m/s; a hull would hit at once
    assert results[i][2]  # terminated on that contact
    assert env.unwrapped.robot_pose[0] == pytest.approx(11.4 - 0.2, abs=0.05)


def test_truncation_at_max_steps(make_world):
    env = gym.make("FuzzyNav-v0", scenario=make_world(max_steps=5))
    env.reset(seed=0)
    zero = np.zeros(2, dtype=np.float32)
    flags = [env.step(zero)[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    assert env.unwrapped.step_count == 5
    env.reset()
    assert env.unwrapped.step_count == 0


def test_add_obstacle_collides(make_world):
    env = gym.make("FuzzyNav-v0", scenario=make_world(start=(2, 5, 0), goal=(9, 9)))
    env.reset(seed=0)
    for _ in range(3):
        env.step(FORWARD)
    x = env.unwrapped.robot_pose[0]
    # a concave L whose short arm faces the robot at x = 5.
    env.unwrapped.add_obstacle([[5, 4], [7, 4], [7, 4.5], [5.5, 4.5], [5.5, 6], [5, 6]])
    assert len(env.unwrapped.obstacles) == 1
    results = drive(env)
    assert results[-1][4]["collision"] and results[-1][2]
    assert x < env.unwrapped.robot_pose[0] == pytest.approx(5.0 - 0.2, abs=0.05)
    env.reset()
    assert env.unwrapped.obstacles == []
    results = drive(env, steps=30)
    assert not any(r[4]["collision"] for r in results)  # gone after reset


def _penetration(x, y, polygons, arena, radius):
    """How far the disc at (x, y) reaches into the obstacles or the arena walls (m), and whether
    its centre is inside an obstacle or outside the arena."""
    import shapely

    p = shapely.Point(x, y)
    x0, y0, x1, y1 = arena
    inside = any(poly.covers(p) for poly in polygons) or not (x0 < x < x1 and y0 < y < y1)
    d = min([poly.exterior.distance(p) for poly in polygons] + [x - x0, x1 - x, y - y0, y1 - y])
    return (radius if inside else max(0.0, radius - d)), inside


def test_extreme_limits_do_not_push_the_robot_through_a_wall(make_world):
    # 100 steps of full forward into the east wall (x = 20) at max_accel 1000 and 1e4: the
    # motor's force is capped below what a contact resists, so the centre never passes
    # x = 20 - radius, the contact is flagged, and the robot rests against the wall (an
    # uncapped motor pushes the disc through the wall, out of the arena, unflagged)
    for accel in (1000.0, 1e4):
        env = gym.make("FuzzyNav-v0",
                       scenario=make_world(arena=(0, 0, 20, 20), start=(10, 10, 0), goal=(3, 3)),
                       max_speed=2.0, max_accel=accel, collision="penalize")
        env.reset(seed=0)
        flagged = False
        for _ in range(100):
            *_, info = env.step(FORWARD)
            flagged |= info["collision"]
            x = env.unwrapped.robot_pose[0]
            assert x <= 20.0 - 0.2 + 1e-3, f"max_accel {accel}: centre at x = {x}"
        assert flagged and x == pytest.approx(19.8, abs=1e-2)


try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError:  # hypothesis is a dev extra
    given = None

if given is not None:

    @settings(max_examples=40, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(max_speed=st.floats(0.05, 10.0), max_accel=st.floats(0.05, 1e5),
           max_turn_rate=st.floats(0.05, 500.0), max_angular_accel=st.floats(0.05, 1e5),
           dt=st.floats(0.01, 0.5), turn=st.floats(-1.0, 1.0),
           thickness=st.floats(0.02, 0.5), corner=st.booleans())
    def test_no_setting_lets_the_robot_into_a_wall(make_world, max_speed, max_accel, max_turn_rate,
                                                    max_angular_accel, dt, turn, thickness, corner):
        import shapely

        # a thin wall 1 m ahead of the robot (an L corner with it, when corner), full command
        wall = [[11.0, 5.0], [11.0 + thickness, 5.0], [11.0 + thickness, 15.0], [11.0, 15.0]]
        obstacles = [wall]
        if corner:
            obstacles.append([[6.0, 11.0], [11.0, 11.0], [11.0, 11.0 + thickness],
                              [6.0, 11.0 + thickness]])
        arena = (0.0, 0.0, 20.0, 20.0)
        try:
            env = gym.make("FuzzyNav-v0", scenario=make_world(obstacles, arena=arena,
                                                              start=(10, 10, 0), goal=(3, 3)),
                           max_speed=max_speed, max_accel=max_accel, max_turn_rate=max_turn_rate,
                           max_angular_accel=max_angular_accel, dt=dt, collision="penalize")
            env.reset(seed=0)
        except ValueError as exc:  # a setting refused up front, with the reason
            assert "max_speed" in str(exc) or "dt" in str(exc)
            return
        polygons = [shapely.Polygon(o) for o in obstacles]
        flagged = False
        for _ in range(40):
            *_, info = env.step(np.array([1.0, turn]))
            flagged |= info["collision"]
            x, y, _ = env.unwrapped.robot_pose
            depth, inside = _penetration(x, y, polygons, arena, 0.2)
            assert not inside, (f"centre at ({x:.3f}, {y:.3f}) inside an obstacle or outside "
                                "the arena")
            assert depth <= 0.1 * 0.2, f"{depth:.3f} m into a wall (contact flagged: {flagged})"


def test_push_out_at_a_corner_on_the_line_of_an_edge(make_world):
    # the centre runs exactly along the line of the box's top edge into its corner: Chipmunk's
    # contact normal is wrong there (a full radius sideways); the push-out measures the corner
    box = [[11.0, 5.0], [12.0, 5.0], [12.0, 10.0], [11.0, 10.0]]
    env = gym.make("FuzzyNav-v0",
                   scenario=make_world([box], arena=(0, 0, 20, 20), start=(10, 10, 0), goal=(3, 3)),
                   collision="penalize")
    env.reset(seed=0)
    import shapely

    poly, ys = shapely.Polygon(box), []
    for _ in range(30):
        env.step(FORWARD)
        x, y, _ = env.unwrapped.robot_pose
        ys.append(y)
        assert (poly.exterior.distance(shapely.Point(x, y)) >= 0.2 - 2e-3
                and not poly.covers(shapely.Point(x, y)))
    # no jump sideways (it was a full radius in one physics step); round the corner, frictionless
    assert max(abs(np.diff([10.0, *ys]))) < 0.05


def test_push_out_at_a_seam_pushes_once(make_world):
    # two boxes sharing the edge x = 10: the disc driven down onto the seam rests on their top
    left, right = ([[9.0, 5.0], [10.0, 5.0], [10.0, 9.0], [9.0, 9.0]],
                   [[10.0, 5.0], [11.0, 5.0], [11.0, 9.0], [10.0, 9.0]])
    env = gym.make("FuzzyNav-v0", scenario=make_world([left, right], arena=(0, 0, 20, 20),
                                                      start=(10, 10.5, -np.pi / 2), goal=(3, 3)),
                   collision="penalize", max_accel=50.0)
    env.reset(seed=0)
    for _ in range(30):
        env.step(FORWARD)
    # not pushed out twice (0.04 m)
    assert env.unwrapped.robot_pose[1] == pytest.approx(9.0 + 0.2, abs=5e-3)


def test_the_world_is_frictionless_gravity_free_and_ten_iterations(make_world):
    # the values a new pymunk space and shape have, which the world does not set again
    env = gym.make("FuzzyNav-v0", scenario=make_world([[[5.0, 5.0], [6.0, 5.0], [6.0, 6.0]]]))
    env.reset(seed=0)
    physics = env.unwrapped._physics
    space = physics.space
    assert tuple(space.gravity) == (0.0, 0.0) and space.iterations == 10
    assert space.collision_slop == 1e-4
    shapes = space.shapes
    assert len(shapes) == 4 + 1 + 1  # the walls, the triangle, the robot's disc
    assert all(s.friction == 0.0 and s.elasticity == 0.0 for s in shapes)
    assert sorted(s.collision_type for s in shapes) == [1, 2, 2, 2, 2, 2]
    assert physics.disc.collision_type == 1
    assert tuple(physics.body.position) == (2.0, 5.0) == tuple(physics.ctrl.position)
