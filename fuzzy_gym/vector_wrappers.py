"""The residual wrapper over a vector env: N agents on top of N planners, one compiled call.

:class:`VectorFuzzyActionWrapper` is :class:`fuzzy_gym.wrappers.FuzzyActionWrapper`'s residual
mode for a Gymnasium vector env of FuzzyNav envs (a ``SyncVectorEnv`` of them, or any vector
env whose sub-envs :func:`sub_envs` can read): the agents' actions ``(N, 2)`` are added to the
planners' commands and pass the safety rules of version 2 for all N sub-envs in one compiled
call (:class:`fuzzy_gym.batched_follower.BatchedFollower`), each row bit for bit the single
wrapper's step on that sub-env.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorWrapper

from fuzzy_gym.batched_follower import BatchedFollower
from fuzzy_gym.checks import is_real
from fuzzy_gym.safety import SAFETY_VERSION, check_safety_version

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

    The residual mode of :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` (same arguments, same
    numbers): each row of the agents' ``(N, 2)`` actions is scaled by ``scale``, added to that
    sub-env's planner command and clipped, then with ``safety`` (the default) passes the
    safety rules of version 2 (the planner's progress kept, the contact band, the braking
    envelope); ``knowledge="seen"`` plans each sub-env's map from what its lidar hit. Every
    row's planner and rules run in one compiled call
    (:class:`~fuzzy_gym.batched_follower.BatchedFollower`), and a sub-env's planner is taken
    again only when its map changed. ``info`` holds, batched as Gymnasium's vector envs batch
    it (with the ``_KEY`` masks), ``planner_action`` ``(N, 2)``, and with ``safety``
    ``shield_bound`` and ``shield_late``. Rows that the vector env resets in this step
    (autoreset in the next step) are not planned (their action is ignored by the env).
    Safety version 1 is the single wrapper's alone (a ``ValueError`` here).
    """

    def __init__(self, env: gym.vector.VectorEnv, scale: float = 1.0, safety: bool = True,
                 knowledge: str = "full", safety_version: int = SAFETY_VERSION,
                 **planner_params):
        super().__init__(env)
        if not isinstance(safety, (bool, np.bool_)):
            raise ValueError(f"safety: expected a bool, got {safety!r}")
        if check_safety_version(safety_version) != 2:
            raise ValueError(f"safety_version: the vector wrapper runs the rules of version 2, "
                             f"got {safety_version}; version 1 is FuzzyActionWrapper's")
        if not is_real(scale) or not np.isfinite(scale) or scale < 0:
            raise ValueError(f"scale: must be a finite number >= 0, got {scale!r}")
        single = env.single_action_space
        if not isinstance(single, spaces.Box) or single.shape != (2,):
            raise TypeError(f"env: VectorFuzzyActionWrapper needs a Box((2,)) action space per "
                            f"sub-env, got {single}")
        self.scale, self.safety = float(scale), bool(safety)
        self.batch = batched_follower(env, knowledge, **planner_params)
        self._mode = autoreset_mode(env)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)  # rows the next step resets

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
        return obs, info

    def step(self, actions):
        a = check_actions(actions, self.num_envs)
        live = ~self._autoreset
        sent, planner, bound, late = self.batch.residual(a, self.scale, self.safety, True, live)
        obs, reward, terminated, truncated, info = self.env.step(sent)
        done = np.logical_or(terminated, truncated)
        if self._mode == AutoresetMode.NEXT_STEP:
            self.batch.reset(self._autoreset)  # reset by the env in this step
            self._autoreset = done
        elif self._mode == AutoresetMode.SAME_STEP:
            self.batch.reset(done)
        info = dict(info, planner_action=planner, _planner_action=live.copy())
        if self.safety:
            info.update(shield_bound=bound, _shield_bound=live.copy(), shield_late=late,
                        _shield_late=live.copy())
        return obs, reward, terminated, truncated, info
