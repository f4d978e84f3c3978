"""Gymnasium environments of fuzzy_gym and their registration.

``import fuzzy_gym`` calls :func:`register_envs`; the ids are listed by
:func:`env_ids`. The env class is imported lazily (``fuzzy_gym.envs.FuzzyNavEnv``)
so that registering does not import pymunk.
"""

from __future__ import annotations

import re
from typing import Any

import gymnasium

from fuzzy_gym.scenario import bundled_scenario_path, bundled_scenarios

__all__ = ["FuzzyNavEnv", "ENTRY_POINT", "GOAL_EPISODE_STEPS", "register_envs", "env_ids",
           "scenario_env_id"]

ENTRY_POINT = "fuzzy_gym.envs.nav_env:FuzzyNavEnv"
#: the goal id's time limit (a TimeLimit wrapper): the fuzzy planner takes 313 steps on the
#: default map, the oracle 243; HER relabels only finished episodes, so the first one must end
#: before ``learning_starts`` (SAC + HerReplayBuffer with learning_starts >= 500 works)
GOAL_EPISODE_STEPS = 500
#: the first seed of the maps a training env draws by default: far above every evaluation
#: suite's seeds (0..99)
TRAIN_SEED_START = 1_000_000


def scenario_env_id(name: str) -> str:
    """The env id of a bundled scenario: ``u_trap`` -> ``FuzzyNav-UTrap-v0``."""
    parts = [re.sub(r"[^0-9A-Za-z]", "", p) for p in re.split(r"[_\-\s]+", name)]
    camel = "".join(p[:1].upper() + p[1:].lower() for p in parts if p)
    if not camel:
        raise ValueError(f"name: cannot form an env id from scenario name {name!r}")
    return f"FuzzyNav-{camel}-v0"


def _specs() -> dict[str, dict[str, Any]]:
    specs: dict[str, dict[str, Any]] = {
        "FuzzyNav-v0": {},
        "FuzzyNav-Random-v0": {"random_map": True},
        # a generated map with 1-3 events (walls across the route) at every reset
        "FuzzyNav-Dynamic-v0": {"random_map": True, "map_kwargs": {"n_events": (1, 3)}},
        # goal-conditioned for HER: compute_reward matches the sparse step reward; episodes of
        # GOAL_EPISODE_STEPS (HER samples from finished episodes only)
        "FuzzyNavGoal-v0": {"obs_type": "goal", "reward_type": "sparse"},
    }
    for name in bundled_scenarios():
        if name == "default":
            continue
        specs[scenario_env_id(name)] = {"scenario": str(bundled_scenario_path(name))}
    return specs


def env_ids() -> list[str]:
    """Every id :func:`register_envs` registers (one per bundled scenario included)."""
    return list(_specs())


def register_envs() -> None:
    """Register every fuzzy_gym id with Gymnasium; calling it again is a no-op.

    No ``max_episode_steps`` but for the goal id: the time limit belongs to the scenario
    (``max_steps``), and the env truncates by itself; ``FuzzyNavGoal-v0`` adds a TimeLimit of
    :data:`GOAL_EPISODE_STEPS` (episodes short enough for HER).
    """
    for env_id, kwargs in _specs().items():
        if env_id in gymnasium.envs.registry:
            continue
        limit = GOAL_EPISODE_STEPS if kwargs.get("obs_type") == "goal" else None
        gymnasium.register(id=env_id, entry_point=ENTRY_POINT, kwargs=kwargs,
                           max_episode_steps=limit)


def __getattr__(name: str):
    if name == "FuzzyNavEnv":
        # lazy: registering by entry-point string must not import nav_env (and pymunk)
        from fuzzy_gym.envs.nav_env import FuzzyNavEnv

        return FuzzyNavEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
