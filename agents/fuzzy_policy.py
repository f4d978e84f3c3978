"""The paper's fuzzy planner as a scripted policy (SB3 ``predict``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import ScriptedPolicy
from fuzzy_gym.follower import PlannerFollower, planner_for_env
from fuzzy_gym.fuzzy import FuzzyPlanner

__all__ = ["FuzzyPolicy", "planner_for_env"]


class FuzzyPolicy(ScriptedPolicy):
    """Follow the reference velocity of eq. 17 with the unicycle conversion of
    :mod:`fuzzy_gym.control`.

    The planner is global: built from the env's map at the first step of each
    map, it learns of obstacles added at run time (scenario events,
    ``env.unwrapped.add_obstacle``) through :meth:`FuzzyPlanner.add_obstacle`.
    ``knowledge="seen"`` starts it with the arena walls only and adds each obstacle
    the first time a lidar beam hits it (:meth:`~agents.base.ScriptedPolicy.known_obstacles`).
    Other keyword arguments are :class:`fuzzy_gym.fuzzy.FuzzyParams`.
    """

    name = "fuzzy"
    uses_map = True  # reads the env's obstacles (evaluation reports its update time)

    def __init__(self, env: Any, knowledge: str = "full", **params):
        super().__init__(env, knowledge)
        # checks the env and the parameters
        self.follower = PlannerFollower(env, self.map, **params)
        self.params = params

    @property
    def planner(self) -> FuzzyPlanner | None:
        """The planner for the map known now (built at the first step of each map)."""
        return self.follower.planner

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.follower.reset()

    def in_step(self) -> bool:
        """Whether the planner holds exactly the obstacles known now."""
        return self.follower.in_step()

    def reference_velocity(self) -> np.ndarray:
        """Eq. 17 at the robot's position (m/s, world frame)."""
        return self.follower.reference_velocity()

    def safe(self, planner_action: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``action`` under the residual wrapper's safety: the planner's progress kept
        (:func:`fuzzy_gym.control.keep_progress`), then what it adds toward the two nearest
        surfaces limited by the planner's contact band (:func:`fuzzy_gym.control.limit_inward`),
        then its approach to them bounded by what the robot can brake from
        (:func:`fuzzy_gym.control.limit_approach`)."""
        return self.follower.safe(planner_action, action)

    def act(self, observation=None) -> np.ndarray:
        return self.follower.act()
