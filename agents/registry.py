"""Agents by name: ``make_agent("apf", env)``, ``make_agent("sb3:runs/ppo.zip", env)``.

Names: ``fuzzy`` (:class:`agents.fuzzy_policy.FuzzyPolicy`), ``apf``,
``oracle``, ``random`` and ``sb3:PATH.zip`` (a saved Stable-Baselines3 model;
a ``vecnormalize.pkl`` beside it normalises the observations as in training,
and a ``config.yml`` beside it written by ``fuzzy-gym train`` with ``on_top:
residual`` or ``observe`` puts the fuzzy planner under the model as
:class:`fuzzy_gym.wrappers.FuzzyActionWrapper` did in training, with the safety rules'
version it was trained with). A model laid out as ``fuzzy-gym train`` saves it (named
``model.zip``, or with a ``vecnormalize.pkl`` beside it) is refused without its
``config.yml``: whether it acts on top of the planner is written only there. Any other zip
(SB3's own ``EvalCallback`` writes ``best_model.zip`` and ``evaluations.npz``) runs as a
plain policy.
Every agent is a :class:`agents.base.ScriptedPolicy` with SB3's ``predict``.

For plain SB3 code, :func:`load_model` returns a model ``fuzzy-gym train`` saved together with
the env it was trained on, rebuilt from its ``config.yml`` (the env id and keywords, the planner
wrapper with its scale and safety rules' version, ``VecNormalize`` with the saved statistics);
:func:`check_env` refuses, in one line, an env the model was not trained for (another on-top
mode or scale, other safety rules or none, no ``VecNormalize`` for a model that normalised
its observations). A model whose ``config.yml`` says it normalised its observations is refused
without its ``vecnormalize.pkl``, here and as an ``sb3:`` agent.
"""

from __future__ import annotations

import importlib
import json
import pickle
import zipfile
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import ScriptedPolicy
from agents.fuzzy_policy import FuzzyPolicy
from fuzzy_gym.files import InputError, read_yaml
from fuzzy_gym.safety import check_safety_version

__all__ = ["AGENTS", "AgentError", "make_agent", "check_agent_name", "agent_reads_map", "SB3Agent",
           "load_sb3_model", "sb3_on_top", "sb3_on_top_safety", "sb3_safety_version",
           "sb3_training_env",
           "load_model", "check_env", "trained_env"]

#: name -> "module:Class" (imported lazily, so a missing optional agent only fails when asked for)
AGENTS: dict[str, str] = {
    "fuzzy": "agents.fuzzy_policy:FuzzyPolicy",
    "apf": "agents.apf:APFPolicy",
    "oracle": "agents.oracle:OraclePolicy",
    "random": "agents.random_policy:RandomPolicy",
}
_SB3_ALGOS = ("PPO", "SAC", "TD3", "A2C", "DQN", "DDPG")


class AgentError(ValueError):
    """An agent name that does not resolve or a model that does not load (one-line message)."""


def _valid_names() -> str:
    return ", ".join([*AGENTS, "sb3:PATH.zip"])


def _agent_class(name: str) -> type[ScriptedPolicy]:
    module_name, _, cls_name = AGENTS[name].partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise AgentError(f"agent {name!r}: cannot import {module_name} ({exc})") from None
    try:
        return getattr(module, cls_name)
    except AttributeError:
        raise AgentError(f"agent {name!r}: {module_name} has no {cls_name}") from None


def check_agent_name(name: str) -> None:
    """Raise :class:`AgentError` unless ``name`` resolves (imports the class, loads a model
    and its ``config.yml``)."""
    if name.startswith("sb3:"):
        load_sb3_model(name[4:])
        sb3_safety_version(name[4:])
        _check_statistics(name[4:])
    elif name in AGENTS:
        _agent_class(name)
    else:
        raise AgentError(f"unknown agent {name!r} (valid: {_valid_names()})")


def agent_reads_map(name: str) -> bool:
    """Whether agent ``name`` plans with the map (``uses_map``: fuzzy, apf, oracle, and SB3
    models on top of the planner), so that its ``knowledge`` ("full" or "seen") applies; False
    for ``random`` and plain SB3 models."""
    if isinstance(name, str) and name.startswith("sb3:"):  # a missing model is refused on load
        return Path(name[4:]).is_file() and sb3_on_top(name[4:])[0] != "none"
    return name in AGENTS and bool(getattr(_agent_class(name), "uses_map", False))


