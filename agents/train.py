"""Stable-Baselines3 training on the fuzzy_gym envs, pure or on top of the fuzzy planner.

``train("ppo", "FuzzyNav-v0", "runs/ppo", timesteps=100_000)`` trains PPO and
writes into ``runs/ppo``::

    model.zip            the final model
    vecnormalize.pkl     its VecNormalize statistics (when the config normalises)
    config.yml           the exact resolved config: algo, env, scenario, on-top mode,
                         hyperparameters (as read), arguments, package versions
    best/                best_model.zip (best mean eval reward), its vecnormalize.pkl, config.yml
    evaluations.npz      EvalCallback's timesteps, rewards, lengths and successes
    curves.json          at every evaluation: success, collision, SPL, path ratio and time to
                         goal, and the episodes they come from (agents.curves)
    tb/                  TensorBoard logs (rollout/*, train/*, eval/mean_reward, eval/success_rate)

``fuzzy-gym evaluate --agent sb3:runs/ppo/model.zip`` (and ``make_agent``)
restores the normalisation and, from ``config.yml``, the on-top mode: a
residual model's action is added to the planner's, an observe model sees the
planner's action, exactly as :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` did
in training.

Hyperparameters come from rl-zoo3-style YAML (``configs/agents/ALGO.yml``):
top-level keys are env ids (``default`` is the fallback), each section holds
``n_timesteps``, ``policy``, ``n_envs``, ``normalize``, ``env_kwargs`` and the
algorithm's keyword arguments, with rl-zoo3's conventions (``lin_3e-4``
schedules, ``policy_kwargs`` as a ``dict(...)`` string, ``noise_type`` and
``noise_std`` for TD3/SAC action noise).

Residual mode starts at (almost) no effect: PPO's default initialisation of
its action head (orthogonal, gain 0.01) already gives a mean action of about
0; for SAC and TD3 the last layer of the actor (its mean) is zeroed, so the
first actions are the planner's plus exploration noise only
(``residual_zero_init`` in ``config.yml``).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Mapping
from functools import partial
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.caveats import budget_caveats, warn
from agents.curves import CURVE_METRICS, EpisodeMetrics, curve_point
from agents.literals import LiteralError, parse_literal
from agents.seed_ranges import check_disjoint, overlap_caveats, training_maps
from agents.warm_start import WARM_STARTS, behaviour_clone, collect_demonstrations
from fuzzy_gym.checks import is_integer
from fuzzy_gym.envs import arguments as env_arguments
from fuzzy_gym.envs import env_ids
from fuzzy_gym.files import InputError, printable, read_yaml, shown
from fuzzy_gym.safety import SAFETY_VERSION
from fuzzy_gym.scenario import load_scenario
from fuzzy_gym.wrappers import FuzzyActionWrapper

__all__ = [
    "ALGOS",
    "ON_TOP",
    "CONFIG_DIR",
    "TrainError",
    "load_hyperparams",
    "resolve_config",
    "make_env",
    "make_model",
    "build_vec_env",
    "train",
    "throughput",
    "package_versions",
    "random_maps",
]

ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}
ON_TOP = ("none", "residual", "observe")
# rl-zoo3-style hyperparameters, shipped with the package (configs/agents in the repo links here)
CONFIG_DIR = Path(str(importlib.resources.files("agents") / "configs" / "agents"))
_CONFIG_NAME = "config.yml"
#: the learning curves' raw JSON (:func:`agents.curves.curve_point` per evaluation)
CURVES_NAME = "curves.json"
# keys of an rl-zoo3 section that are not keyword arguments of the algorithm
_SPECIAL = {"n_timesteps", "n_envs", "normalize", "env_kwargs", "noise_type", "noise_std"}
_UNSUPPORTED = {"env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "monitor_kwargs"}


class TrainError(ValueError):
    """Bad training input (unknown algo or env, bad config, bad number): one-line message."""


# --- configuration -------------------------------------------------------------------------


def _bare_id(env_id: str) -> str:
    return env_id.split(":", 1)[1] if env_id.startswith("fuzzy_gym:") else env_id


def load_hyperparams(path: str | os.PathLike, env_id: str) -> dict[str, Any]:
    """The section of ``env_id`` (else ``default``) of an rl-zoo3-style YAML file, as written."""
    real, path = path, printable(str(path), 200)  # the file read; its form in messages
    try:
        data = read_yaml(real)
    except InputError as exc:
        if exc.field == "file":
            raise TrainError(f"config: cannot read {path} ({exc.reason})") from None
        raise TrainError(f"config: {path}: {exc}") from None
    if not isinstance(data, dict):
        raise TrainError(f"config: {path}: expected a mapping of env ids to hyperparameters")
    env_id = _bare_id(env_id)
    section = data.get(env_id, data.get(f"fuzzy_gym:{env_id}", data.get("default")))
    if section is None:
        have = printable(", ".join(map(str, data)), 200) or "none"
        raise TrainError(f"config: {path}: no section for {env_id} and no 'default' (have: {have})")
    if not isinstance(section, dict):
        raise TrainError(f"config: {path}: {env_id}: expected a mapping of hyperparameters")
    bad = sorted(set(section) & _UNSUPPORTED)
    if bad:
        raise TrainError(
            f"config: {path}: {env_id}.{printable(bad[0], 40)}: not supported by fuzzy-gym train "
            "(use --on-top for the planner wrapper)"
        )
    return dict(section)


def _eval_string(value: str, what: str) -> Any:
    """rl-zoo3 evaluates some strings as Python (``dict(net_arch=[64, 64])``); here they are
    read as literals (:func:`agents.literals.parse_literal`), never run."""
    try:
        return parse_literal(value, what)
    except LiteralError as exc:
        raise TrainError(str(exc)) from None


def _schedule(value: Any, key: str) -> Any:
    if isinstance(value, str):
        kind, _, initial = value.partition("_")
        try:
            x = float(initial)
        except ValueError:
            raise TrainError(f"{key}: expected a number or 'lin_X', got {shown(value)}") from None
        if kind != "lin":
            raise TrainError(f"{key}: only linear schedules ('lin_X') are supported, "
                             f"got {shown(value)}")
        return lambda progress, x=x: progress * x
    return value


def resolve_config(
    algo: str,
    env_id: str,
    *,
    on_top: str | None = None,
    timesteps: int | None = None,
    seed: int = 0,
    n_envs: int | None = None,
    config: str | os.PathLike | None = None,
    hyperparams: Mapping[str, Any] | None = None,
    scenario: Any = None,
    max_steps: int | None = None,
    scale: float = 1.0,
    eval_freq: int | None = None,
    eval_episodes: int = 5,
    env_kwargs: Mapping[str, Any] | None = None,
    warm_start: str = "none",
    warm_start_steps: int = 50_000,
    num_maps: int | None = None,
    start_seed: int | None = None,
    eval_maps: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """Check the inputs and return the JSON/YAML-native config :func:`train` runs and records.

    ``num_maps``/``start_seed``: the random-map ids' maps drawn among the seeds ``start_seed ..
    start_seed + num_maps - 1`` (:func:`random_maps`; recorded in ``env_kwargs``). The maps
    trained on are recorded as ``train_maps`` (:func:`agents.seed_ranges.training_maps`);
    ``eval_maps`` (suite name -> :func:`agents.seed_ranges.suite_maps`), the suites the model
    will be evaluated on, are recorded too, and a training range that holds one of their seeds
    is refused.

    ``warm_start="bc"`` behaviour-clones the fuzzy planner into the policy before RL
    (:mod:`agents.warm_start`, ``warm_start_steps`` demonstration steps); pure policies only.

    ``config`` defaults to ``configs/agents/ALGO.yml``; ``hyperparams``
    overrides entries of its section (rl-zoo3's ``--hyperparams``).
    ``timesteps``/``n_envs`` override the section's ``n_timesteps``/``n_envs``.
    ``eval_freq`` is in total env steps (default: a tenth of the budget).
    """
    algo_key, bare, mode = _check_names(algo, env_id, on_top)
    cfg_path = Path(config) if config is not None else CONFIG_DIR / f"{algo_key}.yml"
    section = load_hyperparams(cfg_path, bare)
    section.update(dict(hyperparams or {}))
    timesteps = _budget(timesteps, section)
    n_envs = int(n_envs if n_envs is not None else section.get("n_envs", 1))
    eval_freq = max(timesteps // 10, 1) if eval_freq is None else eval_freq
    _check_counts(scale, n_envs, eval_freq, eval_episodes, max_steps)
    _check_warm_start(warm_start, warm_start_steps, mode)
    kw = _env_kwargs(bare, section.pop("env_kwargs", None), env_kwargs, scenario, max_steps)
    kw.update(random_maps(bare, num_maps, start_seed, TrainError))
    train_maps = _train_maps(bare, kw, eval_maps)
    hp = _hyperparams(section)
    noise = {k: section[k] for k in ("noise_type", "noise_std") if k in section}
    return {
        "algo": algo_key,
        "env_id": bare,
        "on_top": mode,
        "on_top_scale": float(scale),
        "on_top_safety": mode == "residual",  # FuzzyActionWrapper's safety rules on the residual
        # their version (fuzzy_gym.safety): sb3: agents apply the one the model was trained with
        "on_top_safety_version": SAFETY_VERSION if mode == "residual" else None,
        "residual_zero_init": mode == "residual" and algo_key in ("sac", "td3"),
        "timesteps": timesteps,
        "seed": int(seed),
        "n_envs": n_envs,
        "normalize": _normalize(section.pop("normalize", False), algo_key),
        "env_kwargs": kw,
        "train_maps": train_maps,
        # the suites the model is evaluated on (none but the learning curve's: train_maps)
        "eval_maps": {k: dict(v) for k, v in (eval_maps or {}).items()},
        "hyperparams": hp,
        "action_noise": noise or None,
        "eval_freq": int(eval_freq),
        "eval_episodes": int(eval_episodes),
        "warm_start": warm_start,
        "warm_start_steps": int(warm_start_steps) if warm_start != "none" else 0,
        "config_file": str(cfg_path),
        # where a table of this run would mislead (agents.caveats)
        "warnings": _run_caveats(algo_key, mode, warm_start, timesteps, hp, train_maps),
    }


def _run_caveats(algo: str, mode: str, warm_start: str, timesteps: int,
                 hp: Mapping[str, Any], train_maps: Mapping[str, Any]) -> list[str]:
    """Where a table of the run would mislead (:mod:`agents.caveats`): a budget that does not
    pass ``learning_starts``, training maps that a bundled suite holds."""
    label = algo if mode == "none" and warm_start == "none" else (
        f"{algo}+{mode if mode != 'none' else warm_start}")
    return [*budget_caveats(algo, timesteps, hp, label), *overlap_caveats(train_maps)]


def _check_counts(scale: Any, n_envs: int, eval_freq: Any, eval_episodes: Any,
                  max_steps: Any) -> None:
    """:func:`resolve_config`'s checks of the residual's scale and of the counts, naming the
    argument (:class:`TrainError`)."""
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale >= 0):
        raise TrainError(f"scale: must be a finite number >= 0, got {shown(scale)}")
    for name, value, low in (("n_envs", n_envs, 1), ("eval_freq", eval_freq, 0),
                             ("eval_episodes", eval_episodes, 1), ("max_steps", max_steps, 1)):
        if value is not None and int(value) < low:
            limit = "must be positive" if low else "must be >= 0 (0: no evaluation)"
            raise TrainError(f"{name}: {limit}, got {shown(value)}")


def _train_maps(env_id: str, env_kwargs: Mapping[str, Any],
                eval_maps: Mapping[str, Mapping[str, Any]] | None) -> dict[str, Any]:
    """The maps a run of ``env_id`` with ``env_kwargs`` trains on
    (:func:`agents.seed_ranges.training_maps`), refused where they hold a seed of one of
    ``eval_maps`` (:class:`TrainError`)."""
    try:
        train_maps = training_maps(env_id, env_kwargs)
    except (TypeError, ValueError) as exc:
        raise TrainError(str(exc)) from None
    check_disjoint(train_maps, dict(eval_maps or {}), TrainError)
    return train_maps


def _hyperparams(section: Mapping[str, Any]) -> dict[str, Any]:
    """The algorithm's keyword arguments of a config section (``policy`` defaults to
    ``MlpPolicy``; a ``policy_kwargs`` string is parsed here, before any work, to refuse it
    early)."""
    hp = {k: v for k, v in section.items() if k not in _SPECIAL | {"n_timesteps", "n_envs"}}
    hp.setdefault("policy", "MlpPolicy")
    if isinstance(hp.get("policy_kwargs"), str):
        _eval_string(hp["policy_kwargs"], "policy_kwargs")
    return hp


def _check_names(algo: str, env_id: str, on_top: str | None) -> tuple[str, str, str]:
    """``(algo, bare env id, on-top mode)`` checked against the known ones."""
    algo_key = str(algo).lower()
    if algo_key not in ALGOS:
        raise TrainError(f"algo: unknown algorithm {algo!r} (valid: {', '.join(ALGOS)})")
    bare = _bare_id(str(env_id))
    if bare not in env_ids():
        raise TrainError(f"env_id: unknown env id {env_id!r} (valid: {', '.join(env_ids())})")
    mode = "none" if on_top in (None, "none") else str(on_top)
    if mode not in ON_TOP:
        raise TrainError(f"on_top: expected residual or observe, got {shown(on_top)}")
    return algo_key, bare, mode


def _budget(timesteps: Any, section: Mapping[str, Any]) -> int:
    """The env steps to train: ``timesteps``, else the config's ``n_timesteps``."""
    if timesteps is None:
        timesteps = section.get("n_timesteps")
        if timesteps is None:
            raise TrainError("timesteps: not given and the config has no n_timesteps")
    try:
        timesteps = int(float(timesteps))
    except (TypeError, ValueError):
        raise TrainError(f"timesteps: expected an integer, got {shown(timesteps)}") from None
    if timesteps < 1:
        raise TrainError(f"timesteps: must be positive, got {shown(timesteps)}")
    return timesteps


