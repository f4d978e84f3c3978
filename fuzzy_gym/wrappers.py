"""Wrappers that put the fuzzy planner under an RL agent."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fuzzy_gym.checks import is_real
from fuzzy_gym.follower import PlannerFollower

__all__ = ["FuzzyActionWrapper"]


class FuzzyActionWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Let an agent act on top of the fuzzy planner.

    ``mode="residual"``: the agent's action in ``Box(-1, 1, (2,))`` is scaled by
    ``scale`` (default 1: the agent can move each command by up to 1, half its range) and added
    to the planner's action (eq. 17 through the unicycle conversion), then clipped to
    ``[-1, 1]``. A zero action reproduces the scripted ``agents.FuzzyPolicy`` exactly (both
    drive the env through :class:`fuzzy_gym.follower.PlannerFollower`).

    ``safety=True`` (the default) keeps the combined command from driving into the two
    nearest surfaces within the planner's contact band (``0.25 * sigma``), the rule the planner
    applies to its own field: the part of the forward command the residual adds toward such a
    surface, and the part of the turn command it adds that turns the motion further into it,
    are scaled down, all of them at contact (:func:`fuzzy_gym.control.limit_inward`); and the
    combined forward command's own approach to them is kept to a speed the robot can brake
    from within half the gap (:func:`fuzzy_gym.control.limit_approach`: a residual that turns
    the heading into a wall would otherwise let the planner's own tracking drive into it).
    The residual is otherwise untouched, and a zero residual still reproduces the policy
    exactly.
    Before that, liveness: the combined forward command keeps at least the planner's
    ``guide_floor`` share (0.2) of the planner's own, and where the planner turns in place
    (no forward command) the turn keeps that share of its turn, so a residual can slow the
    planner's progress but not cancel or reverse it (:func:`fuzzy_gym.control.keep_progress`).
    ``knowledge="seen"`` gives the planner only the obstacles the lidar has hit.

    ``mode="observe"``: the agent's action goes to the env unchanged and the
    planner's action is appended to the observation (2 more entries), so the
    learner can see it. ``observe_planner=True`` appends it in residual mode too.

    The planner's action is the one for the state the observation describes.
    """

    def __init__(self, env: gym.Env, mode: str = "residual", scale: float = 1.0,
                 observe_planner: bool = False, safety: bool = True, knowledge: str = "full",
                 **planner_params):
        gym.utils.RecordConstructorArgs.__init__(self, mode=mode, scale=scale,
                                                 observe_planner=observe_planner, safety=safety,
                                                 knowledge=knowledge, **planner_params)
        super().__init__(env)
        if mode not in ("residual", "observe"):
            raise ValueError(f"mode: expected 'residual' or 'observe', got {mode!r}")
        if not isinstance(safety, (bool, np.bool_)):
            raise ValueError(f"safety: expected a bool, got {safety!r}")
        self.safety = bool(safety)
        if (not is_real(scale)
                or not np.isfinite(scale) or scale < 0):
            raise ValueError(f"scale: must be a finite number >= 0, got {scale!r}")
        if not isinstance(env.action_space, spaces.Box) or env.action_space.shape != (2,):
            raise TypeError(f"env: FuzzyActionWrapper needs a Box((2,)) action space, "
                            f"got {env.action_space}")
        self.mode = mode
        self.scale = float(scale)
        self.follower = PlannerFollower(env, knowledge, **planner_params)
        self.observe_planner = observe_planner or mode == "observe"
        self._planner_action = np.zeros(2, dtype=np.float32)
        if self.observe_planner:
            obs = env.observation_space
            if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
                raise TypeError(f"env: observing the planner needs a flat Box observation space, "
                                f"got {obs}")
            self.observation_space = spaces.Box(
                np.r_[obs.low, -1.0, -1.0].astype(np.float32),
                np.r_[obs.high, 1.0, 1.0].astype(np.float32),
                dtype=np.float32,
            )

    @property
    def planner_action(self) -> np.ndarray:
        """The planner's action for the current state (normalised, ``(2,)``)."""
        return self._planner_action.copy()

    def _observe(self, obs):
        self._planner_action = self.follower.act()
        if self.observe_planner:
            obs = np.concatenate([obs, self._planner_action]).astype(np.float32)
        return obs

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.follower.map.forget()
        self.follower.reset()
        return self._observe(obs), info

    def action(self, action) -> np.ndarray:
        """The action sent to the env for the agent's ``action``."""
        a = np.asarray(action, dtype=np.float32).reshape(2)
        if self.mode == "observe":
            return np.clip(a, -1.0, 1.0)
        if not self.follower.in_step():  # an obstacle was added since the observation
            self._planner_action = self.follower.act()
        combined = np.clip(self._planner_action + self.scale * a, -1.0, 1.0).astype(np.float32)
        return self.follower.safe(self._planner_action, combined) if self.safety else combined

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        info = dict(info, planner_action=self._planner_action.copy())
        return self._observe(obs), reward, terminated, truncated, info