def make_agent(name: str, env: Any, **kw: Any) -> ScriptedPolicy:
    """The agent ``name`` driving ``env``; ``kw`` goes to its constructor (its parameters).

    Raises :class:`AgentError` (a ``ValueError``) naming the agent and the valid
    names for an unknown one, or saying why a model does not load.
    """
    if not isinstance(name, str):
        raise AgentError(f"agent name must be a string, got {name!r}")
    if name.startswith("sb3:"):
        return SB3Agent(env, name[4:], **kw)
    if name not in AGENTS:
        raise AgentError(f"unknown agent {name!r} (valid: {_valid_names()})")
    agent = _agent_class(name)(env, **kw)
    agent.name = name
    return agent


# --- Stable-Baselines3 models ------------------------------------------------------------


def _algo_order(path: Path) -> list[str]:
    """Algorithms to try, the one the zip's policy class suggests first."""
    hint: list[str] = []
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
        policy = json.dumps(data.get("policy_class", ""))
        for key, algos in (
            (".sac.", ["SAC"]),
            (".td3.", ["TD3", "DDPG"]),
            (".dqn.", ["DQN"]),
            ("common.policies", ["PPO", "A2C"]),
        ):
            if key in policy:
                hint = algos
                break
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        pass
    return hint + [a for a in _SB3_ALGOS if a not in hint]


@lru_cache(maxsize=8)
def load_sb3_model(path: str) -> tuple[Any, Any]:
    """``(model, vecnormalize_or_None)`` for a saved SB3 zip; :class:`AgentError` if it does not
    load."""
    p = Path(path)
    if p.is_dir():
        raise AgentError(f"sb3:{path}: is a directory "
                         "(expected a model .zip saved by Stable-Baselines3)")
    if not p.is_file():
        raise AgentError(f"sb3:{path}: no such file")
    if not zipfile.is_zipfile(p):
        raise AgentError(
            f"sb3:{path}: not a zip file (expected a model saved by Stable-Baselines3)"
        )
    try:
        import stable_baselines3 as sb3  # optional (the rl extra), and torch loads in seconds
    except ImportError:
        raise AgentError(
            f"sb3:{path}: stable-baselines3 is not installed (pip install fuzzy_gym[rl])"
        ) from None
    reasons = []
    model = None
    for algo in _algo_order(p):
        try:
            model = getattr(sb3, algo).load(str(p), device="cpu")
            break
        except Exception as exc:  # noqa: BLE001 - any failure means "not this algorithm"
            reasons.append(f"{algo}: {type(exc).__name__}")
    if model is None:
        first = reasons[0] if reasons else "no algorithm"
        raise AgentError(f"sb3:{path}: does not load as an SB3 model ({first})")
    norm = None
    vn_path = p.with_name("vecnormalize.pkl")
    if vn_path.is_file():
        try:
            with vn_path.open("rb") as fh:
                norm = pickle.load(fh)
            norm.training = False
        except Exception as exc:  # noqa: BLE001
            raise AgentError(
                f"sb3:{path}: {vn_path.name} does not load ({type(exc).__name__})"
            ) from None
    return model, norm


#: the name ``fuzzy-gym train`` gives its final model, and the file only it writes beside
#: its models (SB3's EvalCallback writes best_model.zip and evaluations.npz too)
_TRAINED_NAMES = ("model.zip",)
_TRAINED_FILES = ("vecnormalize.pkl",)