def _check_warm_start(warm_start: str, steps: Any, mode: str) -> None:
    if warm_start not in WARM_STARTS:
        raise TrainError(f"warm_start: expected one of {', '.join(WARM_STARTS)}, "
                         f"got {shown(warm_start)}")
    if warm_start != "none" and mode != "none":
        raise TrainError(f"warm_start: {warm_start} clones the planner into a pure policy; "
                         f"on top of the planner ({mode}) the untrained policy already starts "
                         "from the planner's action")
    if not is_integer(steps) or int(steps) < 1:
        raise TrainError(f"warm_start_steps: must be a positive integer, got {shown(steps)}")


def _env_kwargs(bare: str, from_config: Mapping[str, Any] | None,
                env_kwargs: Mapping[str, Any] | None, scenario: Any,
                max_steps: int | None) -> dict[str, Any]:
    """The env's keyword arguments: the config's ``env_kwargs``, the caller's, the scenario
    (loaded, checked and stored as a dict, with ``max_steps`` applied)."""
    kw = dict(from_config or {})
    kw.update(dict(env_kwargs or {}))
    if scenario is not None:
        kw["scenario"] = scenario
    if "scenario" not in kw and max_steps is None:
        return kw
    if "scenario" not in kw and bare == "FuzzyNav-Random-v0":
        raise TrainError("max_steps: use map_kwargs.max_steps with FuzzyNav-Random-v0")
    if "scenario" not in kw:
        kw["scenario"] = gym.spec(bare).kwargs.get("scenario", "default")
    s = load_scenario(kw["scenario"])  # ScenarioError -> one line from the CLI
    if max_steps is not None:
        s = dataclasses.replace(s, max_steps=int(max_steps))
    kw["scenario"] = s.to_dict()
    return kw


