"""The base of every scripted agent: SB3's ``predict`` over an env it can read.

A scripted policy is *global*: it reads the map and the robot's state from
the env it controls (``env.unwrapped``: ``scenario``, ``obstacles``,
``robot_pose``, ``robot_velocity``, ``max_speed``, ``max_turn_rate``, ``dt``,
``goal``...) rather than from the observation. It still has the signature of
``stable_baselines3.common.type_aliases.PolicyPredictor``, so SB3's
``evaluate_policy`` and this package's harness score it like a trained model.

Subclasses implement :meth:`ScriptedPolicy.act` (one action for the env's
current state) and, when they keep per-episode state, :meth:`reset`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzy_gym.knowledge import KNOWLEDGE, MapKnowledge

__all__ = ["KNOWLEDGE", "ScriptedPolicy"]

_FLOAT32 = np.dtype(np.float32)  # the dtype of the actions returned


class ScriptedPolicy:
    """Base class: holds the env, answers ``predict`` with :meth:`act`.

    Parameters
    ----------
    env : the (possibly wrapped) ``FuzzyNavEnv`` this policy drives; it is read
        through ``env.unwrapped`` at every step.

    Lifecycle: the caller resets the env first, then calls
    ``policy.reset(seed=episode_seed)``, then ``predict`` once per step.
    ``predict(..., episode_start=[True])`` also calls ``reset()`` (no seed), as
    SB3's ``evaluate_policy`` signals episode starts that way.
    """

    #: name used in results tables; subclasses override
    name: str = "scripted"

    def __init__(self, env: Any, knowledge: str = "full"):
        # SB3's VecEnvs (step_async) and Gymnasium's vector envs (single_observation_space) have
        # num_envs; since SB3 2.x they have an `unwrapped` too, so that is no test
        if hasattr(env, "num_envs") and (hasattr(env, "step_async")
                                         or hasattr(env, "single_observation_space")):
            raise TypeError("env: a scripted policy drives one env, not a vector env of "
                            f"{env.num_envs}; give it one of them (e.g. vec_env.envs[0] for a "
                            "DummyVecEnv)")
        self.map = MapKnowledge(knowledge)  # what the policy knows of the env's obstacles
        self.env = env
        # read once: a wrapper's bare env does not change (None: read when asked, and failing)
        self._bare = getattr(env, "unwrapped", None)
        self._last_call: tuple | None = None  # (step_count, pose, observation) at the last predict
        # the dimensions of a batch of observations (None: a space without a shape, or none),
        # read once: a wrapper's observation space is a chain of lookups
        shape = getattr(getattr(env, "observation_space", None), "shape", None)
        self._batch_ndim = None if shape is None else len(shape) + 1

    @property
    def unwrapped(self) -> Any:
        """The bare env (``env.unwrapped``): scenario, pose, obstacles, scales."""
        return self.env.unwrapped if self._bare is None else self._bare

    # --- what the policy knows of the map -------------------------------------------------
    @property
    def knowledge(self) -> str:
        """``"full"`` or ``"seen"`` (:mod:`fuzzy_gym.knowledge`)."""
        return self.map.knowledge

    def known_obstacles(self) -> list[np.ndarray]:
        """The obstacles the policy plans with: with ``knowledge="full"`` every obstacle of the
        env now (the scenario's and any added since reset); with ``"seen"`` only those a lidar
        beam has hit since the episode began (``env.lidar_hits``), in the order they were hit."""
        return self.map.obstacles(self.unwrapped)

    @property
    def discoveries(self) -> list[tuple]:
        """Seen mode: ``(obstacle index, step, x, y, cx, cy)`` for each obstacle of this episode
        (:attr:`fuzzy_gym.knowledge.MapKnowledge.discoveries`)."""
        return self.map.discoveries

    # --- hooks for subclasses -------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Start of an episode (after ``env.reset``). ``seed`` reseeds stochastic policies.
        Subclasses call it: a seen-mode policy forgets the obstacles it knew."""
        self.map.forget()

    def act(self, observation: np.ndarray | None) -> np.ndarray:
        """The normalised action ``(2,)`` float32 in ``[-1, 1]`` for the env's current state."""
        raise NotImplementedError

    # --- SB3 PolicyPredictor --------------------------------------------------------------
    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray] | None,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """``(action, state)`` as SB3's ``BasePolicy.predict``; ``state`` passes through.

        A batched observation (one more leading axis than the env's
        observation space, as a one-env ``VecEnv`` gives) gets a batched
        ``(1, 2)`` action back. The policy controls one env, so only batches of
        one make sense.
        """
        if type(observation) is np.ndarray:
            batched = observation.ndim == self._batch_ndim
        else:
            batched = _is_batched(observation, self._batch_ndim)
        if batched:
            if len(observation) != 1:
                raise ValueError(f"observation: a batch of {len(observation)}; a scripted "
                                 "policy drives one env (it reads the state from it), so only "
                                 "batches of one make sense")
            seen = observation[0]
        else:
            seen = observation
        if episode_start is not None and _starts(episode_start):
            self.reset()
        # _check_same_env's usual case, one predict per step, without the call
        last, env = self._last_call, self._bare
        step = None if env is None else getattr(env, "step_count", None)
        if last is not None and step is not None and last[0] != step and seen is not None:
            self._last_call = (step, None, seen)
        else:
            self._check_same_env(seen)
        action = self.act(observation)
        if type(action) is not np.ndarray or action.dtype is not _FLOAT32:
            action = np.asarray(action, dtype=np.float32)
        return (action[None] if batched else action), state

    def _check_same_env(self, observation: Any) -> None:
        """Refuse observations from another env: the policy acts on the state of its own env,
        so an observation that changed while that env did not step (same step count, same
        pose) comes from an env the caller steps instead
        (``evaluate_policy(FuzzyPolicy(a), b)``)."""
        env = self.unwrapped if self._bare is None else self._bare
        step = getattr(env, "step_count", None)
        if step is None or observation is None:
            return
        last = self._last_call
        # the usual case, one predict per step: no pose read
        if last is not None and last[0] != step:
            self._last_call = (step, None, observation)
            return
        pose = getattr(env, "robot_pose", None)
        if pose is None:
            return
        pose = np.array(pose, dtype=float)
        self._last_call = (step, pose, observation)
        if last is None or last[1] is None or not np.array_equal(last[1], pose):
            return
        same = (all(np.array_equal(last[2][k], observation[k]) for k in observation)
                if isinstance(observation, dict) and isinstance(last[2], dict)
                else np.array_equal(np.asarray(last[2]), np.asarray(observation)))
        if not same:
            raise ValueError(
                f"observation: changed while the env this {type(self).__name__} drives did not "
                f"step (still at step {step}): a scripted policy acts on the state of the env it "
                "was built on, so build it on the env you step "
                "(evaluate_policy(FuzzyPolicy(env), env))")

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _starts(episode_start: Any) -> bool:
    """Whether ``episode_start`` (SB3's: a bool array of one, or any array-like) starts an
    episode: any of its entries true."""
    if type(episode_start) is np.ndarray and episode_start.dtype.kind == "b":
        return bool(episode_start.any())
    return bool(np.any(episode_start))


def _is_batched(observation: Any, batch_ndim: int | None) -> bool:
    """Whether ``observation`` has ``batch_ndim`` dimensions, one more than the observation
    space's (None: no space with a shape)."""
    if observation is None or batch_ndim is None or isinstance(observation, dict):
        return False
    ndim = observation.ndim if isinstance(observation, np.ndarray) else np.ndim(observation)
    return ndim == batch_ndim