def _sb3_config(path: str) -> dict[str, Any]:
    """The ``config.yml`` beside a model (``{}`` for a model of one's own without one);
    :class:`AgentError` where it does not load, or where it is missing beside a model
    ``fuzzy-gym train`` saved (module doc)."""
    p = Path(path)
    cfg = p.with_name("config.yml")
    if not cfg.is_file():
        beside = [n for n in _TRAINED_FILES if p.with_name(n).is_file()]
        if p.name in _TRAINED_NAMES or beside:
            why = (f"{beside[0]} is beside it" if beside else f"it is named {p.name}")
            raise AgentError(
                f"sb3:{path}: {cfg} is missing ({why}, as beside a model fuzzy-gym train "
                "saved; its config.yml says whether the model acts on top of the planner and "
                "under which safety rules; for a plain SB3 model of your own, rename it or "
                "write a config.yml with on_top: none)")
        return {}
    try:
        data = read_yaml(cfg) or {}
    except InputError as exc:
        raise AgentError(f"sb3:{path}: {cfg.name} does not load ({exc})") from None
    if not isinstance(data, dict):
        raise AgentError(f"sb3:{path}: {cfg.name}: expected a mapping, got "
                         f"{type(data).__name__}")
    return data


def sb3_training_env(path: str) -> tuple[str, dict[str, Any], dict[str, Any] | None] | None:
    """The env id, keywords and training maps the model at ``path`` trained with (its
    ``config.yml``'s ``env_id``, ``env_kwargs`` and ``train_maps``, None where a config of an
    earlier version records none), None for a model of one's own without them."""
    data = _sb3_config(path)
    env_id, kwargs, train = data.get("env_id"), data.get("env_kwargs") or {}, data.get("train_maps")
    if env_id is None:
        return None
    if (not isinstance(env_id, str) or not isinstance(kwargs, dict)
            or not isinstance(train, (dict, type(None)))):
        raise AgentError(f"sb3:{path}: config.yml: env_id, env_kwargs, train_maps: expected a "
                         "string and mappings")
    return env_id, kwargs, train


def sb3_on_top(path: str) -> tuple[str, float]:
    """``(mode, scale)`` from the ``config.yml`` beside a model (``("none", 0.0)`` for a model
    of one's own without one)."""
    data = _sb3_config(path)
    if not data:
        return "none", 0.0
    mode = str(data.get("on_top", "none"))
    if mode not in ("none", "residual", "observe"):
        raise AgentError(f"sb3:{path}: config.yml: on_top: unknown mode {mode!r:.40}")
    return mode, float(data.get("on_top_scale", 0.5))


def sb3_on_top_safety(path: str) -> bool:
    """Whether the residual model beside ``config.yml`` was trained with the wrapper's safety
    (``on_top_safety``; False for models trained before it existed)."""
    return bool(_sb3_config(path).get("on_top_safety", False))


def sb3_safety_version(path: str) -> int | None:
    """The safety rules' version a residual model was trained with (``config.yml``'s
    ``on_top_safety_version``; version 1 where it says ``on_top_safety: true`` without one, as
    every model trained before the versions did), ``None`` for no safety rules (not a residual
    model, or ``on_top_safety: false``)."""
    data = _sb3_config(path)
    if sb3_on_top(path)[0] != "residual" or not data.get("on_top_safety", False):
        return None
    version = data.get("on_top_safety_version", 1)
    try:
        return check_safety_version(version, "on_top_safety_version")
    except ValueError as exc:
        raise AgentError(f"sb3:{path}: config.yml: {exc}") from None


