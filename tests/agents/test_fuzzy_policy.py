"""The paper's fuzzy planner as a scripted policy (``agents.FuzzyPolicy``): it reaches the goal
on every bundled map, follows obstacles added at run time, refuses what it cannot drive, and is
what the residual wrapper does under a zero residual."""

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym
from agents import FuzzyPolicy
from fuzzy_gym.wrappers import FuzzyActionWrapper


def _run(env, policy, seed=0, max_steps=None):
    obs, info = env.reset(seed=seed)
    policy.reset(seed)
    poses, collisions = [], 0
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        poses.append(env.unwrapped.robot_pose.copy())
        collisions += info["collision"]
        if terminated or truncated or (max_steps and len(poses) >= max_steps):
            return info, np.array(poses), collisions


@pytest.mark.parametrize("name", fuzzy_gym.bundled_scenarios())
def test_fuzzy_policy_reaches_the_goal_without_collision(name):
    env = gym.make("FuzzyNav-v0", scenario=name)
    info, poses, collisions = _run(env, FuzzyPolicy(env))
    assert info["is_success"], f"ended at {poses[-1]}"
    assert collisions == 0


def test_zero_residual_reproduces_the_scripted_policy_exactly():
    env = gym.make("FuzzyNav-v0", scenario="u_trap")
    _, poses_scripted, _ = _run(env, FuzzyPolicy(env), max_steps=150)
    wrapped = FuzzyActionWrapper(gym.make("FuzzyNav-v0", scenario="u_trap"), mode="residual",
                                 scale=0.5)
    wrapped.reset(seed=0)
    poses = []
    for _ in range(150):
        _, _, term, trunc, info = wrapped.step(np.zeros(2, dtype=np.float32))
        poses.append(wrapped.unwrapped.robot_pose.copy())
        if term or trunc:
            break
    np.testing.assert_array_equal(np.array(poses), poses_scripted[: len(poses)])


@pytest.mark.parametrize("safety", [True, False])
def test_zero_residual_reproduces_the_policy_with_or_without_safety(safety):
    wrapped = FuzzyActionWrapper(gym.make("FuzzyNav-v0", scenario="u_trap"), safety=safety)
    plain = gym.make("FuzzyNav-v0", scenario="u_trap")
    policy = FuzzyPolicy(plain)
    wrapped.reset(seed=0)
    obs, _ = plain.reset(seed=0)
    for _ in range(200):
        action, _ = policy.predict(obs)
        obs, _, term, trunc, _ = plain.step(action)
        wrapped.step(np.zeros(2, np.float32))
        np.testing.assert_array_equal(wrapped.unwrapped.robot_pose, plain.unwrapped.robot_pose)
        if term or trunc:
            break


def test_zero_residual_matches_the_policy_after_add_obstacle():
    w = FuzzyActionWrapper(gym.make("FuzzyNav-v0"), mode="residual", scale=0.5)
    w.reset(seed=0)
    for _ in range(20):
        w.step(np.zeros(2))
    # between observation and action
    w.unwrapped.add_obstacle([[9, 14], [12, 14], [12, 15], [9, 15]])
    np.testing.assert_array_equal(w.action(np.zeros(2)), FuzzyPolicy(w.env).predict(None)[0])


def test_obstacle_added_mid_episode_is_avoided():
    env = gym.make("FuzzyNav-v0", scenario="default")
    policy = FuzzyPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(policy.predict(obs)[0])
    x, y, _ = env.unwrapped.robot_pose
    # a wall across the robot's way, 1.5 m ahead along its current path direction
    block = np.array([[x + 1.0, y + 1.0], [x + 1.6, y + 1.0], [x + 1.6, y + 4.0],
                      [x + 1.0, y + 4.0]])
    env.unwrapped.add_obstacle(block)
    collisions, info = 0, {}
    for _ in range(3000):
        obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
        collisions += info["collision"]
        if term or trunc:
            break
    assert len(policy.planner.obstacles) == len(env.unwrapped.obstacles)
    assert info["is_success"] and collisions == 0


