"""Scenario files: the contract's refusals name the field, and the CLI prints one line, exit 2."""

import numpy as np
import pytest
import yaml

import fuzzy_gym
from agents.cli import main
from fuzzy_gym.scenario import ScenarioError

BASE = {
    "name": "t",
    "arena": [0, 0, 20, 20],
    "robot": {"radius": 0.2, "start": [3.0, 10.0, 0.0]},
    "goal": [17.0, 10.0],
    "obstacles": [[[6, 6], [12, 6], [12, 14], [6, 14]]],
}


def _with(**changes):
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for key, value in changes.items():
        if "__" in key:
            outer, inner = key.split("__")
            data[outer][inner] = value
        elif value is None:
            data.pop(key)
        else:
            data[key] = value
    return data


@pytest.mark.parametrize(
    ("data", "field", "words"),
    [
        (_with(name=None), "name", "required"),
        (_with(arena=[0, 0, 20]), "arena", "list of 4"),
        (_with(arena=[5, 0, 5, 20]), "arena", "xmin < xmax"),
        (_with(robot__radius=-0.1), "robot.radius", "positive"),
        (_with(robot__radius="0.2"), "robot.radius", "number"),
        (_with(robot__radius=True), "robot.radius", "number"),
        (_with(robot__start=[3.0, 10.0]), "robot.start", "list of 3"),
        (_with(goal=[17.0, float("nan")]), "goal[1]", "not finite"),
        (_with(goal=[17, 10**400]), "goal[1]", "too large"),
        (_with(goal_tolerance=0), "goal_tolerance", "positive"),
        (_with(max_steps=2.5), "max_steps", "positive integer"),
        (_with(max_steps=0), "max_steps", "positive integer"),
        (_with(obstacles=[[[1, 1], [2, 2]]]), "obstacles[0]", "fewer than 3"),
        (_with(obstacles=[[[1, 1], [2, 2], [3, 3]]]), "obstacles[0]", "zero area"),
        # a bow-tie whose two lobes cancel has signed area 0, but it crosses itself
        (_with(obstacles=[[[8, 8], [12, 12], [12, 8], [8, 12]]]), "obstacles[0]", "crosses itself"),
        (_with(goal=[25.0, 10.0]), "goal", "outside the arena"),
        (_with(robot__start=[6.1, 10.0, 0.0]), "robot.start", ""),
        (_with(extra=1), "extra", "unknown key"),
        (_with(**{"zz": 1, "1": 2}), "1", "unknown key"),
        (_with(robot__wheel=1), "robot.wheel", "unknown key"),
        (_with(name="two\nlines"), "name", "one line"),
    ],
)
def test_refusals_name_the_field(data, field, words):
    with pytest.raises(ScenarioError) as info:
        fuzzy_gym.load_scenario(data)
    assert info.value.field == field
    assert words in info.value.reason


def test_keys_of_mixed_types_are_reported_not_crashed():
    data = _with()
    data[3] = 4
    data["zz"] = 1
    with pytest.raises(ScenarioError) as info:
        fuzzy_gym.load_scenario(data)
    assert info.value.field in ("3", "zz") and "unknown key" in info.value.reason


def test_numpy_numbers_are_numbers():
    data = _with(max_steps=np.int64(50))
    data["robot"]["radius"] = np.float32(0.25)
    data["robot"]["start"] = np.array([3.0, 10.0, 0.0])
    s = fuzzy_gym.load_scenario(data)
    assert s.max_steps == 50 and isinstance(s.max_steps, int)
    assert s.robot_radius == 0.25


def _cli(tmp_path, capsys, text: str, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    code = main(["validate", str(path)])
    out, err = capsys.readouterr()
    return code, out, err, str(path)


def test_validate_ok_and_yaml12_floats(tmp_path, capsys):
    """``1e3``-style floats (YAML 1.2, JSON) are numbers, not strings as in PyYAML's YAML 1.1."""
    text = (yaml.safe_dump(_with()).replace("radius: 0.2", "radius: 2e-1")
            .replace("- 17.0", "- 1.7E+1"))
    assert "2e-1" in text and "1.7E+1" in text
    code, out, err, _ = _cli(tmp_path, capsys, text)
    assert (code, out, err) == (0, "ok t\n", "")


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("name: [unclosed\n", "<yaml>"),
        ("- 1\n- 2\n", "<root>"),
        (yaml.safe_dump(_with()) + "name: again\n", "name"),  # a key given twice
        (yaml.safe_dump(_with()).replace("  radius: 0.2\n", "  radius: 0.2\n  radius: 0.3\n"),
         "robot.radius"),
        (yaml.safe_dump(_with(goal=[17, 10**400])), "goal[1]"),
        ("name: r\narena: &x [0, 0, 20, *x]\n", "arena[3]"),  # a recursive anchor
    ],
)
def test_validate_prints_one_error_line(tmp_path, capsys, text, field):
    code, out, err, path = _cli(tmp_path, capsys, text)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: {field}: ")