class SB3Agent(ScriptedPolicy):
    """A saved SB3 model behind the :class:`ScriptedPolicy` interface.

    The model acts on the env's observations (normalised by the
    ``vecnormalize.pkl`` beside the zip, if any); recurrent state is kept
    between steps and cleared by :meth:`reset`. With ``on_top`` ``residual``
    (from the ``config.yml`` beside the zip) the action sent is
    ``clip(planner + scale * model_action, -1, 1)`` (under the wrapper's safety rules of the
    version the config records, :func:`sb3_safety_version`, when it says ``on_top_safety``);
    with ``observe`` the planner's action is appended to the observation: the same arithmetic
    as :class:`fuzzy_gym.wrappers.FuzzyActionWrapper`, so the harness can drive the bare env.
    On top of the planner, ``knowledge`` ("full" or "seen") is what the planner knows of the
    map, as for ``fuzzy`` (and the episode records say it); a plain model ignores it.
    """

    def __init__(self, env: Any, path: str, deterministic: bool = True,
                 knowledge: str = "full"):
        super().__init__(env, knowledge)
        self.path = str(path)
        self.name = f"sb3:{path}"
        self.model, self.norm = load_sb3_model(self.path)
        _check_statistics(self.path)
        self.deterministic = deterministic
        self.on_top, self.scale = sb3_on_top(self.path)
        self.safety_version = sb3_safety_version(self.path)
        self.safety = self.safety_version is not None
        self.fuzzy = None
        if self.on_top != "none":
            # the planner the model was trained on: its own commands unshielded (the
            # residual's rules of the recorded version decide what is sent)
            self.fuzzy = FuzzyPolicy(env, knowledge, shield=False)
            self.map = self.fuzzy.map  # one view of the map: known_obstacles, discoveries

        space = getattr(env, "observation_space", None)
        model_space = getattr(self.model, "observation_space", None)
        shape = getattr(space, "shape", None)
        if shape is not None and self.on_top == "observe":
            shape = (shape[0] + 2,)
        if (
            space is not None
            and model_space is not None
            and (shape != getattr(model_space, "shape", None))
        ):
            raise AgentError(
                f"sb3:{path}: model observation shape {model_space.shape} does not match the "
                f"env's {shape}"
            )
        self._state = None
        self._start = True

    @property
    def uses_map(self) -> bool:
        """Whether the model acts on top of the planner (which plans with the map)."""
        return self.fuzzy is not None

    def reset(self, seed: int | None = None) -> None:
        self._state = None
        self._start = True
        if self.fuzzy is not None:
            self.fuzzy.reset(seed)

    def act(self, observation: np.ndarray | None) -> np.ndarray:
        obs = np.asarray(observation)
        planner = None
        if self.fuzzy is not None:
            planner = np.asarray(self.fuzzy.planner_action(), dtype=np.float32)
            if self.on_top == "observe":
                obs = np.concatenate([obs, planner]).astype(np.float32)
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        action, self._state = self.model.predict(
            obs,
            state=self._state,
            episode_start=np.array([self._start]),
            deterministic=self.deterministic,
        )
        self._start = False
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if self.on_top == "residual":
            a = np.clip(planner + self.scale * a, -1.0, 1.0).astype(np.float32)
            return self.fuzzy.safe(planner, a, self.safety_version) if self.safety else a
        return np.clip(a, -1.0, 1.0).astype(np.float32)


# --- a model with its env, for plain SB3 code ----------------------------------------------


def _check_statistics(path: str) -> None:
    """Refuse a model whose ``config.yml`` says it normalised its observations when its
    ``vecnormalize.pkl`` is not beside it (it would run on raw observations)."""
    stats = Path(path).with_name("vecnormalize.pkl")
    if _sb3_config(path).get("normalize") and not stats.is_file():
        raise AgentError(f"sb3:{path}: vecnormalize.pkl is missing: its config.yml says the model "
                         "was trained on normalised observations (VecNormalize), whose "
                         "statistics are saved there")


def trained_env(path: str) -> dict[str, Any]:
    """What the model at ``path`` was trained on, from its ``config.yml`` (refused without
    one): ``env_id``, ``env_kwargs``, ``on_top``, ``scale``, ``safety`` and ``safety_version``
    (residuals; ``False``/``None`` otherwise), ``normalize`` (VecNormalize's keywords or None)."""
    if not Path(path).with_name("config.yml").is_file():
        raise AgentError(f"sb3:{path}: {Path(path).with_name('config.yml')} is missing: the env "
                         "a model was trained on (env id, planner wrapper, scale, safety rules, "
                         "normalisation) is written only there")
    data = _sb3_config(path)
    env_id = data.get("env_id")
    if not isinstance(env_id, str):
        raise AgentError(f"sb3:{path}: config.yml: env_id: expected an env id, got "
                         f"{env_id!r:.40}")
    mode, scale = sb3_on_top(path)
    version = sb3_safety_version(path)
    kwargs = data.get("env_kwargs") or {}
    if not isinstance(kwargs, dict):
        raise AgentError(f"sb3:{path}: config.yml: env_kwargs: expected a mapping")
    return {"env_id": env_id, "env_kwargs": kwargs, "on_top": mode, "scale": scale,
            "safety": version is not None, "safety_version": version,
            "normalize": data.get("normalize") or None}