def random_maps(env_id: str, num_maps: Any, start_seed: Any,
                error: type[Exception] = ValueError) -> dict[str, int]:
    """The env keywords ``num_maps`` and ``start_seed`` (those given, checked as the env checks
    them) for ``env_id``, a random-map id; ``error`` naming the argument otherwise."""
    if num_maps is None and start_seed is None:
        return {}
    random_map = bool(gym.spec(_bare_id(env_id)).kwargs.get("random_map"))
    if not random_map:
        name = "num_maps" if num_maps is not None else "start_seed"
        random_ids = [i for i in env_ids() if gym.spec(i).kwargs.get("random_map")]
        raise error(f"{name}: only the random-map ids take it ({', '.join(random_ids)}), "
                    f"not {env_id}")
    try:
        n = env_arguments.num_maps(num_maps, random_map)
        first = env_arguments.start_seed(start_seed, n)
    except (TypeError, ValueError) as exc:
        raise error(str(exc)) from None
    return {"num_maps": n, "start_seed": first}


def _normalize(normalize: Any, algo: str) -> dict[str, Any] | None:
    """VecNormalize's keyword arguments from the config's ``normalize`` (rl-zoo3's forms)."""
    if isinstance(normalize, str):
        normalize = _eval_string(normalize, "normalize")
    if normalize is True:
        return {"norm_obs": True, "norm_reward": algo == "ppo"}
    if not normalize:
        return None
    if not isinstance(normalize, dict):
        raise TrainError(f"normalize: expected a bool, a dict or a dict string, "
                         f"got {shown(normalize)}")
    return normalize


