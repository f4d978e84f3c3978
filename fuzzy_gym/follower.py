"""The paper's planner driving one env: eq. 17 at the robot, kept in step with the map.

:class:`PlannerFollower` holds a :class:`~fuzzy_gym.fuzzy.FuzzyPlanner` for the env's map (or
what is known of it, :mod:`fuzzy_gym.knowledge`), adds the obstacles that appear
(:meth:`FuzzyPlanner.add_obstacle`), and turns the reference velocity into the env's action
(:func:`fuzzy_gym.control.velocity_to_action`). The scripted ``agents.FuzzyPolicy`` and the
residual :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` both drive the env through it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzy_gym.control import residual_safety, velocity_to_action
from fuzzy_gym.fuzzy import FuzzyParams, FuzzyPlanner
from fuzzy_gym.knowledge import MapKnowledge

__all__ = ["PlannerFollower", "planner_for_env", "planner_params", "ADD_AT_MOST"]

#: obstacles that appeared since the last step that :meth:`PlannerFollower.sync` adds one by one
#: (``FuzzyPlanner.add_obstacle``); more than this at once and it rebuilds the planner
ADD_AT_MOST = 2


def planner_params(env: Any, **params) -> FuzzyParams:
    """The planner's parameters for ``env``: ``v_att`` defaults to half the env's top speed, so
    the drift of eq. 18 (``2 v_att``) runs at top speed."""
    params.setdefault("v_att", 0.5 * env.unwrapped.max_speed)
    return FuzzyParams(**params)


def planner_for_env(env: Any, obstacles: list | None = None, **params) -> FuzzyPlanner:
    """A :class:`FuzzyPlanner` for the env's current map (scenario plus added obstacles), or for
    ``obstacles`` in its arena (parameters as :func:`planner_params`)."""
    u = env.unwrapped
    s = u.scenario
    obstacles = u.obstacles if obstacles is None else obstacles
    return FuzzyPlanner([np.asarray(o) for o in obstacles], s.arena, s.goal, s.robot_radius,
                        planner_params(env, **params))


class PlannerFollower:
    """Drive a FuzzyNav ``env`` by the fuzzy planner (``knowledge``: a :class:`MapKnowledge` or
    its name; other keywords: :class:`FuzzyParams`)."""

    def __init__(self, env: Any, knowledge: MapKnowledge | str = "full", **params):
        if not all(hasattr(env.unwrapped, a)
                   for a in ("scenario", "obstacles", "robot_pose", "max_speed")):
            raise TypeError(f"env: the fuzzy planner needs a FuzzyNav env (scenario, obstacles, "
                            f"robot_pose), got {env}")
        planner_params(env, **params)  # bad parameters fail here, by name
        self.env = env
        self.map = knowledge if isinstance(knowledge, MapKnowledge) else MapKnowledge(knowledge)
        self.params = params
        self.planner: FuzzyPlanner | None = None
        self._scenario = None
        self._built_from: list = []  # the obstacle arrays the planner holds, in order

    def reset(self) -> None:
        """A new episode: the planner is rebuilt where the map may differ (a new scenario; seen
        mode, which starts from the walls again)."""
        if self.env.unwrapped.scenario is not self._scenario or self.map.knowledge == "seen":
            self.planner = None

    def in_step(self) -> bool:
        """Whether the planner holds exactly the obstacles known now (the same arrays, so a reset
        that brings new ones, or the same number of other ones, is noticed)."""
        now, had = self.map.obstacles(self.env.unwrapped), self._built_from
        return (self.planner is not None and self.env.unwrapped.scenario is self._scenario
                and len(now) == len(had) and all(a is b for a, b in zip(now, had, strict=True)))

    def sync(self) -> FuzzyPlanner:
        """The planner for the map known now: rebuilt on a new map, else extended by the
        obstacles that appeared (``add_obstacle``; rebuilt when more than
        :data:`ADD_AT_MOST` appeared at once, as a seen-mode's first scan can: a rebuild costs
        about two additions, ``fuzzy-gym bench planner``, and gives the same planner)."""
        u = self.env.unwrapped
        now = self.map.obstacles(u)
        n = len(self._built_from)
        extends = (self.planner is not None and u.scenario is self._scenario and len(now) >= n
                   and all(a is b for a, b in zip(now, self._built_from, strict=False))
                   and len(now) - n <= ADD_AT_MOST)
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
        return self.sync().velocity(self.env.unwrapped.robot_pose[:2])

    def act(self) -> np.ndarray:
        """The env's normalised action ``(2,)`` that follows the reference velocity."""
        u = self.env.unwrapped
        return velocity_to_action(self.reference_velocity(), u.robot_pose, u.max_speed,
                                  u.max_turn_rate)

    def safe(self, planner_action: np.ndarray, action: np.ndarray) -> np.ndarray:
        """``action`` under the residual's safety at the robot's pose
        (:func:`fuzzy_gym.control.residual_safety`: liveness, the contact band, the approach
        bound) against the planner's two nearest surfaces there. An action equal to the
        planner's is returned as it is, so a zero residual reproduces ``FuzzyPolicy``
        exactly."""
        planner = self.sync()
        u = self.env.unwrapped
        pose = u.robot_pose
        r, alpha = planner.nearest_surfaces(pose[:2])
        return residual_safety(planner_action, action, float(pose[2]), r, alpha,
                               0.25 * planner.sigma, planner.params.guide_floor, u.max_speed,
                               u.max_turn_rate, u.max_accel, u.dt, float(u.robot_velocity[1]),
                               u.max_angular_accel)