def _planner_wrapper(env: Any) -> Any:
    """The :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` in ``env``'s wrappers, else None."""
    from fuzzy_gym.wrappers import FuzzyActionWrapper

    while env is not None:
        if isinstance(env, FuzzyActionWrapper):
            return env
        env = getattr(env, "env", None)
    return None


def check_env(path: str, env: Any, statistics: bool = True) -> None:
    """Refuse (:class:`AgentError`, one line) ``env`` (a Gymnasium env or an SB3 ``VecEnv``) for
    the model at ``path`` unless it is the env the model was trained on (:func:`trained_env`):
    the same planner wrapper mode, scale (residuals), safety rules and version, and (with
    ``statistics``) ``VecNormalize`` where the model normalised its observations."""
    want = trained_env(path)
    venv, normalised = env, False
    while hasattr(venv, "venv"):  # VecEnv wrappers: VecNormalize, VecMonitor, ...
        normalised = normalised or type(venv).__name__ == "VecNormalize"
        venv = venv.venv
    if statistics and want["normalize"] and not normalised:
        raise AgentError(f"sb3:{path}: the env has no VecNormalize: the model was trained on "
                         "normalised observations (agents.load_model(path) rebuilds its env "
                         "with the statistics of its vecnormalize.pkl)")
    inner = venv.envs[0] if hasattr(venv, "envs") else env
    wrapper = _planner_wrapper(inner)
    had = ("none", 0.0, False, None) if wrapper is None else (
        wrapper.mode, wrapper.scale, wrapper.safety and wrapper.mode == "residual",
        wrapper.safety_version if wrapper.safety and wrapper.mode == "residual" else None)
    expected = (want["on_top"], want["scale"] if want["on_top"] != "none" else 0.0,
                want["safety"], want["safety_version"])
    for name, got, need in zip(("on_top", "scale", "safety", "safety_version"), had, expected,
                               strict=True):
        if name == "scale" and want["on_top"] != "residual":
            continue
        if got != need:
            raise AgentError(f"sb3:{path}: the env's {name} is {got!r}, the model was trained "
                             f"with {need!r} (config.yml; agents.load_model(path) rebuilds its "
                             "env)")


def load_model(path: str, env: Any = None,
               env_kwargs: dict[str, Any] | None = None) -> tuple[Any, Any]:
    """``(model, env)``: the SB3 model ``fuzzy-gym train`` saved at ``path`` and the env it was
    trained on, rebuilt from its ``config.yml`` (refused without one): ``gym.make`` of its env
    id and keywords (``env_kwargs`` overrides some, e.g. another ``scenario``), the planner
    wrapper with its mode, scale and safety rules' version, in a ``DummyVecEnv`` with the
    saved ``VecNormalize`` statistics (not updated, rewards not normalised).

    With ``env`` (a Gymnasium env built by one's own code) that env is checked
    (:func:`check_env`) and used instead: in a ``DummyVecEnv`` with the statistics (an SB3
    ``VecEnv`` of one's own is checked for its ``VecNormalize`` too, and used as it is).
    Then::

        model, env = load_model("docs/study/approach/models/ppo-residual-s0/model.zip")
        obs = env.reset()
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, done, info = env.step(action)
    """
    want = trained_env(path)
    _check_statistics(path)
    model, _ = load_sb3_model(str(path))
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # SB3: deferred

    if env is None:
        from agents.train import make_env  # the env of training, exactly

        kwargs = {**want["env_kwargs"], **dict(env_kwargs or {})}
        env = make_env(want["env_id"], kwargs, want["on_top"], want["scale"], want["safety"],
                       want["safety_version"] or 1)
    else:
        check_env(path, env, statistics=hasattr(env, "num_envs"))  # a VecEnv: its own
    venv = env if hasattr(env, "num_envs") else DummyVecEnv([lambda: env])
    stats = Path(path).with_name("vecnormalize.pkl")
    if want["normalize"] and not hasattr(venv, "obs_rms"):
        venv = VecNormalize.load(str(stats), venv)
        venv.training, venv.norm_reward = False, False
    space = getattr(model, "observation_space", None)
    if space is not None and space.shape != venv.observation_space.shape:
        raise AgentError(f"sb3:{path}: model observation shape {space.shape} does not match the "
                         f"env's {venv.observation_space.shape}")
    return model, venv