# --- environments --------------------------------------------------------------------------


def make_env(env_id: str, env_kwargs: Mapping[str, Any], on_top: str = "none", scale: float = 1.0,
             safety: bool = True, safety_version: int = SAFETY_VERSION, metrics: bool = False):
    """One env: ``gym.make("fuzzy_gym:ID")``, the planner wrapper for ``on_top`` (with its
    ``safety`` rules of ``safety_version`` for residuals), ``Monitor``; with ``metrics``, each
    episode measured (:class:`agents.curves.EpisodeMetrics`) for the learning curves."""
    from stable_baselines3.common.monitor import Monitor  # SB3 and torch: loaded when needed

    env = gym.make(f"fuzzy_gym:{_bare_id(env_id)}", **dict(env_kwargs))
    if on_top != "none":
        env = FuzzyActionWrapper(env, mode=on_top, scale=scale, safety=safety,
                                 safety_version=safety_version)
    if metrics:
        env = EpisodeMetrics(env)
    return Monitor(env, info_keywords=("is_success",))


def build_vec_env(cfg: dict[str, Any], n_envs: int, seed: int, vec_env: str = "auto",
                  metrics: bool = False):
    """``n_envs`` envs of a resolved run config (``make_env`` each), in a ``SubprocVecEnv`` or a
    ``DummyVecEnv`` (``vec_env``: auto, subproc or dummy), or the native vector env's
    :class:`agents.vec_env.FuzzyNavVecEnv` in a ``VecMonitor`` (``native``: one process, the
    robots and the residual's planners stepped in one call each), seeded from ``seed``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv  # SB3: deferred

    check_vec_env(vec_env)
    if vec_env == "native":
        return _native_vec_env(cfg, n_envs, seed, metrics)

    fns = [
        partial(make_env, cfg["env_id"], cfg["env_kwargs"], cfg["on_top"], cfg["on_top_scale"],
                cfg.get("on_top_safety", True), cfg.get("on_top_safety_version") or 1, metrics)
        for _ in range(n_envs)
    ]
    use_subproc = vec_env == "subproc" or (vec_env == "auto" and n_envs > 1)
    venv = SubprocVecEnv(fns) if use_subproc else DummyVecEnv(fns)
    venv.seed(seed)
    return venv


#: the kinds of vectorised env :func:`build_vec_env` builds
VEC_ENVS = ("auto", "subproc", "dummy", "native")


def check_vec_env(vec_env: Any) -> str:
    """``vec_env`` if it is one of :data:`VEC_ENVS`, else a ``TrainError`` naming it."""
    if vec_env not in VEC_ENVS:
        raise TrainError(f"vec_env: expected one of {', '.join(VEC_ENVS)}, got {vec_env!r:.40}")
    return vec_env


def _native_vec_env(cfg: dict[str, Any], n_envs: int, seed: int, metrics: bool):
    """:func:`build_vec_env`'s ``native`` kind."""
    from stable_baselines3.common.vec_env import VecMonitor  # SB3: deferred

    from agents.vec_env import FuzzyNavVecEnv

    if metrics:
        raise TrainError("vec_env: native: the learning curves' episode metrics run on a "
                         "DummyVecEnv (the evaluation env is one)")
    version = cfg.get("on_top_safety_version") or 1
    try:
        venv = FuzzyNavVecEnv.make(cfg["env_id"], n_envs, cfg["env_kwargs"], cfg["on_top"],
                                   cfg["on_top_scale"], cfg.get("on_top_safety", True), version)
    except ValueError as exc:
        raise TrainError(f"vec_env: native: {exc}") from None
    venv = VecMonitor(venv, info_keywords=("is_success",))
    venv.seed(seed)
    return venv


