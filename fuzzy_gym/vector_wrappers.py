"""The planner wrapper over a vector env: N agents on top of N planners.

:class:`VectorFuzzyActionWrapper` is :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` (residual
and observe modes, the safety rules of both versions) for a Gymnasium vector env of FuzzyNav
envs (a ``SyncVectorEnv`` of them, or any vector env whose sub-envs :func:`sub_envs` can
read), each row bit for bit the single wrapper's step on that sub-env: in residual mode with
the rules of version 2 the agents' actions ``(N, 2)`` are added to the planners' commands and
pass the rules for all N sub-envs in one compiled call
(:class:`fuzzy_gym.batched_follower.BatchedFollower`); the observe mode, an observed planner
and the rules of version 1 take each row's single follower in turn."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorWrapper
from gymnasium.vector.utils import batch_space

from fuzzy_gym.batched_follower import BatchedFollower
from fuzzy_gym.checks import is_real
from fuzzy_gym.safety import SAFETY_VERSION
from fuzzy_gym.wrappers import check_on_top

__all__ = ["VectorFuzzyActionWrapper", "check_actions", "sub_envs", "native_of",
           "batched_follower", "autoreset_mode"]


def sub_envs(venv: Any) -> list[Any]:
    """The sub-envs of the vector env ``venv``, each readable as a FuzzyNav env (``scenario``,
    ``obstacles``, ``robot_pose``...): the native vector env's, a ``SyncVectorEnv``'s or an SB3
    ``DummyVecEnv``'s ``envs``. A vector env whose
    sub-envs live in other processes (``AsyncVectorEnv``, ``SubprocVecEnv``) has none here: a
    ``TypeError``."""
    base = venv
    while True:
        envs = getattr(base, "envs", None)
        if envs is not None:
            return list(envs)
        inner = getattr(base, "env", None) or getattr(base, "venv", None)
        if inner is None or inner is base:
            raise TypeError(f"venv: the planner reads each sub-env's state, so it needs a "
                            f"vector env that holds them in this process (SyncVectorEnv, the "
                            f"native vector env), got {type(venv).__name__}")
        base = inner


def native_of(venv: Any) -> Any:
    """The native vector env (:class:`fuzzy_gym.envs.vector_env.FuzzyNavVectorEnv`) under
    ``venv``'s wrappers (Gymnasium's, or an SB3 ``VecEnv`` over it), or None: it holds its
    robots' state in arrays (``robot_pose``, ``robot_velocity``) and brings a sub-env's own up
    to date on ``sub_env(k)``."""
    from fuzzy_gym.envs.vector_env import FuzzyNavVectorEnv

    base = venv
    while base is not None:
        if isinstance(base, FuzzyNavVectorEnv):
            return base
        # a Gymnasium wrapper's env, an SB3 VecEnv's (or its wrapper's) venv
        inner = getattr(base, "env", None) or getattr(base, "venv", None)
        base = inner if inner is not base else None
    return None


def batched_follower(venv: Any, knowledge: str = "full", **params) -> BatchedFollower:
    """A :class:`BatchedFollower` over the sub-envs of ``venv`` (:func:`sub_envs`), reading the
    native vector env's batched state where ``venv`` is one."""
    native = native_of(venv)
    if native is None:
        return BatchedFollower(sub_envs(venv), knowledge, **params)
    return BatchedFollower(native.envs, knowledge,
                           state=lambda: (native.robot_pose, native.robot_velocity),
                           sync=native.sub_env, **params)


def autoreset_mode(venv: Any) -> AutoresetMode:
    """The vector env's autoreset mode (Gymnasium's ``metadata["autoreset_mode"]``; a vector
    env that states none resets in the next step, Gymnasium's default)."""
    mode = getattr(venv, "metadata", {}).get("autoreset_mode", AutoresetMode.NEXT_STEP)
    return AutoresetMode(mode) if not isinstance(mode, AutoresetMode) else mode


