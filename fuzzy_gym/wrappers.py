"""Wrappers that put the fuzzy planner under an RL agent."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fuzzy_gym.checks import is_real
from fuzzy_gym.envs.arguments import action as env_action
from fuzzy_gym.follower import PlannerFollower
from fuzzy_gym.safety import SAFETY_VERSION, check_safety_version

__all__ = ["FuzzyActionWrapper", "check_action", "check_on_top"]


def check_action(action) -> tuple[float, float]:
    """The two entries of an action (speed, turn) as floats, refused as ``FuzzyNavEnv.step``
    refuses them (the env's own check): anything but two finite real numbers (a third entry,
    a ``(1, 2)`` array, bools, complex numbers, strings, NaN, +-inf) is a ``ValueError``
    naming ``action``."""
    return env_action(action)


class FuzzyActionWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Let an agent act on top of the fuzzy planner.

    ``mode="residual"``: the agent's action in ``Box(-1, 1, (2,))`` is scaled by
    ``scale`` (default 1: the agent can move each command by up to 1, half its range) and added
    to the planner's action (eq. 17 through the unicycle conversion), then clipped to
    ``[-1, 1]``. A zero action reproduces the scripted ``agents.FuzzyPolicy`` exactly (both
    drive the env through :class:`fuzzy_gym.follower.PlannerFollower`).

    ``safety=True`` (the default) applies the residual's safety rules of ``safety_version``
    (:mod:`fuzzy_gym.safety`; default :data:`~fuzzy_gym.safety.SAFETY_VERSION`, 2; version 1
    is selectable for the models trained with it). Both keep, first, liveness: the combined
    forward command keeps at least the planner's ``guide_floor`` share (0.2) of the planner's
    own, and where the planner turns in place the turn keeps that share of its turn
    (:func:`fuzzy_gym.safety.keep_progress`); then the planner's contact band: within
    ``0.25 * sigma`` of its two nearest surfaces, what the residual adds toward one (forward,
    or turning the motion further in) is scaled down, all of it at contact
    (:func:`fuzzy_gym.safety.limit_inward`). Version 2 then sends every command, the
    planner's own included, through the braking envelope (:func:`fuzzy_gym.shield.shield`):
    a command is sent only if, after it, the robot can still brake to a stop short of every
    surface the planner knows, at its actual (lagging) speed and turn rate and the env's
    acceleration limits; so the robot never touches a known surface, under any dynamics and
    any residual, and a zero residual is exactly ``agents.FuzzyPolicy`` (which sends its
    commands through the same envelope). Its ``info`` has ``shield_bound`` (the envelope
    changed the command) and ``shield_late`` (a surface became known inside the braking path:
    the one case the envelope cannot keep clear of). Version 1's third rule is the approach
    bound instead (:func:`fuzzy_gym.safety.limit_approach`, on residual commands only).
    ``safety=False``: the combined command is sent as it is.
    ``knowledge="seen"`` gives the planner only the obstacles the lidar has hit.

    ``mode="observe"``: the agent's action goes to the env unchanged and the
    planner's action is appended to the observation (2 more entries), so the
    learner can see it. ``observe_planner=True`` appends it in residual mode too.

    The planner's action is the one for the state the observation describes (with the
    safety rules of version 2, full knowledge and the planner not observed, it is found with
    the agent's action, in the same compiled call as the rules).
    """

    def __init__(self, env: gym.Env, mode: str = "residual", scale: float = 1.0,
                 observe_planner: bool = False, safety: bool = True, knowledge: str = "full",
                 safety_version: int = SAFETY_VERSION, **planner_params):
        gym.utils.RecordConstructorArgs.__init__(self, mode=mode, scale=scale,
                                                 observe_planner=observe_planner, safety=safety,
                                                 knowledge=knowledge,
                                                 safety_version=safety_version,
                                                 **planner_params)
        super().__init__(env)
        self.safety, self.safety_version, scale = check_on_top(mode, safety, safety_version,
                                                               scale)
        if not isinstance(env.action_space, spaces.Box) or env.action_space.shape != (2,):
            raise TypeError(f"env: FuzzyActionWrapper needs a Box((2,)) action space, "
                            f"got {env.action_space}")
        self.mode = mode
        self.scale = float(scale)
        self.follower = PlannerFollower(env, knowledge, **planner_params)
        # the safety rules read the planner's nearest surfaces at the state observed: found
        # with the planner's action, in the same compiled call
        self._nearest = mode == "residual" and self.safety
        self.observe_planner = observe_planner or mode == "observe"
        self._planner_action: np.ndarray | None = np.zeros(2, dtype=np.float32)
        # safety version 2, the full map, the planner's action not observed: it is found with
        # the agent's action, in the same compiled call as the safety rules (None until then;
        # seen mode looks at each observation, where the lidar's hits are recorded)
        self._version_2 = mode == "residual" and self.safety and self.safety_version == 2
        self._lazy = self._version_2 and self.follower.map.knowledge == "full"
        self._sent = None  # the safety's verdict on the action last computed (version 2)
        if self.observe_planner:
            obs = env.observation_space
            if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
                raise TypeError(f"env: observing the planner needs a flat Box observation space, "
                                f"got {obs}")
            self._lazy = False
            self.observation_space = spaces.Box(
                np.r_[obs.low, -1.0, -1.0].astype(np.float32),
                np.r_[obs.high, 1.0, 1.0].astype(np.float32),
                dtype=np.float32,
            )
        # the one-call step (the rules of version 2, the full map, the planner not observed):
        # the agent's action checked here and the planner's command, the rules and the envelope
        # in one compiled call, unless a subclass sends other actions
        self._one_call = self._lazy and type(self).action is FuzzyActionWrapper.action

    @property
    def planner_action(self) -> np.ndarray:
        """The planner's action for the current state (normalised, ``(2,)``)."""
        if self._planner_action is None:
            self._planner_action = self.follower.observe(self._nearest)
        return self._planner_action.copy()

    def _observe(self, obs):
        if self._lazy:
            self._planner_action = None
            return obs
        self._planner_action = self.follower.observe(self._nearest)
        if self.observe_planner:
            obs = np.concatenate([obs, self._planner_action]).astype(np.float32)
        return obs

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.follower.map.forget()
        self.follower.reset()
        return self._observe(obs), info

    def action(self, action) -> np.ndarray:
        """The action sent to the env for the agent's ``action`` (two finite real numbers, as
        the env takes them: anything else is a ``ValueError`` naming ``action``)."""
        a0, a1 = check_action(action)
        self._sent = None
        follower = self.follower
        if self._version_2:
            if self._planner_action is None:  # the planner's action and the rules in one call
                self._sent, self._planner_action = follower._residual_at(a0, a1, self.scale)
                return self._sent.action
            if follower.refresh():  # an obstacle was added since the observation
                self._planner_action = follower.observe(self._nearest)
            self._sent = follower._residual_v2(self._planner_action, a0, a1, self.scale)
            return self._sent.action
        a = np.array((a0, a1), dtype=np.float32)
        if self.mode == "observe":
            return np.clip(a, -1.0, 1.0)
        if not follower.in_step():  # an obstacle was added since the observation
            self._planner_action = follower.observe(self._nearest)
        combined = self._planner_action + self.scale * a  # float32, clipped to [-1, 1]:
        np.minimum(np.maximum(combined, -1.0, out=combined), 1.0, out=combined)
        if not self.safety:
            return combined
        if self.safety_version == 1:
            return self.follower.safe(self._planner_action, combined, 1)
        self._sent = self.follower.residual_safe(self._planner_action, combined, 2)
        return self._sent.action

    def step(self, action):
        if self._one_call:
            a0, a1 = env_action(action)
            sent, planner_action, bound, late = self.follower._residual_step(
                a0, a1, self.scale, True)
            self._planner_action = None  # the next observation's is found with its action
            out = self.env.step(sent)
            # the env's info is new each step: the array is the info's own
            info = out[4]
            info["planner_action"] = planner_action
            info["shield_bound"], info["shield_late"] = bound, late
            return out
        sent = self.action(action)
        if self._sent is not None:
            self.follower.commit(self._sent)  # the braking the next step holds
        obs, reward, terminated, truncated, info = self.env.step(sent)
        # the array is the info's own: the next observation binds a new one
        info = dict(info, planner_action=self._planner_action)
        if self._sent is not None:
            info["shield_bound"], info["shield_late"] = self._sent.bound, self._sent.late
        return self._observe(obs), reward, terminated, truncated, info


def check_on_top(mode: str, safety, safety_version, scale) -> tuple[bool, int, float]:
    """The on-top wrappers' arguments checked (``ValueError`` naming the field): ``safety``
    as a bool, the safety rules' version, ``scale`` as a float."""
    if mode not in ("residual", "observe"):
        raise ValueError(f"mode: expected 'residual' or 'observe', got {mode!r}")
    if not isinstance(safety, (bool, np.bool_)):
        raise ValueError(f"safety: expected a bool, got {safety!r}")
    version = check_safety_version(safety_version)
    if not is_real(scale) or not np.isfinite(scale) or scale < 0:
        raise ValueError(f"scale: must be a finite number >= 0, got {scale!r}")
    return bool(safety), version, float(scale)
