"""Command-line misuse: one line ``error: ...`` on stderr and exit status 2, never a traceback."""

import pytest

from agents.cli import main


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["evaluate", "--scenario", "u_trap", "--agent", "fuzzy", "--episodes", "1",
          "--seed", "-1"], "--seed"),
        (["demo", "--seed", "-1"], "--seed"),
        (["plot", "trajectories", "--scenario", "u_trap", "--seed", "x"], "--seed"),
        (["bench", "env", "--steps", "10", "--json", "{tmp}"], "is a directory"),
        (["evaluate", "--scenario", "u_trap", "--agent", "fuzzy", "--episodes", "1",
          "--json", "{tmp}"], "is a directory"),
        (["compare", "--suite", "traps", "--timesteps", "10", "--out", "{file}"],
         "not a directory"),
        (["compare", "--suite", "traps", "--timesteps", "10", "--out", "{file}/sub"],
         "not a directory"),
        (["reproduce", "{file}"], "not a directory"),
        (["evaluate", "--scenario", "u_trap", "--agent", "sb3:{tmp}", "--episodes", "1"],
         "is a directory"),
    ],
)
def test_bad_arguments_one_line_exit_2(tmp_path, capsys, argv, words):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{file}", str(a_file)) for a in argv]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err
    # refused before writing anything
    assert sorted(q.name for q in tmp_path.iterdir()) == ["a_file"]


def test_validate_warns_of_a_map_the_planner_refuses(tmp_path, capsys):
    big = tmp_path / "big.yaml"
    big.write_text("name: big\narena: [0, 0, 1000, 1000]\n"
                   "robot: {radius: 0.2, start: [10, 10, 0]}\ngoal: [20, 20]\n")
    small = tmp_path / "small.yaml"
    small.write_text("name: small\narena: [0, 0, 100, 100]\n"
                     "robot: {radius: 0.2, start: [10, 10, 0]}\ngoal: [20, 20]\n")
    assert main(["validate", str(big), str(small)]) == 0  # valid for the env
    out, err = capsys.readouterr()
    assert out == "ok big\nok small\n"
    assert err.count("\n") == 1
    assert err.startswith(f"warning: {big}: arena: 1,000,000 m^2 is more than the fuzzy "
                          "planner's limit")


def test_library_errors_name_the_parameter_and_the_cli_names_the_option(tmp_path, capsys):
    from agents.cli import as_flag
    from agents.compare import CompareError, compare
    from agents.train import TrainError, resolve_config

    with pytest.raises(CompareError, match=r"^timesteps: must be positive"):
        compare("traps", tmp_path / "out", 0)
    with pytest.raises(TrainError, match=r"^env_id: unknown env id"):
        resolve_config("ppo", "NoSuchEnv-v0")
    from agents.cli.train import TRAIN_OPTIONS as CLI_OPTIONS

    assert (as_flag("n_envs: must be positive, got 0", CLI_OPTIONS)
            == "--n-envs: must be positive, got 0")
    assert as_flag("env_id: unknown env id 'x'", CLI_OPTIONS) == "--env: unknown env id 'x'"
    assert as_flag("traps.yaml: not valid YAML", CLI_OPTIONS) == "traps.yaml: not valid YAML"
    # a hyperparameter's key is no option of the command: left as it is
    assert (as_flag("learning_rate: only linear schedules", CLI_OPTIONS)
            == "learning_rate: only linear schedules")
    argv = ["compare", "--suite", "traps", "--timesteps", "0", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith("error: --timesteps: must be positive")


def test_help_shows_each_description_as_written(capsys):
    """A command's description is not %-formatted: compare's reads 95% CIs, not 95%% CIs."""
    with pytest.raises(SystemExit) as stop:
        main(["compare", "--help"])
    out = capsys.readouterr().out
    assert stop.value.code == 0 and "95% CIs" in " ".join(out.split()) and "%%" not in out
