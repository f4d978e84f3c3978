"""The fuzzy agent on occupancy-grid map scenarios: every route reached, without contact, on a
path at most 1.5 times the grid reference (8-connected Dijkstra on the grid inflated by the
robot radius, :mod:`agents.grid_reference`).

The maps: the bundled office floor and warehouse (the ``maps`` suite, six routes each, far
apart, through doors and aisles), and maps the planner has never been run on, drawn here from
a fixed seed, one difficulty each (:mod:`fuzzy_gym.map_drawing`): walls several degrees askew,
heavy speckle, unknown space inside the building, concave rock; three routes each.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.fuzzy_policy import FuzzyPolicy
from agents.grid_reference import map_reference_length
from agents.suites import load_suite
from fuzzy_gym import load_scenario, map_drawing

#: the longest path allowed, in grid references
MAX_RATIO = 1.5
#: the seed of the unseen maps (the bundled ones are drawn from others)
UNSEEN_SEED = 7
UNSEEN = ("askew", "speckled", "unknown", "rock")


def drive(scenario) -> tuple[bool, int, float]:
    """``(reached, steps with contact, metres driven)`` of the fuzzy agent on ``scenario``."""
    env = gym.make("FuzzyNav-v0", scenario=scenario)
    agent = FuzzyPolicy(env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    u = env.unwrapped
    positions = [np.array(u.robot_pose[:2], dtype=float)]
    contacts, done = 0, False
    while not done:
        action, _ = agent.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        positions.append(np.array(u.robot_pose[:2], dtype=float))
        contacts += bool(info.get("collision", False))
        done = terminated or truncated
    env.close()
    length = float(np.sum(np.linalg.norm(np.diff(np.asarray(positions), axis=0), axis=1)))
    return bool(info.get("is_success", False)), contacts, length


def check_route(scenario) -> None:
    reference = map_reference_length(scenario.map.load(), scenario.start, scenario.goal,
                                     scenario.robot_radius)
    assert reference is not None, f"{scenario.name}: no grid path from the start to the goal"
    assert reference >= math.dist(scenario.start[:2], scenario.goal)
    reached, contacts, length = drive(scenario)
    assert reached, f"{scenario.name}: goal not reached"
    assert contacts == 0, f"{scenario.name}: {contacts} steps with contact"
    assert length <= MAX_RATIO * reference, (
        f"{scenario.name}: path {length:.2f} m, {length / reference:.2f} x the grid reference "
        f"{reference:.2f} m")


@pytest.fixture(scope="module")
def unseen_maps(tmp_path_factory) -> dict[str, tuple[str, map_drawing.Drawing]]:
    folder = tmp_path_factory.mktemp("unseen_maps")
    out = {}
    for kind in UNSEEN:
        drawing = map_drawing.draw(kind, UNSEEN_SEED)
        out[kind] = (str(map_drawing.write_map(drawing.canvas, folder / f"{kind}.yaml")), drawing)
    return out


#: routes the planner is known to fail, and how
KNOWN_FAILURES: dict[tuple[str, int], str] = {}


def _routes():
    for kind in UNSEEN:
        for route in range(3):
            reason = KNOWN_FAILURES.get((kind, route))
            marks = [pytest.mark.xfail(reason=reason, strict=True)] if reason else []
            yield pytest.param(kind, route, marks=marks, id=f"{kind}-{route}")


@pytest.mark.parametrize(("kind", "route"), _routes())
def test_fuzzy_agent_drives_unseen_maps(unseen_maps, kind, route):
    path, drawing = unseen_maps[kind]
    a, b = drawing.pairs[route]
    scenario = load_scenario({
        "name": f"{kind}_{a}_{b}", "map": path, "goal": list(drawing.places[b]),
        "robot": {"radius": 0.2, "start": [*drawing.places[a], 0.0]}, "max_steps": 3000})
    check_route(scenario)


MAP_ROUTES = load_suite("maps")


@pytest.mark.slow
@pytest.mark.parametrize("scenario", MAP_ROUTES, ids=[s.name for s in MAP_ROUTES])
def test_fuzzy_agent_drives_the_bundled_maps(scenario):
    check_route(scenario)


def test_the_maps_suite_holds_six_routes_on_each_bundled_map():
    names = sorted({s.map.path for s in MAP_ROUTES})
    assert [n.rsplit("/", 1)[-1] for n in names] == ["office.yaml", "warehouse.yaml"]
    assert len(MAP_ROUTES) == 12
    # far apart: each route at least 12 m as the crow flies
    assert min(math.dist(s.start[:2], s.goal) for s in MAP_ROUTES) >= 12.0