def test_planner_follows_obstacles_across_resets():
    """An obstacle added in one episode is gone after the reset; one added in the next episode is
    seen, even when the count of obstacles is the same as before (found by a stress test)."""
    env = gym.make("FuzzyNav-v0")
    policy = FuzzyPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    first = [[14, 2], [15, 2], [15, 3], [14, 3]]
    env.unwrapped.add_obstacle(first)
    policy.predict(obs)
    assert np.array_equal(policy.planner.obstacles[-1], first)
    obs, _ = env.reset(seed=1)
    policy.reset(1)
    second = [[9, 14], [12, 14], [12, 15], [9, 15]]
    env.unwrapped.add_obstacle(second)
    policy.predict(obs)
    assert np.array_equal(policy.planner.obstacles[-1], second)
    assert len(policy.planner.obstacles) == len(env.unwrapped.obstacles)
    obs, _ = env.reset(seed=2)
    policy.predict(obs)
    assert len(policy.planner.obstacles) == len(env.unwrapped.scenario.obstacles)


def test_scripted_policy_refuses_what_it_cannot_drive():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("FuzzyNav-v0", n_envs=2, seed=0)
    # SB3's VecEnvs have an `unwrapped` since 2.x: the hint, not a TypeError from deep inside
    with pytest.raises(TypeError,
                       match="drives one env, not a vector env of 2.*venv.envs|vec_env.envs"):
        FuzzyPolicy(venv)
    with pytest.raises(TypeError, match="not a vector env of 2"):
        FuzzyPolicy(gym.make_vec("FuzzyNav-v0", num_envs=2, vectorization_mode="sync"))
    policy = FuzzyPolicy(venv.envs[0])
    with pytest.raises(ValueError, match="batch of 2"):
        policy.predict(venv.reset())


def test_scripted_policy_refuses_observations_of_another_env():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env_a, env_b = Monitor(gym.make("FuzzyNav-v0")), Monitor(gym.make("FuzzyNav-v0"))
    env_a.reset(seed=0)
    # it used to act on env_a's frozen state while env_b drove on: -19.8 over 2,000 steps
    with pytest.raises(ValueError, match="did not step"):
        evaluate_policy(FuzzyPolicy(env_a), env_b, n_eval_episodes=1)
    # its own env, and predict asked twice for one state, are fine
    policy = FuzzyPolicy(env_a)
    obs, _ = env_a.reset(seed=1)
    assert np.array_equal(policy.predict(obs)[0], policy.predict(obs)[0])
    mean, _ = evaluate_policy(FuzzyPolicy(env_b), env_b, n_eval_episodes=1)
    assert mean > 10  # reaches the goal (success bonus 10, plus progress)



def test_predicts_usual_call_sends_what_the_checked_call_sends():
    # one observation and no episode start (the usual call) against a batch of one with
    # SB3's episode starts (the checked path), on two copies of one episode; a subclass's
    # own act() is what its predict sends
    class Braking(FuzzyPolicy):
        def act(self, observation=None):
            return np.zeros(2, dtype=np.float32)

    env_a, env_b = gym.make("FuzzyNav-Random-v0"), gym.make("FuzzyNav-Random-v0")
    usual, checked = FuzzyPolicy(env_a), FuzzyPolicy(env_b)
    obs_a, _ = env_a.reset(seed=3)
    obs_b, _ = env_b.reset(seed=3)
    usual.reset()
    for step in range(120):
        a, _ = usual.predict(obs_a)
        b, _ = checked.predict(obs_b[None], episode_start=np.array([step == 0]))
        assert a.shape == (2,) and a.dtype == np.float32 and b.shape == (1, 2)
        assert np.array_equal(a, b[0])
        assert usual.last_shield.bound == checked.last_shield.bound
        obs_a, *_ = env_a.step(a)
        obs_b, *_ = env_b.step(b[0])
    assert np.array_equal(obs_a, obs_b)
    braking = Braking(env_a)
    assert np.array_equal(braking.predict(obs_a)[0], np.zeros(2, np.float32))


def test_an_act_set_on_the_instance_later_is_what_predict_sends():
    # an act() put on the instance (a wrapper, a mock) after the policy was made is called on
    # every step, the usual call included
    env = gym.make("FuzzyNav-v0")
    policy = FuzzyPolicy(env)
    obs, _ = env.reset(seed=0)
    first, _ = policy.predict(obs)
    assert np.abs(first).max() > 0.1  # the planner drives off at once
    policy.act = lambda observation=None: np.zeros(2, np.float32)
    for _ in range(3):
        action, _ = policy.predict(obs)
        assert np.array_equal(action, np.zeros(2, np.float32))
        obs, *_ = env.step(action)
    del policy.act  # the class's own again: the planner's command
    assert np.abs(policy.predict(obs)[0]).max() > 0.1
