"""SB3's ``VecEnv`` over a Gymnasium vector env of FuzzyNav envs (by default the native one).

``FuzzyNavVecEnv.make("FuzzyNav-Random-v0", 16)`` is 16 sub-envs of the native vector env
(``gym.make_vec(ID, num_envs=16, vectorization_mode="vector_entry_point")``: the robots stepped
in one call, one process) behind SB3's ``VecEnv`` API, so ``PPO("MlpPolicy", venv)`` trains on
it directly and ``VecNormalize`` / ``VecMonitor`` go on top. With ``on_top="residual"`` (or
``"observe"``) the planner under the agent is
:class:`fuzzy_gym.vector_wrappers.VectorFuzzyActionWrapper` (with the safety rules of version
2, all sub-envs' planner commands and rules in one compiled call).

SB3's semantics: a sub-env whose episode ended is reset in the same ``step_wait`` (the vector
env's ``reset(options={"reset_mask": done})``), its ``infos[i]`` holding
``terminal_observation``, and every row's ``TimeLimit.truncated`` (truncated and not
terminated), as ``DummyVecEnv`` writes them;
``seed(s)`` seeds the next reset with ``s + i``; ``get_attr``, ``set_attr`` and
``env_method`` act on the sub-envs themselves (read them; the vector env steps and resets
them), ``get_attr("spec")`` giving each sub-env's ``gym.make`` spec as ``DummyVecEnv`` does
and ``get_attr("render_mode")`` the vector env's for every sub-env.
After ``close()``, ``reset`` and ``step`` raise Gymnasium's ``ClosedEnvironmentError``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ClosedEnvironmentError
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from fuzzy_gym.safety import SAFETY_VERSION
from fuzzy_gym.vector_wrappers import VectorFuzzyActionWrapper, autoreset_mode, native_of, sub_envs

__all__ = ["FuzzyNavVecEnv", "batched_infos"]


def batched_infos(info: Mapping[str, Any], n: int) -> list[dict[str, Any]]:
    """Gymnasium's batched ``info`` (each key an array with its ``_key`` mask, a dict for a
    nested info) as SB3's list of ``n`` dicts, one per sub-env, each with the keys its mask
    marks."""
    rows: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get("_" + key)
        if isinstance(value, Mapping):
            values = batched_infos(value, n)
        elif isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype != object:
            values = value.tolist()
        else:
            values = list(value)
        if mask is None or mask.all():
            for row, v in zip(rows, values, strict=True):
                row[key] = v
        else:
            for row, m, v in zip(rows, mask.tolist(), values, strict=True):
                if m:
                    row[key] = v
    return rows


class FuzzyNavVecEnv(VecEnv):
    """SB3's ``VecEnv`` over the Gymnasium vector env ``venv`` (the native vector env, or a
    ``SyncVectorEnv``, with its autoreset in the next step or disabled: this class resets the
    sub-envs that ended itself, in the same step, as SB3 expects).

    ``get_images`` draws sub-env 0 only (the native vector env renders that one).
    """

    def __init__(self, venv: gym.vector.VectorEnv):
        mode = autoreset_mode(venv)
        if mode == AutoresetMode.SAME_STEP:
            raise ValueError("venv: autoreset_mode SameStep resets before this VecEnv sees the "
                             "end of an episode; make it with NextStep or Disabled")
        self.venv = venv
        self._native = native_of(venv)
        self._envs = None if self._native is not None else sub_envs(venv)
        self.render_mode = getattr(venv, "render_mode", None)
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._goal_obs = isinstance(self.observation_space, gym.spaces.Dict)
        self._closed = False

    @classmethod
    def make(cls, env_id: str, num_envs: int, env_kwargs: Mapping[str, Any] | None = None,
             on_top: str = "none", scale: float = 1.0, safety: bool = True,
             safety_version: int = SAFETY_VERSION, knowledge: str = "full",
             observe_planner: bool = False, **planner_params: Any) -> FuzzyNavVecEnv:
        """``num_envs`` sub-envs of ``env_id`` (``env_kwargs`` as ``gym.make`` takes them) in the
        native vector env, with the planner under the agent for ``on_top="residual"`` or
        ``"observe"`` (:class:`~fuzzy_gym.vector_wrappers.VectorFuzzyActionWrapper` of
        ``scale``, ``safety``, ``safety_version``, ``knowledge``, ``observe_planner`` and the
        planner's parameters, as ``FuzzyActionWrapper`` takes them)."""
        import fuzzy_gym  # noqa: F401 (registers the ids)

        if on_top not in ("none", "residual", "observe"):
            raise ValueError(f"on_top: expected 'none', 'residual' or 'observe', got "
                             f"{on_top!r:.40}")
        bare = env_id.split(":", 1)[-1]
        venv = gym.make_vec(bare, num_envs=num_envs, vectorization_mode="vector_entry_point",
                            **dict(env_kwargs or {}))
        if on_top != "none":
            venv = VectorFuzzyActionWrapper(venv, scale=scale, safety=safety,
                                            knowledge=knowledge, safety_version=safety_version,
                                            mode=on_top, observe_planner=observe_planner,
                                            **planner_params)
        return cls(venv)

    # --- SB3 VecEnv ------------------------------------------------------------------------
    def reset(self):
        self._check_open("reset")
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = batched_infos(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return self._sb3_obs(obs)

    def _sb3_obs(self, obs):
        """A ``Dict`` observation as SB3's ``DummyVecEnv`` returns it (an ``OrderedDict`` in
        the space's key order)."""
        if not self._goal_obs:
            return obs
        return OrderedDict((key, obs[key]) for key in self.observation_space.spaces)

    def step_async(self, actions: np.ndarray) -> None:
        self._check_open("step_async")
        self._actions = actions

    def step_wait(self):
        self._check_open("step_wait")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        done = np.logical_or(terminated, truncated)
        infos = batched_infos(info, self.num_envs)
        # every row's, as DummyVecEnv and SubprocVecEnv write it
        for row, cut in zip(infos, (truncated & ~terminated).tolist(), strict=True):
            row["TimeLimit.truncated"] = cut
        if done.any():
            for i in np.flatnonzero(done).tolist():
                infos[i]["terminal_observation"] = (
                    {k: v[i].copy() for k, v in obs.items()} if self._goal_obs else obs[i].copy())
            obs, reset_info = self.venv.reset(options={"reset_mask": done})
            for i, row in enumerate(batched_infos(reset_info, self.num_envs)):
                if done[i]:
                    self.reset_infos[i] = row
        return self._sb3_obs(obs), rewards.astype(np.float32), done, infos

    def close(self) -> None:
        self._closed = True
        self.venv.close()

    def _check_open(self, what: str) -> None:
        if self._closed:
            raise ClosedEnvironmentError(f"{what}: the VecEnv was closed (close())")

    def _sub(self, indices) -> list[Any]:
        idx = self._get_indices(indices)
        if self._native is not None:
            return [self._native.sub_env(i) for i in idx]
        return [self._envs[i] for i in idx]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if self._native is not None and attr_name in ("spec", "render_mode"):
            idx = self._get_indices(indices)
            if attr_name == "spec":  # gym.make's, as DummyVecEnv's
                return [self._native.sub_spec(i) for i in idx]
            # made with render_mode, the vector env draws sub-env 0 for all (SB3 asks each)
            return [self._native.render_mode] * len(idx)
        return [_wrapper_attr(e, attr_name) for e in self._sub(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for e in self._sub(indices):
            setattr(e.unwrapped if not hasattr(e, attr_name) else e, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None,
                   **method_kwargs) -> list[Any]:
        return [_wrapper_attr(e, method_name)(*method_args, **method_kwargs)
                for e in self._sub(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
        out = []
        for e in self._sub(indices):
            wrapped = False
            while isinstance(e, gym.Wrapper):
                wrapped = wrapped or isinstance(e, wrapper_class)
                e = e.env
            out.append(wrapped)
        return out

    def get_images(self) -> Sequence[np.ndarray | None]:
        frame = self.venv.render() if self.render_mode == "rgb_array" else None
        return [frame] + [None] * (self.num_envs - 1)


def _wrapper_attr(env: Any, name: str) -> Any:
    """``name`` of ``env`` as SB3's ``DummyVecEnv`` reads it (through a Gymnasium wrapper
    chain)."""
    getter = getattr(env, "get_wrapper_attr", None)
    return getter(name) if getter is not None else getattr(env, name)