def _layer(venv):
    """``venv`` in a pass-through ``VecEnvWrapper``: an evaluation env wrapped in as many layers
    as the native training env (``VecNormalize`` over ``VecMonitor``), as SB3's
    ``sync_envs_normalization`` walks both chains in step (its episodes stay counted by the
    ``Monitor`` inside)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper  # SB3: deferred

    class _PassThrough(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    return _PassThrough(venv)


def _progress_bar_available() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("fuzzy_gym", "stable_baselines3", "torch", "gymnasium", "numpy", "pymunk",
                 "shapely", "tensorboard", "rl_zoo3"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _write_config(path: Path, record: dict[str, Any]) -> None:
    native = json.loads(json.dumps(record, default=str))  # tuples -> lists, no numpy
    path.write_text(yaml.safe_dump(native, sort_keys=False), encoding="utf-8")


def zero_actor_mean(model: Any) -> None:
    """SAC/TD3 residual: zero the actor's last (mean) layer so the first residual is 0."""
    import torch  # deferred: torch loads in seconds

    with torch.no_grad():
        actor = model.policy.actor
        if hasattr(actor, "mu") and isinstance(actor.mu, torch.nn.Linear):  # SAC
            layer = actor.mu
        else:  # TD3: Sequential(..., Linear, Tanh)
            layer = [m for m in actor.mu.modules() if isinstance(m, torch.nn.Linear)][-1]
        layer.weight.zero_()
        layer.bias.zero_()
        if hasattr(model.policy, "actor_target"):
            model.policy.actor_target.load_state_dict(actor.state_dict())


