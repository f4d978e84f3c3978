"""The env's own argument checks: an action, ``goal_distance``, ``map_kwargs``, ``num_maps``
and ``start_seed``, ``map_cache``, ``render_mode``, ``scenario``, ``max_steps``.

Each returns the value in the form the env keeps and raises an error whose message starts
with the argument's name; the generic ones (positive numbers, bools, choices) are in
:mod:`fuzzy_gym.checks`.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from fuzzy_gym.checks import is_integer, is_real
from fuzzy_gym.envs import TRAIN_SEED_START
from fuzzy_gym.generate import generate_scenario
from fuzzy_gym.mapcache import MapCache, env_maxsize
from fuzzy_gym.scenario import Scenario

__all__ = ["action", "goal_distance", "map_kwargs", "num_maps", "start_seed", "map_cache",
           "render_mode", "scenario_source", "generated_arena", "max_steps", "generated_max_steps"]

_FLOAT32, _FLOAT64 = np.dtype(np.float32), np.dtype(np.float64)  # an action's usual dtypes


def action(value: Any) -> tuple[float, float]:
    """The two entries of an action (speed, turn) as floats; anything but two finite real
    numbers is a ``ValueError`` naming ``action``."""
    if type(value) is np.ndarray and value.shape == (2,) and (
            value.dtype is _FLOAT32 or value.dtype is _FLOAT64):
        a0, a1 = value.tolist()  # the usual case: Python floats in one call
        if a0 - a0 == 0.0 == a1 - a1:  # both finite (inf - inf and NaN are NaN)
            return a0, a1
    elif type(value) is np.ndarray and value.shape == (2,) and value.dtype.kind == "f":
        a0, a1 = float(value[0]), float(value[1])
    else:
        try:
            a0, a1 = value
        except (TypeError, ValueError):
            raise ValueError(f"action: expected 2 numbers (speed, turn), "
                             f"got {value!r:.80}") from None
        for a in (a0, a1):
            if not is_real(a):
                raise ValueError(f"action: expected 2 numbers (speed, turn), got {value!r:.80}")
        a0, a1 = float(a0), float(a1)
    if not (math.isfinite(a0) and math.isfinite(a1)):  # NaN would poison the physics state
        raise ValueError(f"action: must be finite, got {[a0, a1]}")
    return a0, a1


def goal_distance(value: Any, random_start_goal: str) -> tuple[float, float] | None:
    """``goal_distance``: None, or ``(lo, hi)`` m with ``0 <= lo < hi`` finite, only where
    ``random_start_goal`` draws something (the distance between a drawn point and the other)."""
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise TypeError(f"goal_distance: expected (lo, hi) in metres or None, "
                        f"got {value!r:.80}") from None
    if not (is_real(lo) and is_real(hi)):
        raise TypeError(f"goal_distance: expected two numbers (lo, hi), got {value!r:.80}")
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"goal_distance: must be finite with 0 <= lo < hi, got {[lo, hi]}")
    if random_start_goal == "none":
        raise ValueError("goal_distance: only used with random_start_goal 'start', 'goal' or "
                         "'both'")
    return (lo, hi)


def map_kwargs(value: Any, random_map: bool) -> dict[str, Any]:
    """``map_kwargs`` as a dict: ``generate_scenario``'s arguments, only with ``random_map``."""
    if value is not None:
        if not isinstance(value, Mapping):
            raise TypeError(f"map_kwargs: must be a dict or None, got "
                            f"{type(value).__name__}")
        if not random_map:
            raise ValueError("map_kwargs: only used with random_map=True")
        try:
            inspect.signature(generate_scenario).bind(None, **value)
        except TypeError as exc:
            raise TypeError(f"map_kwargs: not arguments of generate_scenario ({exc})") from None
    return dict(value or {})


def num_maps(value: Any, random_map: bool) -> int | None:
    """``num_maps``: None (a new map at every reset) or an integer >= 1, only with
    ``random_map``."""
    if value is None:
        return None
    if not is_integer(value):
        raise TypeError(f"num_maps: must be an integer or None, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"num_maps: must be >= 1, got {value}")
    if not random_map:
        raise ValueError("num_maps: only used with random_map=True")
    return int(value)


def start_seed(value: Any, n_maps: int | None) -> int | None:
    """``start_seed``: the first of the ``num_maps`` seeds, an integer >= 0 (default
    :data:`~fuzzy_gym.envs.TRAIN_SEED_START`, training maps); None without ``num_maps``."""
    if value is None:
        return None if n_maps is None else TRAIN_SEED_START
    if not is_integer(value):
        raise TypeError(f"start_seed: must be an integer or None, got {type(value).__name__}")
    if value < 0:
        raise ValueError(f"start_seed: must be >= 0, got {value}")
    if n_maps is None:
        raise ValueError("start_seed: only used with num_maps (the maps start_seed .. "
                         "start_seed + num_maps - 1)")
    return int(value)


def map_cache(value: Any, n_maps: int | None = None) -> MapCache:
    """``map_cache``: a :class:`~fuzzy_gym.mapcache.MapCache`, or None for a new one with room
    for the ``n_maps`` maps (:func:`~fuzzy_gym.mapcache.env_maxsize`)."""
    if value is None:
        return MapCache(env_maxsize(n_maps))
    if not isinstance(value, MapCache):
        raise TypeError(f"map_cache: must be a MapCache or None, got {type(value).__name__}")
    return value


def render_mode(value: Any, modes: list[str]) -> str | None:
    """``render_mode``: one of ``modes`` or None."""
    if value is not None and value not in modes:
        raise ValueError(f"render_mode: must be one of {modes} or None, got {value!r}")
    return value


def scenario_source(value: Any) -> str | os.PathLike | Mapping | Scenario:
    """The ``scenario`` argument for ``load_scenario`` (None: ``"default"``)."""
    if value is None:
        return "default"
    if not isinstance(value, (str, os.PathLike, Mapping, Scenario)):
        raise TypeError(
            f"scenario: expected a path, a bundled name, a dict or a Scenario, "
            f"got {type(value).__name__}"
        )
    return value


def generated_arena(kwargs: Mapping[str, Any]) -> tuple[float, ...]:
    """The arena ``generate_scenario(**kwargs)`` draws its maps in."""
    arena = kwargs.get("arena", inspect.signature(generate_scenario).parameters["arena"].default)
    return tuple(float(a) for a in arena)


def generated_max_steps(kwargs: Mapping[str, Any]) -> int:
    """The ``max_steps`` of the maps ``generate_scenario(**kwargs)`` draws."""
    default = inspect.signature(generate_scenario).parameters["max_steps"].default
    return int(kwargs.get("max_steps", default))


def max_steps(value: Any) -> int | None:
    """``max_steps``: the time limit in steps, an integer >= 1, or None (the scenario's)."""
    if value is None:
        return None
    if not is_integer(value):
        raise TypeError(f"max_steps: must be an integer or None, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"max_steps: must be >= 1, got {value}")
    return int(value)
