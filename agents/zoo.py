"""rl-zoo3's ``train`` with the native vector env selectable.

``python -m agents.cli.zoo --vec-env native ARGS`` (:func:`zoo_train`) is
``python -m rl_zoo3.train ARGS`` (``--algo``,
``--env``, ``--gym-packages fuzzy_gym``, ``--conf-file configs/agents/ppo.yml``, ...) with its
training and evaluation envs built as :class:`agents.vec_env.FuzzyNavVecEnv` (the N sub-envs
stepped in one call) instead of a ``DummyVecEnv``; without ``--vec-env native`` the arguments
go to rl-zoo3 as they are. rl-zoo3's own hook does it: its ``ExperimentManager`` builds every
``VecEnv`` with ``default_vec_env_cls`` where that is set (its ``--vec-env`` itself takes only
``dummy`` and ``subproc``), calling it with the env factories it would hand a ``DummyVecEnv``;
:func:`zoo_vec_env` reads one env made by them (its id and arguments, the ``Monitor`` file, the
hyperparameters' ``env_wrapper``) and builds the native one to match.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from agents.vec_env import FuzzyNavVecEnv
from fuzzy_gym.wrappers import FuzzyActionWrapper

__all__ = ["zoo_vec_env", "zoo_train", "split_vec_env", "VEC_ENVS"]

# the wrappers gym.make puts under the Monitor, which the native vector env does itself
_MAKE_WRAPPERS = (gym.wrappers.TimeLimit, gym.wrappers.OrderEnforcing,
                  gym.wrappers.PassiveEnvChecker)


def zoo_vec_env(env_fns: Sequence[Callable[[], gym.Env]], **vec_env_kwargs: Any) -> VecEnv:
    """The native ``FuzzyNavVecEnv`` of as many sub-envs as ``env_fns`` (rl-zoo3's
    ``default_vec_env_cls``; SB3's ``make_vec_env`` calls it as it calls ``DummyVecEnv``).

    One env of ``env_fns[0]`` is made and closed to read the id and arguments of its spec,
    its ``Monitor`` (file and ``info_keywords``: a ``VecMonitor`` of them on top, one file for
    all sub-envs) and the wrapper above it: none, or ``FuzzyActionWrapper`` (the vector
    wrapper with its arguments); anything else is a ``ValueError``."""
    if vec_env_kwargs:
        raise ValueError(f"vec_env_kwargs: the native vector env takes none, got "
                         f"{sorted(vec_env_kwargs)}")
    probe = env_fns[0]()
    try:
        monitor, on_top = _read_chain(probe)
        spec = probe.spec
        if spec is None or not spec.id.split("/")[-1].startswith("FuzzyNav"):
            raise ValueError(f"env: the native vector env runs the FuzzyNav ids, got "
                             f"{None if spec is None else spec.id}")
        kwargs = dict(spec.kwargs)
        if spec.max_episode_steps != probe.unwrapped.max_steps:
            kwargs["max_episode_steps"] = spec.max_episode_steps
    finally:
        probe.close()
    venv = FuzzyNavVecEnv.make(spec.id, len(env_fns), kwargs, **on_top)
    if monitor is None:
        return venv
    filename = getattr(monitor.results_writer, "file_handler", None)
    return VecMonitor(venv, filename=None if filename is None else filename.name,
                      info_keywords=monitor.info_keywords)


def _read_chain(env: gym.Env) -> tuple[Monitor | None, dict[str, Any]]:
    """The ``Monitor`` in ``env``'s wrapper chain and ``FuzzyNavVecEnv.make``'s on-top
    arguments for the wrapper above it (refused where the native vector env has none)."""
    monitor, on_top = None, {}
    while isinstance(env, gym.Wrapper):
        if isinstance(env, Monitor):
            monitor = env
        elif isinstance(env, FuzzyActionWrapper) and not on_top and monitor is None:
            args = dict(env._saved_kwargs)  # gymnasium's RecordConstructorArgs
            on_top = {"on_top": args.pop("mode", "residual"), **args}
        elif not isinstance(env, _MAKE_WRAPPERS):
            raise ValueError(f"env_wrapper: the native vector env runs FuzzyActionWrapper "
                             f"or no wrapper, got {type(env).__name__}")
        env = env.env
    return monitor, on_top


#: the values of ``--vec-env``: the native vector env, and rl-zoo3's own two
VEC_ENVS = ("native", "dummy", "subproc")


def split_vec_env(args: list[str]) -> tuple[list[str], str | None]:
    """``args`` without their ``--vec-env`` options (any prefix of it argparse would take, with
    its value after a space or ``=``) and the last one's value (``None`` where there is none),
    each value checked against :data:`VEC_ENVS` (``ValueError``: ``--vec-env: reason``)."""
    kept, value, i = [], None, 0
    while i < len(args):
        name, eq, given = args[i].partition("=")
        if len(name) < 5 or not "--vec-env".startswith(name):
            kept.append(args[i])
            i += 1
            continue
        if not eq:
            given = args[i + 1] if i + 1 < len(args) else None
            i += 1
        i += 1
        if given is None:
            raise ValueError("--vec-env: a value is needed")
        if given not in VEC_ENVS:
            raise ValueError(f"--vec-env: {given!r} is not one of {', '.join(VEC_ENVS)}")
        value = given
    return kept, value


def zoo_train(args: Sequence[str]) -> None:
    """rl-zoo3's ``train`` on the command-line arguments ``args`` (``python -m rl_zoo3.train``'s),
    with every env of the run :func:`zoo_vec_env`'s where ``args`` hold ``--vec-env native``
    (taken out before rl-zoo3 reads them); without it, rl-zoo3's own run."""
    args, value = split_vec_env(list(args))
    native = value == "native"
    if value not in (None, "native"):
        args += ["--vec-env", value]
    from rl_zoo3 import train as zoo_module
    from rl_zoo3.exp_manager import ExperimentManager

    manager = ExperimentManager
    if native:
        manager = type("NativeExperimentManager", (ExperimentManager,),
                       {"default_vec_env_cls": staticmethod(zoo_vec_env)})
    saved = sys.argv, zoo_module.ExperimentManager
    sys.argv, zoo_module.ExperimentManager = [saved[0][0], *args], manager
    try:
        zoo_module.train()
    finally:
        sys.argv, zoo_module.ExperimentManager = saved