# --- training ------------------------------------------------------------------------------


def train(
    algo: str,
    env_id: str,
    out: str | os.PathLike,
    *,
    progress_bar: bool | None = None,
    verbose: int = 0,
    vec_env: str = "auto",
    tensorboard: bool = True,
    args: Mapping[str, Any] | None = None,
    **config_kw: Any,
) -> dict[str, Any]:
    """Train ``algo`` on ``env_id`` and save everything under ``out`` (see the module docstring).

    ``config_kw`` are :func:`resolve_config`'s keyword arguments. ``vec_env``:
    ``auto`` (SubprocVecEnv when ``n_envs > 1``), ``dummy``, ``subproc`` or ``native`` (the
    native vector env, :class:`agents.vec_env.FuzzyNavVecEnv`).
    ``progress_bar=None`` shows SB3's bar when tqdm and rich are installed and
    stderr is a terminal. Returns ``{"model", "best_model", "config",
    "evaluations", "seconds", "env_steps", "steps_per_s", "warm_start"}`` (paths as strings;
    ``warm_start``: the BC figures, None without a warm start; ``warnings``: the
    :mod:`agents.caveats` of the run, also issued as :class:`agents.caveats.TableWarning`).
    """
    check_vec_env(vec_env)
    cfg = resolve_config(algo, env_id, **config_kw)
    warn(cfg["warnings"])
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise TrainError(f"out: {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)

    from stable_baselines3.common.vec_env import VecNormalize  # torch: loaded when training

    record = {**cfg, "args": dict(args or {}), "versions": package_versions()}
    venv = build_vec_env(cfg, cfg["n_envs"], cfg["seed"], vec_env)
    best_dir = out / "best"
    eval_env = None
    try:
        if cfg["normalize"]:
            venv = VecNormalize(venv, gamma=_gamma(cfg), **cfg["normalize"])
        model = make_model(cfg, venv, str(out / "tb") if tensorboard else None, verbose)
        if cfg["residual_zero_init"]:
            zero_actor_mean(model)
        if cfg["warm_start"] == "bc":
            record["warm_start_result"] = _clone_planner(model, cfg)
        callbacks = []
        if cfg["eval_freq"] > 0:
            eval_env = build_vec_env(cfg, 1, cfg["seed"] + 10_000, "dummy", metrics=True)
            if vec_env == "native":  # the wrappers' layers as the training env's (VecMonitor)
                eval_env = _layer(eval_env)
            if cfg["normalize"]:
                eval_env = VecNormalize(eval_env, training=False,
                                        norm_obs=cfg["normalize"].get("norm_obs", True),
                                        norm_reward=False, gamma=_gamma(cfg))
            callbacks.append(_eval_callback(cfg, eval_env, out, best_dir, record, verbose))
        if progress_bar is None:
            progress_bar = sys.stderr.isatty()
        progress_bar = bool(progress_bar) and _progress_bar_available()
        _write_config(out / _CONFIG_NAME, record)
        record["result"] = _learn_and_save(model, cfg, venv, out, callbacks, progress_bar)
        _write_config(out / _CONFIG_NAME, record)
    finally:
        venv.close()
        if eval_env is not None:
            eval_env.close()
    best = best_dir / "best_model.zip"
    evals = out / "evaluations.npz"
    curves = out / CURVES_NAME
    return {
        "model": str(out / "model.zip"),
        "best_model": str(best) if best.is_file() else None,
        "config": str(out / _CONFIG_NAME),
        "evaluations": str(evals) if evals.is_file() else None,
        "curves": str(curves) if curves.is_file() else None,
        "warnings": cfg["warnings"],
        **record["result"],
        "warm_start": record.get("warm_start_result"),
    }


def _learn_and_save(model: Any, cfg: Mapping[str, Any], venv: Any, out: Path,
                    callbacks: list[Any], progress_bar: bool) -> dict[str, Any]:
    """``model.learn`` for the config's budget, then ``model.zip`` (and ``vecnormalize.pkl``);
    the figures ``config.yml`` records as ``result``."""
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=cfg["timesteps"],
        callback=callbacks or None,
        progress_bar=progress_bar,
        tb_log_name=f"{cfg['algo']}_{cfg['on_top']}_s{cfg['seed']}",
    )
    seconds = time.perf_counter() - t0
    model.save(str(out / "model.zip"))
    if cfg["normalize"]:
        venv.save(str(out / "vecnormalize.pkl"))
    return {
        "seconds": seconds,
        "env_steps": int(model.num_timesteps),
        "steps_per_s": model.num_timesteps / seconds if seconds > 0 else None,
    }


