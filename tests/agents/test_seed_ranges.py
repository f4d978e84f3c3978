"""Training maps and evaluation maps by seed (``agents.seed_ranges``): recorded, and kept apart."""

import pytest
import yaml

from agents.cli import main
from agents.seed_ranges import check_disjoint, overlap, suite_maps, training_maps
from agents.suites import available_suites, load_suite
from agents.train import TrainError, resolve_config
from fuzzy_gym.envs import TRAIN_SEED_START, env_ids


def test_no_map_of_any_bundled_suite_is_drawn_by_a_default_training_env():
    """Every suite's seeds enumerated against every random-map id's default training range."""
    import gymnasium as gym

    suites = {name: suite_maps(load_suite(name)) for name in available_suites()}
    assert suites["generated-100"]["seeds"] == [[0, 99]]
    assert suites["dynamic-100"]["seeds"] == [[0, 99]]
    assert suites["traps"] == {"seeds": [], "scenarios": ["u_trap", "nested_trap",
                                                          "start_in_pocket", "goal_in_pocket"]}
    highest = max(b for m in suites.values() for _, b in m["seeds"])
    random_ids = [i for i in env_ids() if gym.spec(i).kwargs.get("random_map")]
    assert "FuzzyNav-Random-v0" in random_ids
    for env_id in random_ids:
        train = training_maps(env_id, {})
        assert train["seeds"] == {"start": TRAIN_SEED_START, "count": None}
        assert TRAIN_SEED_START > highest
        for maps in suites.values():
            assert overlap(train, maps) is None
        check_disjoint(train, suites)  # no error


@pytest.mark.parametrize(("start", "count", "both"), [
    (0, 10, [0, 9]), (95, 10, [95, 99]), (99, 1, [99, 99]), (100, 10, None), (50, None, [50, 99]),
])
def test_overlap_of_a_training_range_and_generated_100(start, count, both):
    train = {"env_id": "FuzzyNav-Random-v0", "seeds": {"start": start, "count": count}}
    assert overlap(train, suite_maps(load_suite("generated-100"))) == both


def test_a_fixed_scenario_trains_on_its_name_and_on_the_seed_a_generated_name_holds():
    assert training_maps("FuzzyNav-UTrap-v0", {}) == {"env_id": "FuzzyNav-UTrap-v0",
                                                      "scenario": "u_trap"}
    gen = load_suite("generated-100")[7].to_dict()
    got = training_maps("FuzzyNav-v0", {"scenario": gen})
    assert got["scenario"] == "generated_7" and got["seeds"] == {"start": 7, "count": 1}
    with pytest.raises(ValueError, match=r"generated-100 .*in seeds 7\.\.7"):
        check_disjoint(got, {"generated-100": suite_maps(load_suite("generated-100"))})


def test_train_records_its_maps_and_refuses_evaluation_maps_it_trains_on():
    gen = {"generated-100": suite_maps(load_suite("generated-100"))}
    cfg = resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=100, eval_maps=gen)
    assert cfg["train_maps"] == {"env_id": "FuzzyNav-Random-v0",
                                 "seeds": {"start": TRAIN_SEED_START, "count": None}}
    assert cfg["eval_maps"] == gen
    cfg = resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=100, num_maps=10,
                         start_seed=100, eval_maps=gen)
    assert cfg["train_maps"]["seeds"] == {"start": 100, "count": 10}
    with pytest.raises(TrainError,
                       match=r"^start_seed: .*seeds 5\.\.9\) overlap .*0\.\.99\) in seeds 5\.\.9;"):
        resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=100, num_maps=5, start_seed=5,
                       eval_maps=gen)


@pytest.mark.parametrize("command", ["compare", "study"])
def test_compare_refuses_training_maps_of_its_suites_in_one_line(tmp_path, capsys, command):
    out = tmp_path / "o"
    if command == "compare":
        argv = ["compare", "--suite", "generated-100", "--timesteps", "100", "--out", str(out),
                "--num-maps", "10", "--start-seed", "0"]
        needle = ("--start-seed: the training maps (FuzzyNav-Random-v0, seeds 0..9) overlap the "
                  "evaluation suite generated-100 (seeds 0..99) in seeds 0..9")
    else:  # a suite of one's own holding seeds of the default training range
        suite = tmp_path / "high.yaml"
        suite.write_text(yaml.safe_dump({"generated": {"n": 3, "seed": TRAIN_SEED_START + 5}}))
        argv = ["study", "--suite", str(suite), "--also", "", "--out", str(out), "--seeds", "1"]
        needle = (f"--suite: the training maps (FuzzyNav-Random-v0, seeds from "
                  f"{TRAIN_SEED_START:,} up) overlap the evaluation suite {suite}")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and needle in err and err.count("\n") == 1, err
    assert not any(out.rglob("*.zip")) if out.exists() else True


