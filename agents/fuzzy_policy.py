"""The paper's fuzzy planner as a scripted policy (SB3 ``predict``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import ScriptedPolicy
from fuzzy_gym.control import limit_inward, velocity_to_action
from fuzzy_gym.fuzzy import FuzzyPlanner

__all__ = ["FuzzyPolicy", "planner_for_env"]


def planner_for_env(env: Any, obstacles: list | None = None, **params) -> FuzzyPlanner:
    """A :class:`FuzzyPlanner` for the env's current map (scenario plus added obstacles), or for
    ``obstacles`` in its arena.

    ``v_att`` defaults to half the env's top speed, so the drift of eq. 18
    (``2 v_att``) runs at top speed.
    """
    u = env.unwrapped
    s = u.scenario
    params.setdefault("v_att", 0.5 * u.max_speed)
    obstacles = u.obstacles if obstacles is None else obstacles
    return FuzzyPlanner([np.asarray(o) for o in obstacles], s.arena, s.goal, s.robot_radius, _params(params))


def _params(params):
    from fuzzy_gym.fuzzy.control_law import FuzzyParams

    return FuzzyParams(**params)


class FuzzyPolicy(ScriptedPolicy):
    """Follow the reference velocity of eq. 17 with the unicycle conversion of :mod:`fuzzy_gym.control`.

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
        if not all(hasattr(env.unwrapped, a) for a in ("scenario", "obstacles", "robot_pose", "max_speed")):
            raise TypeError(f"env: FuzzyPolicy needs a FuzzyNav env (scenario, obstacles, robot_pose), got {env}")
        _params({"v_att": 0.5 * env.unwrapped.max_speed, **params})  # bad parameters fail here, by name
        self.params = params
        self.planner: FuzzyPlanner | None = None
        self._scenario = None
        self._built_from: list = []  # the env's obstacle arrays the planner holds, in order

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        if self.unwrapped.scenario is not self._scenario or self.knowledge == "seen":
            self.planner = None

    def in_step(self) -> bool:
        """Whether the planner holds exactly the env's current obstacles (the same arrays, so
        a reset that brings new ones, or the same number of other ones, is noticed)."""
        now, had = self.known_obstacles(), self._built_from
        return (self.planner is not None and self.unwrapped.scenario is self._scenario and len(now) == len(had)
                and all(a is b for a, b in zip(now, had, strict=True)))

    def _sync(self) -> FuzzyPlanner:
        u = self.unwrapped
        now = self.known_obstacles()
        n = len(self._built_from)
        extends = (self.planner is not None and u.scenario is self._scenario and len(now) >= n
                   and all(a is b for a, b in zip(now, self._built_from, strict=False)))
        if not extends:
            self.planner = planner_for_env(self.env, now, **self.params)
            self._scenario = u.scenario
        else:
            for verts in now[n:]:
                self.planner.add_obstacle(verts)
        self._built_from = list(now)
        return self.planner

    def reference_velocity(self) -> np.ndarray:
        """Eq. 17 at the robot's position (m/s, world frame)."""
        return self._sync().velocity(self.unwrapped.robot_pose[:2])

    def safe(self, planner_action: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``action`` with what it adds to ``planner_action`` toward the two nearest surfaces
        limited by the planner's contact band (:func:`fuzzy_gym.control.limit_inward`)."""
        u = self.unwrapped
        planner = self._sync()
        pose = u.robot_pose
        r, alpha = planner.nearest_surfaces(pose[:2])
        return limit_inward(planner_action, action, float(pose[2]), r, alpha, 0.25 * planner.sigma)

    def act(self, observation=None) -> np.ndarray:
        u = self.unwrapped
        return velocity_to_action(self.reference_velocity(), u.robot_pose, u.max_speed, u.max_turn_rate)
