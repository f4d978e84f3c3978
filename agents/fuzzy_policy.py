"""The paper's fuzzy planner as a scripted policy (SB3 ``predict``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import ScriptedPolicy
from fuzzy_gym.batched_follower import BatchedFollower
from fuzzy_gym.follower import PlannerFollower, planner_for_env
from fuzzy_gym.fuzzy import FuzzyPlanner
from fuzzy_gym.safety import SAFETY_VERSION
from fuzzy_gym.shield import ShieldResult
from fuzzy_gym.vector_wrappers import batched_follower

__all__ = ["FuzzyPolicy", "BatchedFuzzyPolicy", "planner_for_env"]


class FuzzyPolicy(ScriptedPolicy):
    """Follow the reference velocity of eq. 17 with the unicycle conversion of
    :mod:`fuzzy_gym.control`.

    The planner is global: built from the env's map at the first step of each
    map, it learns of obstacles added at run time (scenario events,
    ``env.unwrapped.add_obstacle``) through :meth:`FuzzyPlanner.add_obstacle`.
    ``knowledge="seen"`` starts it with the arena walls only and adds each obstacle
    the first time a lidar beam hits it (:meth:`~agents.base.ScriptedPolicy.known_obstacles`).

    ``shield=True`` (the default) sends each command through the braking envelope
    (:func:`fuzzy_gym.shield.shield`, the safety rules' version 2): a command after which the
    robot could no longer brake to a stop short of a surface the planner knows is lowered to
    the closest one after which it can. The field's speed grows with ``max_speed``
    (``v_att``) while the robot's braking does not, so without it the planner can arrive at
    a wall faster than it can stop (``max_speed=3`` on ``narrow_gap``); where it does not bind
    the command is the planner's, bit for bit. ``shield=False``: the planner's command as it
    is (what a zero residual under the safety rules' version 1 sends).
    :attr:`last_shield` is the envelope's verdict on the last command (``bound``, ``late``).
    Other keyword arguments are :class:`fuzzy_gym.fuzzy.FuzzyParams`.
    """

    name = "fuzzy"
    uses_map = True  # reads the env's obstacles (evaluation reports its update time)

    def __init__(self, env: Any, knowledge: str = "full", shield: bool = True, **params):
        super().__init__(env, knowledge)
        if not isinstance(shield, (bool, np.bool_)):
            raise TypeError(f"shield: expected a bool, got {shield!r:.40}")
        # checks the env and the parameters
        self.follower = PlannerFollower(env, self.map, **params)
        self.shield = bool(shield)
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

    @property
    def last_shield(self) -> ShieldResult | None:
        """The braking envelope's verdict on the last command sent under it (None before)."""
        return self.follower.last_shield

    def planner_action(self) -> np.ndarray:
        """The planner's own command (eq. 17 through the unicycle tracking), before any
        safety rule: what a residual is added to."""
        return self.follower.act()

    def safe(self, planner_action: np.ndarray, action: np.ndarray,
             version: int = SAFETY_VERSION) -> np.ndarray:
        """``action`` under the residual wrapper's safety rules of ``version``
        (:mod:`fuzzy_gym.safety`: the planner's progress kept, the contact band, then the
        approach bound in version 1 or the braking envelope in version 2), as sent."""
        return self.follower.safe(planner_action, action, version)

    def act(self, observation=None) -> np.ndarray:
        return self.follower.shielded_act() if self.shield else self.follower.act()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """:meth:`ScriptedPolicy.predict <agents.base.ScriptedPolicy.predict>`; its usual call
        (one observation array, no episode start, the env stepped since the last call, the
        command under the envelope) goes to the follower at once."""
        if (episode_start is None and type(observation) is np.ndarray and self._plain()
                and observation.ndim != self._batch_ndim and self.shield):
            last, env = self._last_call, self._bare
            if last is not None and env is not None:
                step = getattr(env, "step_count", None)
                if step is not None and last[0] != step:
                    self._last_call = (step, None, observation)
                    return self.follower.shielded_act(), state  # (2,) float32, a new array
        return super().predict(observation, state, episode_start, deterministic)

    def _plain(self) -> bool:
        """Whether ``act`` is this class's own (no subclass, instance attribute or later patch
        changes it): only then may predict's usual call skip it."""
        return type(self).act is FuzzyPolicy.act and "act" not in self.__dict__


class BatchedFuzzyPolicy:
    """:class:`FuzzyPolicy` for the N sub-envs of a vector env (the native vector env, a
    Gymnasium ``SyncVectorEnv`` or an SB3 ``DummyVecEnv`` of FuzzyNav envs), all N commands in
    one compiled call (:class:`fuzzy_gym.batched_follower.BatchedFollower`): row ``i`` is
    what a :class:`FuzzyPolicy` on sub-env ``i`` sends, bit for bit. Arguments as
    :class:`FuzzyPolicy`'s.

    ``predict(observations (N, ...), state, episode_start (N,), deterministic)`` returns
    ``(N, 2)`` float32 actions; the rows of ``episode_start`` start a new episode (the braking
    envelope at rest, seen mode knowing nothing but the walls), as ``FuzzyPolicy.reset`` does:
    pass it after every autoreset (SB3's ``dones``; for Gymnasium's next-step autoreset, the
    rows the last step reset). :meth:`reset` starts every row (after the vector env's reset).
    """

    name = "fuzzy"
    uses_map = True

    def __init__(self, venv: Any, knowledge: str = "full", shield: bool = True, **params):
        if not isinstance(shield, (bool, np.bool_)):
            raise TypeError(f"shield: expected a bool, got {shield!r:.40}")
        self.venv = venv
        self.batch: BatchedFollower = batched_follower(venv, knowledge, **params)
        self.num_envs = self.batch.num_envs
        self.shield = bool(shield)
        self.params = params

    @property
    def knowledge(self) -> str:
        return self.batch.knowledge

    def reset(self, seed: int | None = None, rows: np.ndarray | None = None) -> None:
        """New episodes in ``rows`` (a bool mask; None: all)."""
        self.batch.reset(rows)

    def predict(self, observation: Any, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """``(actions (N, 2) float32, state)`` as SB3's ``predict`` for a batch of N."""
        n = self.num_envs
        first = (next(iter(observation.values())) if isinstance(observation, dict)
                 else observation)
        if first is not None and len(first) != n:
            raise ValueError(f"observation: a batch of {len(first)}, this policy drives {n} "
                             "sub-envs")
        if episode_start is not None:
            rows = np.asarray(episode_start, dtype=bool).reshape(n)
            if rows.any():
                self.batch.reset(rows)
        if self.shield:
            return self.batch.shielded()[0], state
        return self.batch.act(), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(num_envs={self.num_envs})"