def test_training_on_seeds_of_a_bundled_suite_is_said():
    cfg = resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=100, num_maps=10, start_seed=95)
    texts = [c["text"] for c in cfg["warnings"] if c["kind"] == "train_maps"]
    assert texts == [f"the training maps (seeds 95..104) hold seeds 95..99 of the suite {name}: "
                     f"scored on {name}, the model would be tested on maps it trained on"
                     for name in ("dynamic-100", "generated-100")]
    assert resolve_config("ppo", "FuzzyNav-Random-v0", timesteps=100)["warnings"] == []


def _model(tmp_path, env_id, env_kwargs, recorded=True):
    """An ``sb3:`` name whose ``config.yml`` says what it trained on, as ``fuzzy-gym train``
    writes it (``recorded=False``: without ``train_maps``); the check reads no more."""
    config = {"env_id": env_id, "env_kwargs": env_kwargs}
    if recorded:
        config["train_maps"] = training_maps(env_id, env_kwargs)
    (tmp_path / "config.yml").write_text(yaml.safe_dump(config))
    return f"sb3:{tmp_path / 'model.zip'}"


def test_evaluating_a_model_on_maps_it_trained_on_is_refused_by_the_maps_themselves(tmp_path):
    """Seeds 0..4 drawn by FuzzyNav-Random-v0: generated_3 and generated_4 of the default
    generator are those maps (refused, in one line, before any episode); the same seeds of a
    generator with other parameters are other maps (kept); so are the maps of a Dynamic range
    (its maps are those of the same seeds without events)."""
    from agents.evaluate import check_trained_maps, evaluate
    from agents.registry import AgentError
    from agents.suites import generated_scenarios

    name = _model(tmp_path, "FuzzyNav-Random-v0", {"num_maps": 5, "start_seed": 0})
    maps = generated_scenarios(3, 3)  # generated_3 .. generated_5
    with pytest.raises(AgentError, match=r"^sb3:.*model.zip: trained on 2 of the maps evaluated "
                                         r"\(generated_3, generated_4: the maps of "
                                         r"FuzzyNav-Random-v0, seeds 0\.\.4"):
        evaluate(maps, [name, "fuzzy"])
    check_trained_maps([name], generated_scenarios(3, 5))  # generated_5 ..: outside the range
    check_trained_maps([name], generated_scenarios(2, 3, n_obstacles=4))  # other maps, same seeds
    dynamic = _model(tmp_path, "FuzzyNav-Dynamic-v0", {"num_maps": 2, "start_seed": 0})
    with pytest.raises(AgentError, match=r"trained on 1 of the maps evaluated \(generated_1:"):
        check_trained_maps([dynamic], generated_scenarios(2, 1))
    default = _model(tmp_path, "FuzzyNav-Random-v0", {})  # from TRAIN_SEED_START up
    check_trained_maps([default], generated_scenarios(2, 0))


def test_a_model_evaluated_on_its_own_fixed_scenario_is_warned_not_refused(tmp_path, capsys):
    from agents.caveats import TableWarning
    from agents.evaluate import check_trained_maps

    name = _model(tmp_path, "FuzzyNav-UTrap-v0", {})
    with pytest.warns(TableWarning, match=r"trained on the scenario u_trap, evaluated on it"):
        check_trained_maps([name], load_suite("traps"))
    other = _model(tmp_path, "FuzzyNav-v0", {"scenario": "nested_trap"})
    with pytest.warns(TableWarning, match=r"\(nested_trap\)"):
        check_trained_maps([other], load_suite("traps"))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_trained_maps([name], load_suite("paper"))  # no u_trap there: nothing said


def test_a_random_map_model_that_records_no_training_maps_is_warned_on_generated_maps(tmp_path):
    """A config.yml without train_maps (the committed study's models: their env drew maps of
    any seed) says so on generated maps, and is not refused (its tables are reproduced so)."""
    from agents.caveats import TableWarning
    from agents.evaluate import check_trained_maps
    from agents.suites import generated_scenarios

    name = _model(tmp_path, "FuzzyNav-Random-v0", {"map_kwargs": {"n_obstacles": 10}},
                  recorded=False)
    with pytest.warns(TableWarning, match=r"records no train_maps .* 2 generated maps evaluated"):
        check_trained_maps([name], generated_scenarios(2, 0))
    # recorded: the range it records is the one checked, not today's default
    (tmp_path / "config.yml").write_text(yaml.safe_dump({
        "env_id": "FuzzyNav-Random-v0", "env_kwargs": {},
        "train_maps": {"env_id": "FuzzyNav-Random-v0", "seeds": {"start": 0, "count": None}}}))
    from agents.registry import AgentError

    with pytest.raises(AgentError, match=r"seeds from 0 up"):
        check_trained_maps([name], generated_scenarios(1, 40))
