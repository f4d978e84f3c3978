"""The goal in the robot's frame, computed inside an SB3 policy for the goal ids.

``FuzzyNavGoal-v0``'s ``observation`` holds nothing derived from the goal (HER relabels
``desired_goal``, and a relabelled transition must be one the env would give), so the
direction to drive is ``desired_goal - achieved_goal`` turned by the heading: a product of
inputs, which an MLP learns slowly. :class:`GoalFrameExtractor` computes it in the network,
from the three keys of the observation each time the policy or a critic reads one, so a
relabelled goal gets its own feature and the data stay the env's:

    policy_kwargs={"features_extractor_class": GoalFrameExtractor}

It reads the raw observation (no ``VecNormalize``: it scales by the arena itself, from the
``achieved_goal`` space's bounds) and returns, in this order:

| features | meaning |
|---|---|
| n_beams + 4 | ``observation`` as the env gives it (lidar, heading's cos and sin, v, w) |
| 2 | the goal in the robot frame, ``R(-heading) (desired - achieved)``, over the half diagonal |
| 1 | the distance to the goal over the arena's half diagonal |
| 2 | ``achieved_goal`` mapped to ``[-1, 1]`` over the arena (where the robot is on the map) |
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

__all__ = ["GoalFrameExtractor", "goal_frame_features"]


def goal_frame_features(observation: torch.Tensor, achieved: torch.Tensor,
                        desired: torch.Tensor, centre: torch.Tensor,
                        half: torch.Tensor) -> torch.Tensor:
    """The features of :class:`GoalFrameExtractor` for a batch: ``observation`` ``(b, n + 4)``
    (the heading's cos and sin at ``n``, ``n + 1``), ``achieved`` and ``desired`` ``(b, 2)``
    (m), the arena's ``centre`` and half extents ``half`` ``(2,)`` (m); ``(b, n + 9)``."""
    cos, sin = observation[:, -4], observation[:, -3]
    delta = desired - achieved
    scale = torch.linalg.vector_norm(half)
    forward = (cos * delta[:, 0] + sin * delta[:, 1]) / scale
    left = (cos * delta[:, 1] - sin * delta[:, 0]) / scale
    distance = torch.linalg.vector_norm(delta, dim=1) / scale
    where = (achieved - centre) / half
    return torch.cat([observation, forward[:, None], left[:, None], distance[:, None], where],
                     dim=1)


def _check_space(space) -> None:
    """Refuse (``TypeError``, naming the key) a space that is not the goal ids' ``Dict``: an
    ``observation`` Box ``(n + 4,)`` (the heading's cos and sin at ``n``, ``n + 1``), and goal
    Boxes ``(2,)`` whose ``achieved_goal`` bounds (the arena) are finite."""
    keys = {"observation", "achieved_goal", "desired_goal"}
    if not isinstance(space, spaces.Dict) or set(space.spaces) != keys:
        raise TypeError("observation_space: GoalFrameExtractor needs the goal ids' Dict "
                        f"space with keys {sorted(keys)}, got {space}")
    obs = space["observation"]
    if not isinstance(obs, spaces.Box) or len(obs.shape) != 1 or obs.shape[0] < 4:
        raise TypeError(f"observation_space['observation']: expected a Box of shape (n + 4,) "
                        f"(lidar, heading's cos and sin, v, w), got {obs}")
    for key in ("achieved_goal", "desired_goal"):
        if not isinstance(space[key], spaces.Box) or space[key].shape != (2,):
            raise TypeError(f"observation_space[{key!r}]: expected a Box of shape (2,) "
                            f"(x, y in m), got {space[key]}")
    box = space["achieved_goal"]
    if not (np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high))
            and np.all(box.high > box.low)):
        raise TypeError("observation_space['achieved_goal']: its bounds are the arena and must "
                        f"be finite, low < high, got {box.low} .. {box.high}")


class GoalFrameExtractor(BaseFeaturesExtractor):
    """SB3 features extractor for the goal ids' ``Dict`` observations (module docstring)."""

    def __init__(self, observation_space: spaces.Dict):
        _check_space(observation_space)
        n_obs = int(observation_space["observation"].shape[0])
        super().__init__(observation_space, features_dim=n_obs + 5)
        box = observation_space["achieved_goal"]
        lo, hi = np.asarray(box.low, np.float32), np.asarray(box.high, np.float32)
        self.register_buffer("centre", torch.as_tensor((lo + hi) / 2.0))
        self.register_buffer("half_extent", torch.as_tensor((hi - lo) / 2.0))

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        return goal_frame_features(observations["observation"], observations["achieved_goal"],
                                   observations["desired_goal"], self.centre, self.half_extent)