def check_actions(actions: Any, n: int) -> np.ndarray:
    """``actions`` as ``(n, 2)`` float64: anything but ``n`` rows of two finite real numbers
    (bools, complex numbers, strings, NaN, +-inf) is a ``ValueError`` naming ``actions``."""
    a = np.asarray(actions) if not isinstance(actions, np.ndarray) else actions
    if a.dtype.kind not in "fiu" or a.shape != (n, 2):
        if a.dtype == object and a.shape == (n, 2) and all(is_real(v) for v in a.flat):
            a = a.astype(np.float64)
        else:
            raise ValueError(f"actions: expected ({n}, 2) real numbers (speed, turn per "
                             f"sub-env), got {a.dtype} {a.shape}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if not np.isfinite(a).all():
        rows = np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()
        raise ValueError(f"actions: must be finite, rows {rows[:8]} are not")
    return a


class VectorFuzzyActionWrapper(VectorWrapper):
    """Let N agents act on top of the fuzzy planner, one planner per sub-env's map.

    :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` for the N sub-envs of a vector env (same
    arguments, same numbers, row by row). Residual mode (the default): each row of the agents'
    ``(N, 2)`` actions is scaled by ``scale``, added to that sub-env's planner command and
    clipped, then with ``safety`` (the default) passes the safety rules of ``safety_version``
    (2: the planner's progress kept, the contact band, the braking envelope; 1: the approach
    bound instead of the envelope); ``knowledge="seen"`` plans each sub-env's map from what its
    lidar hit. With the rules of version 2 (or none) and the planner not observed, every row's
    planner and rules run in one compiled call
    (:class:`~fuzzy_gym.batched_follower.BatchedFollower`), and a sub-env's planner is taken
    again only when its map changed. ``mode="observe"`` (the agent's action sent as it is, the
    planner's appended to the observation), ``observe_planner=True`` and the rules of version 1
    take each row's single follower in turn, as the single wrapper does (a Python loop over
    the rows). ``info`` holds, batched as Gymnasium's vector envs batch it (with the ``_KEY``
    masks), ``planner_action`` ``(N, 2)``, and with the rules of version 2 ``shield_bound`` and
    ``shield_late``. Rows that the vector env resets in this step (autoreset in the next step)
    are not planned (their action is ignored by the env). An observed planner needs an
    autoreset in the next step or disabled (``SameStep``'s ``final_obs`` is the env's, made
    before this wrapper sees it).
    """

    def __init__(self, env: gym.vector.VectorEnv, scale: float = 1.0, safety: bool = True,
                 knowledge: str = "full", safety_version: int = SAFETY_VERSION,
                 mode: str = "residual", observe_planner: bool = False, **planner_params):
        super().__init__(env)
        safety, self.safety_version, scale = check_on_top(mode, safety, safety_version, scale)
        single = env.single_action_space
        if not isinstance(single, spaces.Box) or single.shape != (2,):
            raise TypeError(f"env: VectorFuzzyActionWrapper needs a Box((2,)) action space per "
                            f"sub-env, got {single}")
        self.mode, self.scale, self.safety = mode, float(scale), bool(safety)
        self.observe_planner = bool(observe_planner) or mode == "observe"
        self.batch = batched_follower(env, knowledge, **planner_params)
        self._mode = autoreset_mode(env)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)  # rows the next step resets
        # the single wrapper's per-row path: its planner action found at each observation
        self._rowwise = self.observe_planner or (
            mode == "residual" and self.safety and self.safety_version == 1)
        self._nearest = mode == "residual" and self.safety
        self._planner = np.zeros((self.num_envs, 2), dtype=np.float32)
        if self.observe_planner:
            self._observe_spaces(env)

    def _observe_spaces(self, env: gym.vector.VectorEnv) -> None:
        if self._mode == AutoresetMode.SAME_STEP:
            raise ValueError("env: observing the planner needs an autoreset in the next step "
                             "or disabled, got SameStep (its final_obs has no planner action)")
        obs = env.single_observation_space
        if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
            raise TypeError(f"env: observing the planner needs a flat Box observation space, "
                            f"got {obs}")
        self.single_observation_space = spaces.Box(
            np.r_[obs.low, -1.0, -1.0].astype(np.float32),
            np.r_[obs.high, 1.0, 1.0].astype(np.float32), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

    @property
    def followers(self) -> list:
        """The rows' :class:`~fuzzy_gym.follower.PlannerFollower`s."""
        return self.batch.followers

    def reset(self, *, seed=None, options=None):
        # read before the reset: SyncVectorEnv takes the mask out of the options
        mask = None if not options or "reset_mask" not in options else options["reset_mask"]
        obs, info = self.env.reset(seed=seed, options=options)
        self.batch.reset(mask)
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[np.asarray(mask, bool)] = False
        if self._rowwise:
            obs = self._observe(obs, None if mask is None else np.asarray(mask, bool))
        return obs, info

    def step(self, actions):
        a = check_actions(actions, self.num_envs)
        live = ~self._autoreset
        if self._rowwise:
            sent, planner, bound, late = self._rows_action(a, live)
        else:
            sent, planner, bound, late = self.batch.residual(a, self.scale, self.safety, True,
                                                             live)
        obs, reward, terminated, truncated, info = self.env.step(sent)
        done = np.logical_or(terminated, truncated)
        if self._mode == AutoresetMode.NEXT_STEP:
            self.batch.reset(self._autoreset)  # reset by the env in this step
            self._autoreset = done
        elif self._mode == AutoresetMode.SAME_STEP:
            self.batch.reset(done)
        if self._rowwise:
            obs = self._observe(obs, None)
        info = dict(info, planner_action=planner, _planner_action=live.copy())
        if self.safety and self.mode == "residual" and self.safety_version == 2:
            info.update(shield_bound=bound, _shield_bound=live.copy(), shield_late=late,
                        _shield_late=live.copy())
        return obs, reward, terminated, truncated, info

    # --- the single wrapper's path, row by row ---------------------------------------------
    def _observe(self, obs, rows: np.ndarray | None):
        """Each row's planner action at the state observed (``FuzzyActionWrapper._observe``),
        appended to the observations where the planner is observed."""
        idx = range(self.num_envs) if rows is None else np.flatnonzero(rows).tolist()
        for i in idx:
            self.batch._bring(i)
            self._planner[i] = self.batch.followers[i].observe(self._nearest)
        if not self.observe_planner:
            return obs
        return np.concatenate([obs, self._planner], axis=1).astype(np.float32)

    def _rows_action(self, a: np.ndarray, live: np.ndarray):
        """The commands sent for the agents' actions ``a``, row by row as
        ``FuzzyActionWrapper.action`` finds them: ``(sent, planner, bound, late)``."""
        n = self.num_envs
        sent, planner = np.zeros((n, 2), dtype=np.float32), np.zeros((n, 2), dtype=np.float32)
        bound, late = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        for i in np.flatnonzero(live).tolist():
            self.batch._bring(i)
            sent[i], b, lt = self._row_action(i, float(a[i, 0]), float(a[i, 1]))
            planner[i], bound[i], late[i] = self._planner[i], b, lt
        return sent, planner, bound, late

    def _row_action(self, i: int, a0: float, a1: float) -> tuple[np.ndarray, bool, bool]:
        f = self.batch.followers[i]
        if self.mode == "residual" and self.safety and self.safety_version == 2:
            if f.refresh():  # an obstacle was added since the observation
                self._planner[i] = f.observe(self._nearest)
            result = f._residual_v2(self._planner[i], a0, a1, self.scale)
            f.commit(result)  # the braking the next step holds
            return result.action, result.bound, result.late
        a = np.array((a0, a1), dtype=np.float32)
        if self.mode == "observe":
            return np.clip(a, -1.0, 1.0), False, False
        if not f.in_step():  # an obstacle was added since the observation
            self._planner[i] = f.observe(self._nearest)
        combined = self._planner[i] + self.scale * a  # float32, clipped to [-1, 1]
        np.minimum(np.maximum(combined, -1.0, out=combined), 1.0, out=combined)
        if not self.safety:
            return combined, False, False
        return f.safe(self._planner[i], combined, 1), False, False