def test_validate_empty_path_names_it(capsys):
    assert main(["validate", ""]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: '': file: ") and err.count("\n") == 1


def test_yaml_merge_keys_still_load(tmp_path, capsys):
    """``<<:`` merges a mapping in (YAML 1.1, as PyYAML reads it): it is not a key given twice."""
    text = yaml.safe_dump(_with()).replace("  radius: 0.2", "  <<: {radius: 0.2}")
    assert "<<:" in text
    code, out, err, _ = _cli(tmp_path, capsys, text)
    assert (code, out, err) == (0, "ok t\n", "")


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"n_obstacles": 400}, "n_obstacles: only"),  # the arena is full: said, not silently fewer
    ({"n_obstacles": 2.5}, "n_obstacles"),
    ({"n_obstacles": True}, "n_obstacles"),
    ({"n_obstacles": "3"}, "n_obstacles"),
    ({"min_gap": -1.0}, "min_gap"),
    ({"max_steps": 0}, "max_steps"),
    ({"robot_radius": 0.0}, "robot_radius"),
    ({"name": 5}, "name"),
    ({"size_range": (2.0, 1.0)}, "size_range"),
])
def test_generate_scenario_refuses_by_name(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}"):
        fuzzy_gym.generate_scenario(0, **kwargs)


def test_generate_scenario_gives_what_it_is_asked():
    s = fuzzy_gym.generate_scenario(0, np.int64(12))
    assert len(s.obstacles) == 12 and s == fuzzy_gym.generate_scenario(0, 12)


HEAD = "name: x\narena: [0, 0, 20, 20]\nrobot: {radius: 0.2, start: [3, 3, 0]}\ngoal: [17, 17]\n"


@pytest.mark.parametrize(
    "body, words",
    [
        # RecursionError before; the nesting is bounded at read (MAX_DEPTH levels)
        ("obstacles: " + "[" * 700 + "]" * 700 + "\n", "nested more than 64 levels deep"),
        ("max_steps: " + "9" * 5000 + "\n", "max_steps: an integer of 4,000 digits or more"),
        ("obstacles: " + "[" * 60 + "]" * 60 + "\n",
         "obstacles[0][0]: expected a list of 2 numbers, got [[[[...]]]]"),
    ],
)
def test_validate_refuses_extreme_yaml_in_one_short_line(tmp_path, capsys, body, words):
    path = tmp_path / "extreme.yaml"
    path.write_text(HEAD + body)
    with pytest.raises(ScenarioError):
        fuzzy_gym.load_scenario(path)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and len(err) < 300


def test_goal_tolerance_that_reaches_the_start_is_refused():
    data = {"name": "near", "arena": [0, 0, 10, 10],
            "robot": {"radius": 0.2, "start": [5.0, 5.0, 0.0]},
            "goal": [5.25, 5.0], "goal_tolerance": 0.3}
    with pytest.raises(ScenarioError, match="goal_tolerance: 0.3 m reaches the start"):
        fuzzy_gym.load_scenario(data)
    fuzzy_gym.load_scenario({**data, "goal_tolerance": 0.2})  # 0.25 m away: fine


#: a 1 m square beyond the 20 m arena's right wall, and one across that wall
OUTSIDE = [[21, 9], [22, 9], [22, 10], [21, 10]]
ACROSS = [[19.5, 2], [20.5, 2], [20.5, 3], [19.5, 3]]
#: a square outside that touches the wall along an edge: no area inside either
TOUCHING = [[20, 4], [21, 4], [21, 5], [20, 5]]


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"obstacles": [BASE["obstacles"][0], ACROSS, OUTSIDE]}, "obstacles[2]"),
        ({"obstacles": [TOUCHING]}, "obstacles[0]"),
        ({"events": [{"add": ACROSS, "at_step": 5}, {"add": OUTSIDE, "when_near": 2.0}]},
         "events[1].add"),
    ],
)
def test_a_polygon_wholly_outside_the_arena_is_refused(tmp_path, capsys, changes, field):
    """An obstacle or event polygon with no area inside the arena is refused by name, from the
    library and as ``validate``'s one line (exit 2); one across a wall is a valid obstacle."""
    with pytest.raises(ScenarioError) as info:
        fuzzy_gym.load_scenario(_with(**changes))
    assert info.value.field == field
    assert info.value.reason.startswith("outside the arena [0.0, 0.0, 20.0, 20.0]")
    code, out, err, path = _cli(tmp_path, capsys, yaml.safe_dump(_with(**changes)))
    assert code == 2 and out == "" and err.startswith(f"error: {path}: {field}: outside the arena")
    assert len(err.splitlines()) == 1
    s = fuzzy_gym.load_scenario(_with(obstacles=[ACROSS], events=[{"add": ACROSS,
                                                                   "at_step": 5}]))
    assert len(s.obstacles) == 1 and len(s.events) == 1