def _gamma(cfg: Mapping[str, Any]) -> float:
    return float(cfg["hyperparams"].get("gamma", 0.99))


def make_model(cfg: Mapping[str, Any], venv: Any, tb_log: str | None = None,
               verbose: int = 0) -> Any:
    """The SB3 model of a resolved config on ``venv`` (rl-zoo3's conventions applied to the
    hyperparameters: schedules, ``policy_kwargs`` strings, ``train_freq`` lists, noise)."""
    import stable_baselines3 as sb3  # torch: loaded when training

    kwargs = dict(cfg["hyperparams"])
    policy = kwargs.pop("policy")
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key], key)
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = _eval_string(kwargs["policy_kwargs"], "policy_kwargs")
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    if cfg["action_noise"]:
        kwargs["action_noise"] = _action_noise(cfg["action_noise"], venv.action_space.shape[0])
    cls = getattr(sb3, ALGOS[cfg["algo"]])
    try:
        return cls(policy, venv, seed=cfg["seed"], verbose=verbose, device="cpu",
                   tensorboard_log=tb_log, **kwargs)
    except (TypeError, ValueError, KeyError) as exc:
        raise TrainError(f"hyperparameters for {cfg['algo']}: {exc}") from None


def _eval_callback(cfg: Mapping[str, Any], eval_env: Any, out: Path, best_dir: Path,
                   record: Mapping[str, Any], verbose: int) -> Any:
    """SB3's ``EvalCallback`` every ``eval_freq`` env steps; a new best model is saved in
    ``best_dir`` with its normalisation and config."""
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback  # SB3: deferred

    class _SaveBest(BaseCallback):
        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(best_dir / "vecnormalize.pkl"))
            _write_config(best_dir / _CONFIG_NAME, record)
            return True

    class _EvalFromStart(EvalCallback):
        """EvalCallback with a first evaluation before any learning (step 0: the untrained
        policy, or the warm start's clone, on the learning curve), and each evaluation's
        episodes measured (``info["episode_metrics"]``) into ``curves.json``."""

        def _init_callback(self) -> None:
            super()._init_callback()
            self._measured: list[dict[str, Any]] = []
            self._points: list[dict[str, Any]] = []

        def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]):
            super()._log_success_callback(locals_, globals_)
            if locals_["done"] and "episode_metrics" in locals_["info"]:
                self._measured.append(locals_["info"]["episode_metrics"])

        def _on_step(self) -> bool:
            evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            self._measured = []
            go_on = super()._on_step()
            if evaluating:
                self._points.append(curve_point(self.num_timesteps, self._measured))
                _write_curves(out / CURVES_NAME, self._points)
            return go_on

        def _on_training_start(self) -> None:
            if self.eval_freq > 0 and self.num_timesteps == 0:
                self._on_step()  # n_calls is 0: the evaluation branch runs

    best_dir.mkdir(exist_ok=True)
    return _EvalFromStart(
        eval_env,
        callback_on_new_best=_SaveBest(),
        n_eval_episodes=cfg["eval_episodes"],
        eval_freq=max(cfg["eval_freq"] // cfg["n_envs"], 1),
        log_path=str(out),
        best_model_save_path=str(best_dir),
        deterministic=True,
        verbose=verbose,
    )


def _write_curves(path: Path, points: list[dict[str, Any]]) -> None:
    """``curves.json``: per :data:`agents.curves.CURVE_METRICS` the values at every evaluation
    point so far (``timesteps``), and each point's episodes; written whole."""
    from agents.evaluate import jsonable  # the episode JSON's encoding

    data = {"timesteps": [p["timesteps"] for p in points],
            **{m: [p[m] for p in points] for m in CURVE_METRICS},
            "episodes": [p["episodes"] for p in points]}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(jsonable(data), indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _clone_planner(model: Any, cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The BC warm start (:mod:`agents.warm_start`): demonstrations on the training env's maps
    (a seed of their own), cloned into ``model``; returns the figures ``config.yml`` records."""
    env = make_env(cfg["env_id"], cfg["env_kwargs"])
    try:
        demos = collect_demonstrations(env, cfg["warm_start_steps"], seed=cfg["seed"] + 20_000)
    finally:
        env.close()
    fit = behaviour_clone(model, demos, seed=cfg["seed"])
    return {"method": "bc", "demo_steps": len(demos), "demo_episodes": demos.episodes,
            "demo_successes": demos.successes, "demo_seconds": demos.seconds, **fit}


def _action_noise(spec: Mapping[str, Any], n: int):
    from stable_baselines3.common.noise import (  # SB3: deferred
        NormalActionNoise,
        OrnsteinUhlenbeckActionNoise,
    )

    kind = str(spec.get("noise_type", "normal")).strip()
    std = float(spec.get("noise_std", 0.1))
    if kind == "normal":
        return NormalActionNoise(np.zeros(n), std * np.ones(n))
    if kind == "ornstein-uhlenbeck":
        return OrnsteinUhlenbeckActionNoise(np.zeros(n), std * np.ones(n))
    raise TrainError(f"noise_type: expected normal or ornstein-uhlenbeck, got {shown(kind)}")


# --- throughput ----------------------------------------------------------------------------


def throughput(
    on_top: str = "none",
    n_envs: int = 4,
    timesteps: int = 4096,
    env_id: str = "FuzzyNav-v0",
    seed: int = 0,
    vec_env: str = "subproc",
) -> dict[str, Any]:
    """Env steps/s of PPO training (rollouts and updates, no evaluation) with ``n_envs`` envs."""
    with tempfile.TemporaryDirectory(prefix="fuzzy_gym_tp_") as tmp:
        res = train(
            "ppo", env_id, tmp, on_top=on_top, n_envs=n_envs, timesteps=timesteps, seed=seed,
            eval_freq=0, progress_bar=False, tensorboard=False, vec_env=vec_env,
        )
    return {"on_top": on_top, "n_envs": n_envs, "env_steps": res["env_steps"],
            "seconds": res["seconds"], "steps_per_s": res["steps_per_s"]}
