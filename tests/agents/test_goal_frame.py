"""``GoalFrameExtractor``: the goal in the robot frame from the goal ids' three keys, the same
for a relabelled goal as for the env's own, and SAC + HER training with it."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

import fuzzy_gym  # noqa: F401 (registers the ids)
from agents.goal_frame import GoalFrameExtractor

GOAL = "FuzzyNavGoal-v0"


def _batch(obs: dict) -> dict[str, torch.Tensor]:
    return {k: torch.as_tensor(np.asarray(v, np.float32))[None] for k, v in obs.items()}


def test_goal_in_robot_frame_from_geometry():
    """Robot at (10, 10) facing +y (cos 0, sin 1), goal at (13, 14): 4 m ahead, 3 m to its
    right; the default arena (0..20 m) has a half diagonal of 10 sqrt(2) m."""
    env = gym.make(GOAL)
    ext = GoalFrameExtractor(env.observation_space)
    n = env.observation_space["observation"].shape[0]
    robot = np.zeros(n, np.float32)
    robot[n - 4:n - 2] = (0.0, 1.0)
    obs = {"observation": robot, "achieved_goal": [10.0, 10.0], "desired_goal": [13.0, 14.0]}
    f = ext(_batch(obs))[0].numpy()
    scale = 10.0 * math.sqrt(2.0)
    assert ext.features_dim == n + 5 == f.shape[0]
    np.testing.assert_array_equal(f[:n], robot)
    np.testing.assert_allclose(f[n:], [4.0 / scale, -3.0 / scale, 5.0 / scale, 0.0, 0.0],
                               atol=1e-6)
    env.close()


def test_relabelled_goal_gives_the_features_of_an_env_with_that_goal():
    """A transition relabelled with another goal (HER) gives the features the env would give
    with that goal: a reset with the same start and the relabelled goal as its own."""
    env = gym.make(GOAL)
    ext = GoalFrameExtractor(env.observation_space)
    obs, _ = env.reset(seed=3)
    start = env.unwrapped.robot_pose
    other = np.array([4.0, 16.0], np.float32)
    relabelled = {**obs, "desired_goal": other}
    obs2, _ = env.reset(seed=3, options={"start": start.tolist(), "goal": other.tolist()})
    np.testing.assert_array_equal(obs2["observation"], obs["observation"])
    np.testing.assert_array_equal(ext(_batch(relabelled)).numpy(), ext(_batch(obs2)).numpy())
    env.close()


def test_refuses_a_space_without_the_goal_keys():
    with pytest.raises(TypeError, match="observation_space"):
        GoalFrameExtractor(gym.make("FuzzyNav-v0").observation_space)


def _goal_space(observation=None, achieved=None):
    box2 = spaces.Box(0.0, 20.0, (2,), np.float32)
    return spaces.Dict({"observation": observation or spaces.Box(-1, 1, (36,), np.float32),
                        "achieved_goal": achieved or box2, "desired_goal": box2})


@pytest.mark.parametrize("space, message", [
    (_goal_space(observation=spaces.Discrete(3)), r"^observation_space\['observation'\]: "),
    (_goal_space(observation=spaces.Box(-1, 1, (3,))), r"^observation_space\['observation'\]: "),
    (_goal_space(achieved=spaces.Box(0, 20, (3,))), r"^observation_space\['achieved_goal'\]: "),
    (_goal_space(achieved=spaces.Box(-np.inf, np.inf, (2,))),
     r"^observation_space\['achieved_goal'\]: its bounds are the arena"),
])
def test_refuses_goal_spaces_it_cannot_read(space, message):
    """A wrong key's space is named, not an index error or NaN features later."""
    with pytest.raises(TypeError, match=message):
        GoalFrameExtractor(space)
    assert GoalFrameExtractor(_goal_space()).features_dim == 36 + 5


def test_sac_her_trains_and_predicts_with_the_extractor():
    """A few hundred steps of SAC + HER with the extractor in the actor and both critics."""
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make(GOAL, goal_distance=(1, 3), max_steps=50)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                policy_kwargs={"features_extractor_class": GoalFrameExtractor,
                               "net_arch": [32, 32]},
                learning_starts=100, batch_size=32, seed=0, device="cpu")
    model.learn(total_timesteps=200)
    assert isinstance(model.actor.features_extractor, GoalFrameExtractor)
    assert isinstance(model.critic.features_extractor, GoalFrameExtractor)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    env.close()
