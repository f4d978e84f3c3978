"""Scenario events: obstacles that appear during an episode (the paper's "added at any time")."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from shapely.geometry import Point, Polygon

import fuzzy_gym
from agents.cli import main
from agents.evaluate import run_episode
from agents.fuzzy_policy import FuzzyPolicy
from agents.suites import load_suite
from fuzzy_gym import ScenarioError, generate_scenario, load_scenario
from fuzzy_gym.scenario import connected, free_space

WALL = [[10, 4], [10.4, 4], [10.4, 16], [10, 16]]  # across the way from (2, 10) to (18, 10)


def _scenario(events, obstacles=()):
    return {"name": "ev", "arena": [0, 0, 20, 20], "robot": {"radius": 0.2, "start": [2, 10, 0]},
            "goal": [18, 10], "obstacles": [list(map(list, o)) for o in obstacles],
            "events": events}


def _drive(env, steps, action=(1.0, 0.0)):
    """Step a straight command; the steps (1-based) at which each event fired."""
    fired = {}
    for t in range(1, steps + 1):
        _, _, term, trunc, info = env.step(np.array(action, np.float32))
        for i in info["events"]:
            fired[i] = t
        if term or trunc:
            break
    return fired, info


def test_events_fire_at_their_step_and_their_distance():
    env = gym.make("FuzzyNav-v0", scenario=_scenario([
        {"add": WALL, "when_near": 3.0},
        {"add": [[2, 16], [6, 16], [6, 16.4], [2, 16.4]], "at_step": 5},
    ]))
    _, info = env.reset(seed=0)
    assert info["events"] == () and len(env.unwrapped.obstacles) == 0
    assert env.unwrapped.lidar_ranges[0] == 5.0  # nothing ahead within the lidar's 5 m
    fired = {}
    for t in range(1, 80):
        _, _, _, _, info = env.step(np.array([1.0, 0.0], np.float32))
        fired.update(dict.fromkeys(info["events"], t))
        if 0 in fired:
            break
    assert fired[1] == 5
    # the step the wall fired is the first with the centre within 3 m of it (x >= 7)
    x = env.unwrapped.robot_pose[0]
    assert 7.0 <= x < 7.0 + 0.1 + 1e-9
    assert ([o.tolist() for o in env.unwrapped.obstacles]
            == [[[2, 16], [6, 16], [6, 16.4], [2, 16.4]], WALL])
    # the lidar sees the wall in the observation of that step: the beam ahead reads 10 - x
    assert env.unwrapped.lidar_ranges[0] == pytest.approx(10.0 - x, abs=1e-6)


def test_reset_restores_the_initial_map_and_the_events_fire_again():
    env = gym.make("FuzzyNav-v0", scenario=_scenario([{"add": WALL, "when_near": 3.0}]))
    env.reset(seed=0)
    first, _ = _drive(env, 80)
    env.reset(seed=0)
    assert env.unwrapped.obstacles == [] and env.unwrapped.lidar_ranges[0] == 5.0
    again, _ = _drive(env, 80)
    assert again == first == {0: first[0]}


def test_events_survive_deepcopy_and_pickle():
    env = gym.make("FuzzyNav-v0", scenario=_scenario([{"add": WALL, "when_near": 3.0}]))
    env.reset(seed=0)
    _drive(env, 20)
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        fired, _ = _drive(clone, 60)
        assert list(fired) == [0] and len(clone.unwrapped.obstacles) == 1
    assert env.unwrapped.obstacles == []  # the clones' events did not touch the original


def test_an_event_on_the_robot_waits_until_it_is_clear():
    # a panel through the robot's start, due at step 1: it waits until the disc is clear of it
    panel = [[1.9, 9], [2.1, 9], [2.1, 11], [1.9, 11]]
    env = gym.make("FuzzyNav-v0", scenario=_scenario([{"add": panel, "at_step": 1}]))
    env.reset(seed=0)
    waited = 0
    for _ in range(40):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if info["events"]:
            break
        assert info["events_waiting"] == (0,) and not (term or trunc)
        waited += 1
    assert info["events"] == (0,) and "events_waiting" not in info and waited >= 5
    x = env.unwrapped.robot_pose[0]
    assert 2.3 <= x < 2.3 + 0.1 + 1e-9  # fired on the first step the disc was clear of the panel


def test_an_event_that_would_close_every_way_is_skipped_and_the_episode_goes_on():
    # a ring around the goal with its door open; the door's event fires at step 3: closing the
    # door would shut the robot out, so it is refused, never tried again, and the episode goes
    # on (truncated only at its time limit, Gymnasium's convention)
    ring = [[14, 6], [18.6, 6], [18.6, 14], [14, 14], [14, 10.6], [14.4, 10.6], [14.4, 13.6],
            [18.2, 13.6], [18.2, 6.4], [14.4, 6.4], [14.4, 9.4], [14, 9.4]]
    door = [[14, 9.42], [14.4, 9.42], [14.4, 10.58], [14, 10.58]]
    env = gym.make("FuzzyNav-v0", scenario={**_scenario([{"add": door, "at_step": 3}], [ring]),
                                            "goal": [16, 10], "max_steps": 40})
    env.reset(seed=0)
    infos, ends = [], []
    for _ in range(40):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        infos.append(info)
        ends.append((term, trunc))
        if term or trunc:
            break
    assert "events_refused" not in infos[1] and infos[2]["events_refused"] == (0,)
    assert infos[2]["event_refused"].startswith("events[0]: would close every way from the robot")
    assert all(i["events_refused"] == (0,) and i["events"] == () for i in infos[2:])
    assert ends[:-1] == [(False, False)] * (len(ends) - 1)
    # the robot drove on, 0.1 m a step at full speed: 40 steps from x = 2 (the ring is at 14)
    assert len(infos) == 40 and ends[-1] == (False, True) and env.unwrapped.step_count == 40
    assert len(env.unwrapped.obstacles) == 1  # the door was not applied
    assert env.unwrapped.robot_pose[0] > 2 + 3.0
    env.reset(seed=0)  # a reset gives the event its chance again
    assert env.unwrapped.obstacles[1:] == [] and "events_refused" not in env.step(
        np.array([1.0, 0.0], np.float32))[4]


@pytest.mark.parametrize(("events", "field", "words"), [
    ([{"add": WALL}], "events[0]", "needs a trigger"),
    ([{"add": WALL, "at_step": 3, "when_near": 1.0}], "events[0].when_near",
     "one trigger per event"),
    ([{"add": WALL, "at_step": 2}, {"add": WALL, "at_step": -1}], "events[1].at_step",
     "integer >= 0"),
    ([{"add": WALL, "at_step": 1.5}], "events[0].at_step", "integer >= 0"),
    ([{"add": WALL, "when_near": "x"}], "events[0].when_near", "expected a number"),
    ([{"add": [[0, 0], [1, 1], [0, 1], [1, 0]], "at_step": 1}], "events[0].add", "crosses itself"),
    ([{"at_step": 1}], "events[0].add", "required key is missing"),
    ([{"add": WALL, "at_step": 1, "colour": "red"}], "events[0].colour", "unknown key"),
    ([{"add": [[17, 9], [19, 9], [19, 11], [17, 11]], "at_step": 1}], "events[0].add",
     "covers the goal"),
    ({"add": WALL}, "events", "expected a list"),
])
def test_bad_events_are_refused_by_name(events, field, words):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_scenario(events))
    assert exc.value.field == field and words in exc.value.reason, str(exc.value)


def test_validate_names_the_event(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\narena: [0, 0, 20, 20]\nrobot: {radius: 0.2, start: [2, 10, 0]}\n"
                    "goal: [18, 10]\n"
                    "events:\n  - {add: [[9, 4], [9.4, 4], [9.4, 8], [9, 8]], when_near: 3.0}\n"
                    "  - {add: [[2, 12], [6, 12], [6, 12.4], [2, 12.4]], at_step: 150}\n"
                    "  - {add: [[2, 14], [6, 14], [6, 14.4], [2, 14.4]], at_step: -3}\n")
    assert main(["validate", str(path)]) == 2
    assert (capsys.readouterr().err
            == f"error: {path}: events[2].at_step: expected an integer >= 0, got -3\n")


def test_a_scenario_with_events_round_trips():
    s = load_scenario(_scenario([{"add": WALL, "when_near": 3.0}, {"add": WALL, "at_step": 7}]))
    assert (load_scenario(s.to_dict()) == s and s.events[1].at_step == 7
            and s.events[0].when_near == 3.0)


def test_generated_events_block_the_route_and_leave_the_goal_reachable():
    for seed in range(12):
        plain, s = generate_scenario(seed), generate_scenario(seed, n_events=(1, 3))
        # same map
        assert (plain.obstacles, plain.start, plain.goal) == (s.obstacles, s.start, s.goal)
        assert 1 <= len(s.events) <= 3
        walls = [e.add for e in s.events]
        assert connected(free_space(s.arena, [*s.obstacles, *walls], s.robot_radius), s.start[:2],
                         s.goal)
        for e in s.events:
            assert (e.when_near == 3.0
                    and Polygon(e.add).distance(Point(*s.start[:2])) > 3.0 + s.robot_radius)
    # the first wall lies across the straight-line-free route: the start's way is longer with it
    from agents.oracle import optimal_length

    s = generate_scenario(3, n_events=1)
    assert optimal_length(s.with_obstacles([s.events[0].add])) > optimal_length(s) + 0.1


def test_dynamic_env_id_draws_events_at_every_reset():
    env = gym.make("FuzzyNav-Dynamic-v0")
    counts = set()
    for seed in range(6):
        env.reset(seed=seed)
        counts.add(len(env.unwrapped.scenario.events))
    assert counts <= {1, 2, 3} and len(counts) > 1


@pytest.mark.parametrize("name", ["corridor_closes", "door_shuts", "trap_appears"])
def test_fuzzy_planner_reaches_the_goal_when_obstacles_appear(name):
    env = gym.make("FuzzyNav-v0", scenario=name)
    ep = run_episode(env, FuzzyPolicy(env), seed=0)
    assert ep["success"] and not ep["collision"]
    assert ep["obstacles_added"] == len(load_scenario(name).events)
    assert ep["replan_ms_max"] > 0
    assert fuzzy_gym.load_scenario(name).name in {s.name for s in load_suite("dynamic")}


def test_events_at_reset_that_close_every_way_are_refused_at_load():
    wall = [[10, 0.01], [10.4, 0.01], [10.4, 19.99], [10, 19.99]]  # 1 cm from the walls: closed
    with pytest.raises(ScenarioError,
                       match=r"^events\[0\].add: the events at step 0 close every way"):
        load_scenario(_scenario([{"add": wall, "at_step": 0}]))
    load_scenario(_scenario([{"add": wall, "at_step": 1}]))  # later: the robot's place decides then


def test_generated_events_that_cannot_fit_name_n_events():
    with pytest.raises(ValueError, match=r"^n_events: none of the maps drawn had room"):
        generate_scenario(0, n_obstacles=1, arena=(0, 0, 6, 6), n_events=1)


def test_info_lists_waiting_then_refused_events_after_the_fixed_keys():
    # a room whose one door (x = 5, y 9.2..10.8) shuts at step 3 (refused: it would close every
    # way from the robot) and a 0.6 m box over the robot from step 1 (waits while it is there)
    sc = {"name": "ev", "arena": [0, 0, 20, 20], "goal": [17.0, 6.0], "max_steps": 50,
          "robot": {"radius": 0.2, "start": [2.5, 10.0, 0.0]},
          "obstacles": [[[5, 0], [5.3, 0], [5.3, 9.2], [5, 9.2]],
                        [[5, 10.8], [5.3, 10.8], [5.3, 20], [5, 20]]],
          "events": [{"add": [[5, 9.22], [5.3, 9.22], [5.3, 10.78], [5, 10.78]], "at_step": 3},
                     {"add": [[2.3, 9.8], [2.9, 9.8], [2.9, 10.4], [2.3, 10.4]], "at_step": 1}]}
    env = gym.make("FuzzyNav-v0", scenario=sc)
    env.reset(seed=0)
    fixed = ["is_success", "collision", "cost", "distance_to_goal", "clearance", "rewards",
             "events"]
    infos = [env.step(np.zeros(2, np.float32))[4] for _ in range(4)]
    assert list(infos[0]) == list(infos[1]) == [*fixed, "events_waiting"]
    assert list(infos[2]) == list(infos[3]) == [*fixed, "events_waiting", "events_refused",
                                                "event_refused"]
    assert all(i["events_waiting"] == (1,) and i["events"] == () for i in infos)
    assert infos[2]["events_refused"] == (0,)
    assert infos[2]["event_refused"].startswith("events[0]: would close every way")
    assert len(env.unwrapped.obstacles) == 2
