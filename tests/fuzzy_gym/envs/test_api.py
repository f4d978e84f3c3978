"""Constructor validation, returned types, info keys, observations, goal env, options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym
from fuzzy_gym import ScenarioError
from fuzzy_gym.envs.nav_env import FuzzyNavEnv

INFO_KEYS = {"is_success", "collision", "cost", "distance_to_goal", "clearance", "rewards",
             "events"}


@pytest.mark.parametrize(
    "kwargs, exc",
    [
        ({"n_beams": 0}, ValueError),
        ({"n_beams": 2.5}, TypeError),
        ({"n_beams": True}, TypeError),
        ({"lidar_range": -1.0}, ValueError),
        ({"lidar_range": float("inf")}, ValueError),
        ({"obs_type": "image"}, ValueError),
        ({"reward_type": "shaped"}, ValueError),
        ({"collision": "ignore"}, ValueError),
        ({"max_speed": 0}, ValueError),
        ({"max_turn_rate": "fast"}, TypeError),
        ({"max_accel": -2}, ValueError),
        ({"max_angular_accel": float("nan")}, ValueError),
        ({"dt": 0.0}, ValueError),
        ({"substeps": 0}, ValueError),
        ({"random_map": "yes"}, TypeError),
        ({"map_kwargs": {"n_obstacles": 3}}, ValueError),  # without random_map
        ({"random_map": True, "map_kwargs": {"bogus": 1}}, TypeError),
        ({"random_map": True, "map_kwargs": [1]}, TypeError),
        ({"render_mode": "ascii"}, ValueError),
        ({"scenario": 42}, TypeError),
    ],
)
def test_bad_kwargs_name_the_argument(kwargs, exc):
    name = next(k for k in kwargs if k != "random_map") if len(kwargs) > 1 else next(iter(kwargs))
    with pytest.raises(exc) as info:
        FuzzyNavEnv(**kwargs)
    assert str(info.value).startswith(f"{name}:")


def test_bad_scenario_is_a_scenario_error(make_world):
    with pytest.raises(ScenarioError, match="goal"):
        FuzzyNavEnv(scenario=make_world(goal=(50, 50)))
    with pytest.raises(ScenarioError, match="no such file"):
        FuzzyNavEnv(scenario="/nonexistent/scenario.yaml")


def test_types_and_info_keys_at_reset_and_step():
    env = gym.make("FuzzyNav-v0")
    obs, info = env.reset(seed=0)
    assert set(info) == INFO_KEYS
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
        assert set(info) == INFO_KEYS
        assert type(info["is_success"]) is bool and type(info["collision"]) is bool
        assert all(type(info[k]) is float for k in ("cost", "distance_to_goal", "clearance"))
        assert set(info["rewards"]) == {"progress", "success", "collision", "time"}
        assert reward == pytest.approx(sum(info["rewards"].values()))
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)


def test_observation_layout(make_world):
    env = gym.make("FuzzyNav-v0", n_beams=4,
                   scenario=make_world(start=(2, 2, np.pi / 2), goal=(6, 5)))
    obs, info = env.reset(seed=0)
    assert obs.shape == (9,)
    assert obs[4] == pytest.approx(5.0 / np.hypot(10, 10))  # distance / arena diagonal
    # goal at bearing atan2(3, 4) in the world; heading pi/2 -> robot-frame bearing
    # atan2(3, 4) - pi/2
    bearing = np.arctan2(3, 4) - np.pi / 2
    assert (obs[5] == pytest.approx(np.cos(bearing), abs=1e-6)
            and obs[6] == pytest.approx(np.sin(bearing), abs=1e-6))
    assert obs[7] == 0.0 and obs[8] == 0.0
    assert info["distance_to_goal"] == pytest.approx(5.0)
    assert info["clearance"] == pytest.approx(2.0 - 0.2)
    obs, *_ = env.step(np.array([1.0, -1.0], dtype=np.float32))
    u = env.unwrapped
    # acceleration limits: 2 m/s^2 * 0.1 s and 8 rad/s^2 * 0.1 s
    assert u.robot_velocity == pytest.approx((0.2, -0.8))
    assert (obs[7] == pytest.approx(0.2 / u.max_speed)
            and obs[8] == pytest.approx(-0.8 / u.max_turn_rate))


def test_public_state(make_world):
    tri = [[5, 5], [6, 5], [5.5, 6]]
    env = gym.make("FuzzyNav-v0", scenario=make_world([tri], start=(2, 3, 0.5)))
    env.reset(seed=0)
    u = env.unwrapped
    assert isinstance(u.scenario, fuzzy_gym.Scenario)
    assert len(u.obstacles) == 1 and np.array_equal(u.obstacles[0], np.array(tri, dtype=float))
    assert u.robot_pose.dtype == np.float64 and u.robot_pose.shape == (3,)
    assert u.robot_pose == pytest.approx([2, 3, 0.5])
    assert u.robot_velocity == (0.0, 0.0)
    assert u.goal == pytest.approx([8, 8]) and u.robot_radius == 0.2
    assert (u.max_speed, u.max_turn_rate, u.dt, u.step_count) == (1.0, 2.0, 0.1, 0)
    assert u.beam_angles.shape == (32,) and u.beam_angles[8] == pytest.approx(np.pi / 2)
    with pytest.raises(AttributeError):
        u.max_speed = 3.0
    sq = [[1, 7], [2, 7], [2, 8], [1, 8]]
    u.add_obstacle(sq)
    assert len(u.obstacles) == 2 and np.array_equal(u.obstacles[1], np.array(sq, dtype=float))
    assert len(u.scenario.obstacles) == 1  # the scenario itself is unchanged


@pytest.mark.parametrize("bad", [[[0, 0], [1, 1]], [[0, 0], [2, 2], [2, 0], [0, 2]], "square"])
def test_add_obstacle_validates(bad):
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    with pytest.raises(ScenarioError) as info:
        env.unwrapped.add_obstacle(bad)
    assert info.value.field == "obstacle"
    assert len(env.unwrapped.obstacles) == len(env.unwrapped.scenario.obstacles)


def test_non_finite_action_is_refused_and_state_kept():
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    pose = env.unwrapped.robot_pose.copy()
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    np.testing.assert_array_equal(env.unwrapped.robot_pose, pose)
    obs, reward, *_ = env.step(np.array([0.5, 0.0], np.float32))
    assert np.isfinite(obs).all() and np.isfinite(reward)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("bad", [(np.inf, 0.0), (0.0, -np.inf), (0.5, np.nan), (np.inf, np.inf)])
def test_non_finite_usual_action_is_refused(dtype, bad):
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(np.array(bad, dtype))


def test_observation_vector_is_the_float64_arithmetic_rounded_once():
    from fuzzy_gym.envs.observations import VectorObservation

    layout = VectorObservation(4, 5.0, 0.5, 2.0, (0.0, 0.0, 6.0, 8.0))
    layout.set_goal((3.0, 4.0), 0.2, (0.0, 0.0, 6.0, 8.0))
    ranges = np.array([0.1, 2.5, 5.0, 1.0 / 3.0])
    # robot at (0, 0) facing +x: the goal 5 m away (half the 10 m diagonal), bearing (0.6, 0.8)
    obs = layout.observe(ranges, 0.0, 0.0, 0.0, -0.25, 3.0, 5.0)
    expected = np.array([0.02, 0.5, 1.0, (1.0 / 3.0) / 5.0, 0.5, 0.6, 0.8, -0.5, 1.0])
    np.testing.assert_array_equal(obs, expected.astype(np.float32))
    at_goal = layout.observe(ranges, 3.0, 4.0, 1.0, 0.0, 0.0, 0.0)  # no bearing: (1, 0)
    np.testing.assert_array_equal(at_goal[4:], np.float32([0.0, 1.0, 0.0, 0.0, 0.0]))


def test_add_obstacle_keeps_clear_of_robot_and_goal():
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    x, y = env.unwrapped.robot_pose[:2]
    gx, gy = env.unwrapped.scenario.goal
    for cx, cy, what in ((x, y, "the robot"), (gx, gy, "the goal"), (x + 1.25, y, "the robot")):
        with pytest.raises(ScenarioError, match=what):  # covering it, or 0.05 m from it
            env.unwrapped.add_obstacle([[cx - 1.2, cy - 1], [cx + 1, cy - 1], [cx + 1, cy + 1],
                                        [cx - 1.2, cy + 1]])
    assert len(env.unwrapped.obstacles) == len(env.unwrapped.scenario.obstacles)


def test_physics_substeps_are_bounded():
    with pytest.raises(ValueError, match="substeps"):
        gym.make("FuzzyNav-v0", substeps=10**6)
    with pytest.raises(ValueError, match="max_speed, dt"):  # from gym.make or the first reset
        gym.make("FuzzyNav-v0", max_speed=1e6).reset(seed=0)


def test_sparse_reward():
    env = gym.make("FuzzyNav-v0", reward_type="sparse")
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(2, dtype=np.float32))
    assert reward == -1.0 and info["rewards"] == {"sparse": -1.0, "collision": 0.0}


def test_reset_option_switches_scenario():
    env = gym.make("FuzzyNav-v0", max_steps=3000)  # one time limit for both maps
    env.reset(seed=0, options={"scenario": "u_trap"})
    assert env.unwrapped.scenario.name == "u_trap"
    env.reset()
    assert env.unwrapped.scenario.name == "u_trap"
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"bogus": 1})


def test_reset_option_scenario_of_another_time_limit_is_refused():
    # the default map's limit is 2000 steps, u_trap's 3000: the TimeLimit cannot follow
    env = gym.make("FuzzyNav-v0")
    assert env.spec.max_episode_steps == 2000
    with pytest.raises(ValueError, match="options: scenario max_steps 3000 differs"):
        env.reset(options={"scenario": "u_trap"})


def test_random_map_kwargs():
    env = gym.make("FuzzyNav-Random-v0", map_kwargs={"n_obstacles": 4, "concave_fraction": 0.5})
    env.reset(seed=0)
    first = env.unwrapped.scenario
    assert len(first.obstacles) == 4
    env.reset()
    assert env.unwrapped.scenario != first  # a new map every reset


def test_goal_env_compute_reward_matches_sparse_step_reward():
    env = gym.make("FuzzyNavGoal-v0", scenario={
        "name": "g", "arena": [0, 0, 10, 10], "robot": {"radius": 0.2, "start": [2, 5, 0]},
        "goal": [5, 5]}, random_start_goal="none")
    obs, info = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert (obs["achieved_goal"] == pytest.approx([2, 5])
            and obs["desired_goal"] == pytest.approx([5, 5]))
    compute = env.unwrapped.compute_reward
    rewards = []
    for _ in range(60):
        obs, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert compute(obs["achieved_goal"], obs["desired_goal"], info) == reward
        rewards.append(reward)
        if terminated:
            break
    assert info["is_success"] and rewards[-1] == 0.0 and set(rewards[:-1]) == {-1.0}
    # batched, info as an array of dicts
    achieved = np.array([[5.0, 5.1], [1.0, 1.0], [5.29, 5.0]], dtype=np.float32)
    desired = np.tile(np.array([5.0, 5.0], dtype=np.float32), (3, 1))
    out = compute(achieved, desired, np.array([info] * 3))
    assert out.shape == (3,) and out.tolist() == [0.0, -1.0, 0.0]
    assert isinstance(compute(achieved[1], desired[1], info), float)
    # vector envs have no compute_reward (SB3 would take them for goal envs)
    assert not hasattr(gym.make("FuzzyNav-v0").unwrapped, "compute_reward")


def test_her_replay_buffer_smoke():
    from stable_baselines3 import SAC, HerReplayBuffer

    # short episodes: HER samples only from finished ones
    scenario = {**fuzzy_gym.load_scenario("default").to_dict(), "max_steps": 20}
    env = gym.make("FuzzyNavGoal-v0", scenario=scenario, max_steps=20)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs={"n_sampled_goal": 2, "goal_selection_strategy": "future"},
                learning_starts=40, batch_size=16, train_freq=20, gradient_steps=1,
                policy_kwargs={"net_arch": [16]}, seed=0, device="cpu")
    model.learn(total_timesteps=80)
    assert model.replay_buffer.size() > 0


@pytest.mark.parametrize("action",
                         [[1.0, 0.0, 0.5], ["1", "0"], np.zeros((1, 2)), 0.5, [True, False], None])
def test_malformed_actions_are_refused_by_name(action):
    env = FuzzyNavEnv()
    env.reset(seed=0)
    before = env.robot_pose
    with pytest.raises(ValueError, match="action: expected 2 numbers"):
        env.step(action)
    np.testing.assert_array_equal(env.robot_pose, before)
    env.step(np.array([0.5, 0.0], np.float32))  # a well-formed action still steps
    env.step((1, 0))


def test_success_bonus_is_paid_once():
    # stepping on after termination, still at the goal, pays no second bonus
    scenario = dict(name="near", arena=[0, 0, 10, 10],
                    robot=dict(radius=0.2, start=[5.0, 5.0, 0.0]),
                    goal=[5.05, 5.0], goal_tolerance=0.3)
    far = dict(scenario, robot=dict(radius=0.2, start=[4.0, 5.0, 0.0]))
    env = FuzzyNavEnv(scenario=far)
    env.reset(seed=0)
    paid = []
    for _ in range(100):
        _, _, terminated, _, info = env.step([0.5, 0.0])
        paid.append(info["rewards"]["success"])
        if info["is_success"]:
            break
    assert terminated and paid[-1] == FuzzyNavEnv.SUCCESS_BONUS
    for _ in range(3):  # stepping on after termination, still at the goal: no second bonus
        _, _, _, _, info = env.step([0.0, 0.0])
        paid.append(info["rewards"]["success"])
    assert paid.count(FuzzyNavEnv.SUCCESS_BONUS) == 1


def test_goal_env_observation_holds_nothing_of_the_goal_so_hindsight_relabelling_is_consistent():
    """A transition relabelled with another desired goal (HER) must be one the env gives for that
    goal: the same observation, and compute_reward's reward equal to the env's."""
    world = {"name": "g", "arena": [0, 0, 10, 10], "robot": {"radius": 0.2, "start": [2, 5, 0.0]},
             "obstacles": [[[6, 1], [7, 1], [7, 3], [6, 3]]]}
    env_a = gym.make("FuzzyNavGoal-v0", scenario={**world, "goal": [8, 8]},
                     random_start_goal="none")
    # a goal passed on the way
    env_b = gym.make("FuzzyNavGoal-v0", scenario={**world, "goal": [4.0, 5.1]},
                     random_start_goal="none")
    obs_a, _ = env_a.reset(seed=0)
    obs_b, _ = env_b.reset(seed=0)
    assert obs_a["observation"].shape == (env_a.unwrapped.n_beams + 4,)
    assert env_a.observation_space["observation"].contains(obs_a["observation"])
    compute = env_a.unwrapped.compute_reward
    rng = np.random.default_rng(0)
    agreed = 0
    for _ in range(40):
        action = np.array([1.0, rng.uniform(-0.05, 0.05)], np.float32)
        obs_a, _, term_a, _, info_a = env_a.step(action)
        obs_b, reward_b, term_b, _, _ = env_b.step(action)
        np.testing.assert_array_equal(obs_a["observation"], obs_b["observation"])
        np.testing.assert_array_equal(obs_a["achieved_goal"], obs_b["achieved_goal"])
        # env_a's transition relabelled with env_b's goal: the reward env_b paid
        assert compute(obs_a["achieved_goal"], obs_b["desired_goal"], info_a) == reward_b
        agreed += reward_b == 0.0
        if term_a or term_b:
            break
    assert agreed == 1  # the relabelled goal was reached on the way (the case HER learns from)


def test_goal_id_has_an_episode_length_for_her():
    from fuzzy_gym.envs import GOAL_EPISODE_STEPS

    env = gym.make("FuzzyNavGoal-v0", collision="penalize")
    env.reset(seed=0)
    steps = 0
    term = trunc = False
    while not (term or trunc):
        _, _, term, trunc, _ = env.step(np.zeros(2, np.float32))
        steps += 1
    assert (steps, trunc, term) == (GOAL_EPISODE_STEPS, True, False)


@pytest.mark.parametrize("action", [
    np.array([0.3, -0.7], np.float32), np.array([0.3, -0.7], np.float16),
    np.array([0.3, -0.7], ">f8"), np.array([0.3, 9.0, -0.7])[::2], [0.3, -0.7],
    (np.float32(0.3), -0.7), np.array([1, -1]), np.array([0.3, -0.7], np.longdouble),
])
def test_every_form_of_an_action_steps_as_its_float64_values(action):
    # the speed and turn are read as the float64 numbers the entries hold, whatever their
    # dtype, byte order or container: the same pose and observation, bit for bit
    want = np.array([float(a) for a in action])
    envs = [gym.make("FuzzyNav-v0"), gym.make("FuzzyNav-v0")]
    for env in envs:
        env.reset(seed=2)
    for _ in range(5):
        got, ref = envs[0].step(action), envs[1].step(want)
        assert got[0].tobytes() == ref[0].tobytes() and got[1] == ref[1]
    np.testing.assert_array_equal(envs[0].unwrapped.robot_pose, envs[1].unwrapped.robot_pose)
    assert envs[0].unwrapped.robot_velocity[0] != 0.0


@pytest.mark.parametrize("action", [np.array([0.0, np.nan], np.float16),
                                    np.array([np.inf, 0.0], ">f8"), [float("nan"), 0.0]])
def test_non_finite_entries_of_any_form_are_refused(action):
    env = gym.make("FuzzyNav-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: must be finite, got \[(nan|inf|0\.0), "):
        env.step(action)
