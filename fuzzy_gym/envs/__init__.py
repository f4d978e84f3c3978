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

__all__ = ["FuzzyNavEnv", "FuzzyNavVectorEnv", "ENTRY_POINT", "VECTOR_ENTRY_POINT",
           "GOAL_EPISODE_STEPS", "TRAIN_SEED_START", "TRAIN_SEED_STOP", "register_envs",
           "env_ids", "scenario_env_id"]

#: every id's entry point: the env in a Gymnasium TimeLimit of its ``max_steps``
#: (``nav_env.make_env``), read from the scenario the env is made with
ENTRY_POINT = "fuzzy_gym.envs.nav_env:make_env"
#: every id's vector entry point (``gym.make_vec(ID, num_envs=N,
#: vectorization_mode="vector_entry_point")``): N sub-envs stepped in one call
VECTOR_ENTRY_POINT = "fuzzy_gym.envs.vector_env:make_vector_env"
#: the goal ids' time limit (their ``max_steps``): the fuzzy planner takes 313 steps on the
#: default map, the oracle 243; HER relabels only finished episodes, so the first one must end
#: before ``learning_starts`` (SAC + HerReplayBuffer with learning_starts >= 500 works)
GOAL_EPISODE_STEPS = 500
#: the first map seed the random ids draw by default (``FuzzyNav-Random-v0``,
#: ``FuzzyNav-Dynamic-v0``): their training maps are ``generate_scenario(s)`` for seeds ``s >=
#: TRAIN_SEED_START``, far from the seeds of the evaluation suites (``generated-100`` and
#: ``dynamic-100``: 0 .. 99)
TRAIN_SEED_START = 1_000_000
#: the end (exclusive) of the seeds a random id draws without ``num_maps``
TRAIN_SEED_STOP = 2**31


def scenario_env_id(name: str) -> str:
    """The env id of a bundled scenario: ``u_trap`` -> ``FuzzyNav-UTrap-v0``."""
    parts = [re.sub(r"[^0-9A-Za-z]", "", p) for p in re.split(r"[_\-\s]+", name)]
    camel = "".join(p[:1].upper() + p[1:].lower() for p in parts if p)
    if not camel:
        raise ValueError(f"name: cannot form an env id from scenario name {name!r}")
    return f"FuzzyNav-{camel}-v0"


_GOAL = {"obs_type": "goal", "reward_type": "sparse", "collision": "penalize",
         "random_start_goal": "both", "max_steps": GOAL_EPISODE_STEPS}


def _specs() -> dict[str, dict[str, Any]]:
    specs: dict[str, dict[str, Any]] = {
        "FuzzyNav-v0": {},
        "FuzzyNav-Random-v0": {"random_map": True},
        # a generated map with 1-3 events (walls across the route) at every reset
        "FuzzyNav-Dynamic-v0": {"random_map": True, "map_kwargs": {"n_events": (1, 3)}},
        # goal-conditioned for HER: a new start and goal at every reset, compute_reward
        # matches the sparse step reward; contact does not end an episode (a crash cannot cut
        # the -1 a step short); episodes of GOAL_EPISODE_STEPS (HER samples finished episodes)
        "FuzzyNavGoal-v0": dict(_GOAL),
        "FuzzyNavGoal-Random-v0": {**_GOAL, "random_map": True},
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

    The time limit is the scenario's (``max_steps``: the one the env is made with, or the
    ``max_steps`` argument), so the entry point (:data:`ENTRY_POINT`) applies the TimeLimit
    once it has read it: ``gym.make(ID, scenario=X).spec.max_episode_steps`` is X's limit.
    Each id's ``vector_entry_point`` (:data:`VECTOR_ENTRY_POINT`) is the native vector env.
    A ``max_episode_steps`` in the registry would make ``gym.make`` apply that number
    whatever the scenario, so it stays None there (``docs/env.md``, "Time limits").
    """
    for env_id, kwargs in _specs().items():
        if env_id in gymnasium.envs.registry:
            continue
        gymnasium.register(id=env_id, entry_point=ENTRY_POINT,
                           vector_entry_point=VECTOR_ENTRY_POINT, kwargs=kwargs)


def __getattr__(name: str):
    if name == "FuzzyNavEnv":
        # lazy: registering by entry-point string must not import nav_env (and pymunk)
        from fuzzy_gym.envs.nav_env import FuzzyNavEnv

        return FuzzyNavEnv
    if name == "FuzzyNavVectorEnv":
        from fuzzy_gym.envs.vector_env import FuzzyNavVectorEnv

        return FuzzyNavVectorEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
