"""Which maps a run trains on and which maps its evaluation suites hold, by seed, kept apart.

A generated map is named by its seed: ``generate_scenario(s)`` is the map ``generated_s`` of a
suite (``dynamic_s`` with events). A random-map env (``FuzzyNav-Random-v0``) draws its maps
from a range of seeds: ``start_seed .. start_seed + num_maps - 1`` with ``num_maps``, else
unbounded from ``start_seed`` (by default :data:`fuzzy_gym.envs.TRAIN_SEED_START`, far above
every bundled suite's seeds). :func:`training_maps` and :func:`suite_maps` describe both
(JSON-native: what ``config.yml`` and ``results.json`` record as ``train_maps`` and
``eval_maps``) and :func:`check_disjoint` refuses a training range that holds a seed of an
evaluation suite, naming both ranges.

A training env on a fixed scenario trains on that scenario alone (``{"scenario": NAME}``);
:func:`agents.compare.compare` evaluates it on the other scenarios of its suite on purpose
(its table says which one it trained on), so a listed scenario is recorded, not refused.

A trained model evaluated later (``fuzzy-gym evaluate --agent sb3:PATH``) is checked against
the maps themselves (:func:`trained_on`): an evaluated map named by a seed of the model's
training range counts as one it trained on only where the training env's generator, with its
own parameters (``map_kwargs``), gives that very map (the same obstacles, arena and robot
radius: a suite of other ``n_obstacles`` at the same seeds holds other maps; a map with events
is the map of its seed without them), and a model trained on a fixed scenario is compared with
that scenario's geometry (or, where its file is not found, its name).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium as gym

from fuzzy_gym.envs import TRAIN_SEED_START
from fuzzy_gym.envs import arguments as env_arguments

__all__ = ["training_maps", "suite_maps", "check_disjoint", "overlap", "describe",
           "seed_ranges", "bundled_suite_maps", "overlap_caveats", "trained_on", "generated_seed"]

#: the names a suite gives its generated maps (:func:`agents.suites.generated_scenarios`)
_GENERATED = re.compile(r"(?:generated|dynamic)_([0-9]+)\Z")


def _bare_id(env_id: str) -> str:
    return env_id.split(":", 1)[1] if env_id.startswith("fuzzy_gym:") else env_id


def training_maps(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """The maps an env of ``env_id`` made with ``env_kwargs`` trains on: ``{"env_id", "seeds":
    {"start", "count"}}`` for a random-map id (``count`` None: unbounded from ``start``), else
    ``{"env_id", "scenario": NAME}`` (its fixed scenario's name, with ``seeds`` where that name
    is a generated map's)."""
    bare = _bare_id(str(env_id))
    kw = {**gym.spec(bare).kwargs, **dict(env_kwargs)}
    if kw.get("random_map"):
        n = env_arguments.num_maps(kw.get("num_maps"), True)
        start = kw.get("start_seed")
        if n is not None:
            start = env_arguments.start_seed(start, n)
        elif start is None:
            start = TRAIN_SEED_START
        return {"env_id": bare, "seeds": {"start": int(start), "count": n}}
    name = _scenario_name(kw.get("scenario"))
    out: dict[str, Any] = {"env_id": bare, "scenario": name}
    match = _GENERATED.match(name)
    if match:
        out["seeds"] = {"start": int(match.group(1)), "count": 1}
    return out


def _scenario_name(source: Any) -> str:
    from fuzzy_gym.scenario import load_scenario  # the scenario's own name, as suites name it

    return str(load_scenario(source if source is not None else "default").name)


def seed_ranges(seeds: Iterable[int]) -> list[list[int]]:
    """Seeds as sorted inclusive ``[first, last]`` runs: ``[0, 1, 2, 7]`` -> ``[[0, 2], [7, 7]]``.
    """
    out: list[list[int]] = []
    for s in sorted(set(int(x) for x in seeds)):
        if out and s == out[-1][1] + 1:
            out[-1][1] = s
        else:
            out.append([s, s])
    return out


def suite_maps(scenarios: Iterable[Any]) -> dict[str, Any]:
    """A suite's maps (its loaded scenarios): ``{"seeds": [[first, last], ...], "scenarios":
    [names of its listed, not generated, scenarios]}``."""
    seeds, named = [], []
    for s in scenarios:
        name = str(s.name if hasattr(s, "name") else s["name"])
        match = _GENERATED.match(name)
        if match:
            seeds.append(int(match.group(1)))
        else:
            named.append(name)
    return {"seeds": seed_ranges(seeds), "scenarios": named}


def overlap(train: Mapping[str, Any], suite: Mapping[str, Any]) -> list[int] | None:
    """The first and last seed both ``train`` (:func:`training_maps`) and ``suite``
    (:func:`suite_maps`) hold, ``None`` where they hold none in common."""
    seeds = train.get("seeds")
    if not seeds:
        return None
    lo = int(seeds["start"])
    hi = None if seeds["count"] is None else lo + int(seeds["count"]) - 1
    common = [[max(lo, a), b if hi is None else min(hi, b)] for a, b in suite.get("seeds", [])]
    common = [c for c in common if c[0] <= c[1]]
    return [common[0][0], common[-1][1]] if common else None


def describe(train: Mapping[str, Any]) -> str:
    """``seeds 0..9``, ``seeds from 1,000,000 up`` or ``scenario u_trap``."""
    seeds = train.get("seeds")
    if seeds is None:
        return f"scenario {train['scenario']}"
    if seeds["count"] is None:
        return f"seeds from {seeds['start']:,} up"
    return f"seeds {seeds['start']}..{seeds['start'] + seeds['count'] - 1}"


def check_disjoint(train: Mapping[str, Any], suites: Mapping[str, Mapping[str, Any]],
                   error: type[Exception] = ValueError) -> None:
    """Refuse (``error``, one line naming the argument to change) a training range that holds
    a seed of one of ``suites`` (name -> :func:`suite_maps`)."""
    for name, maps in suites.items():
        both = overlap(train, maps)
        if both is None:
            continue
        seeds = train["seeds"]
        field = ("start_seed" if seeds["count"] is not None or seeds["start"] != TRAIN_SEED_START
                 else "suite")
        ranges = ", ".join(f"{a}..{b}" for a, b in maps["seeds"])
        raise error(f"{field}: the training maps ({train['env_id']}, {describe(train)}) overlap "
                    f"the evaluation suite {name} (seeds {ranges}) in seeds {both[0]}..{both[1]}; "
                    f"train on seeds no evaluation suite holds (by default from "
                    f"{TRAIN_SEED_START:,} up)")


def bundled_suite_maps() -> dict[str, dict[str, Any]]:
    """The generated seeds of every bundled suite (its file's ``generated`` block read, no map
    drawn), as :func:`suite_maps` gives them."""
    from agents.suites import SUITE_DIR, available_suites  # the suites ship with the package
    from fuzzy_gym.files import read_yaml

    out = {}
    for name in available_suites():
        gen = (read_yaml(SUITE_DIR / f"{name}.yaml") or {}).get("generated")
        if isinstance(gen, dict) and "n" in gen:
            first = int(gen.get("seed", 0))
            out[name] = {"seeds": [[first, first + int(gen["n"]) - 1]], "scenarios": []}
    return out


def overlap_caveats(train: Mapping[str, Any]) -> list[dict[str, str]]:
    """A caveat (:mod:`agents.caveats`) per bundled suite whose maps the training range holds:
    a model trained there is not to be scored on that suite."""
    out = []
    for name, maps in bundled_suite_maps().items():
        both = overlap(train, maps)
        if both is not None:
            out.append({"kind": "train_maps",
                        "text": f"the training maps ({describe(train)}) hold seeds "
                                f"{both[0]}..{both[1]} of the suite {name}: scored on {name}, "
                                "the model would be tested on maps it trained on"})
    return out


def generated_seed(name: str) -> int | None:
    """The seed a generated map's name holds (``generated_7``, ``dynamic_7``: 7), else None."""
    match = _GENERATED.match(str(name))
    return int(match.group(1)) if match else None


def _same_map(a: Any, b: Any) -> bool:
    """Whether two scenarios have the same map: obstacles, arena and robot radius (start, goal,
    events and limits aside)."""
    return (tuple(a.arena) == tuple(b.arena) and a.robot_radius == b.robot_radius
            and a.obstacles == b.obstacles)


def trained_on(env_id: str, env_kwargs: Mapping[str, Any], scenarios: Iterable[Any],
               train: Mapping[str, Any] | None = None) -> tuple[list[str], list[str]]:
    """The names of ``scenarios`` whose map a model trained on an env of ``env_id`` with
    ``env_kwargs`` (its ``config.yml``'s) trained on (module doc), as ``(drawn, fixed)``:
    ``drawn`` those of its random-map range (``train``, the ``train_maps`` its config records,
    by default :func:`training_maps`; the same generated map of the same seed), ``fixed``
    those that are its fixed training scenario."""
    from fuzzy_gym.generate import generate_scenario
    from fuzzy_gym.scenario import load_scenario

    train = training_maps(env_id, env_kwargs) if train is None else train
    kw = {**gym.spec(_bare_id(str(env_id))).kwargs, **dict(env_kwargs)}
    scenarios = list(scenarios)
    if kw.get("random_map"):
        seeds = train["seeds"]
        lo = int(seeds["start"])
        hi = None if seeds["count"] is None else lo + int(seeds["count"]) - 1
        map_kwargs = dict(kw.get("map_kwargs") or {})
        drawn = []
        for s in scenarios:
            seed = generated_seed(s.name)
            if seed is None or seed < lo or (hi is not None and seed > hi):
                continue
            if _same_map(generate_scenario(seed, **map_kwargs), s):
                drawn.append(str(s.name))
        return drawn, []
    try:
        own = load_scenario(kw.get("scenario") if kw.get("scenario") is not None else "default")
    except (ValueError, OSError):
        own = None  # its file is not here: the name tells
    fixed = [str(s.name) for s in scenarios
             if (_same_map(own, s) if own is not None else s.name == train["scenario"])]
    return [], fixed
