"""``fuzzy-gym bench convergence`` end to end on a coarse grid, and its library ``run``."""

import json

import pytest

from agents.bench import convergence as bench_convergence
from agents.cli import main


def test_bench_convergence_writes_json(tmp_path, capsys):
    path = tmp_path / "conv.json"
    argv = ["bench", "convergence", "--scenario", "u_trap", "--generated", "1", "--obstacles", "4",
            "--spacing", "2.0", "--json", str(path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "u_trap" in out and "generated_4-s0" in out
    data = json.loads(path.read_text())
    assert data["spacing"] == 2.0
    assert [m["map"] for m in data["maps"]] == ["u_trap", "generated_4-s0"]
    u = data["maps"][0]
    # the U-trap's field leads out of the trap from every start of the 2 m grid
    assert u["starts"] > 50 and u["reached_fraction"] == 1.0
    assert u["stalled"] == 0 and u["collided"] == 0


def test_bench_convergence_json_to_stdout(capsys):
    # --json -: the figures after the progress lines, on stdout
    argv = ["bench", "convergence", "--scenario", "u_trap", "--spacing", "3", "--json", "-"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    lines, figures = out.split("\n{\n", 1)
    assert lines.splitlines()[-1].startswith("all")
    data = json.loads("{\n" + figures)
    assert data["benchmark"] == "convergence" and [m["map"] for m in data["maps"]] == ["u_trap"]


def test_bench_convergence_bad_input(capsys):
    for argv, option in ((["bench", "convergence", "--spacing", "0"], "--spacing"),
                         (["bench", "convergence", "--steps", "10"], "--steps"),
                         (["bench", "convergence", "--scenario", "no_such_map"], "--scenario"),
                         (["bench", "convergence", "--generated", "-1"], "--generated"),
                         # refused before it runs
                         (["bench", "planner", "--json", "/no/such/folder/p.json"], "--json")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and option in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("option", ["--threads", "--workers"])
def test_bench_convergence_in_parallel(capsys, option):
    # two kernel threads, or two worker processes, give the same maps as one, in the same order
    runs, lines = {}, []
    for n in (1, 2):
        runs[n] = bench_convergence.run(scenarios=["u_trap", "corridor"], spacing=3.0,
                                        log=lines.append, **{option[2:]: n})
    assert runs[2][option[2:]] == 2 and runs[1][option[2:]] == 1
    for one, two in zip(runs[1]["maps"], runs[2]["maps"], strict=True):
        assert two["map"] == one["map"] and two["starts"] == one["starts"] > 5
        assert two["reached_fraction"] == one["reached_fraction"] == 1.0
    assert any(line.startswith("u_trap") for line in lines) and lines[-1].startswith("all")
    assert capsys.readouterr().out == ""  # the library prints nothing itself
    for argv in (["bench", "convergence", option, "0"], ["bench", "env", option, "2"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert option in err and len(err.strip().splitlines()) == 1


def test_bench_convergence_takes_suites_and_map_scenarios(capsys):
    # a suite's scenarios after those named; an occupancy-grid route by its file
    argv = ["bench", "convergence", "--scenario", "u_trap", "--suite", "clutter", "--scenario",
            "fuzzy_gym/scenarios/maps/routes/warehouse_4.yaml", "--spacing", "4", "--json", "-"]
    assert main(argv) == 0
    data = json.loads("{\n" + capsys.readouterr().out.split("\n{\n", 1)[1])
    assert [m["map"] for m in data["maps"]] == ["u_trap", "warehouse_4", "clutter_a",
                                                "clutter_b"]
    assert all(m["starts"] > 5 for m in data["maps"])
    assert main(["bench", "convergence", "--suite", "no_such_suite"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --suite: unknown suite") and len(err.strip().splitlines()) == 1
    assert main(["bench", "convergence", "--hunt", "2", "--suite", "maps"]) == 2
    assert capsys.readouterr().err.startswith("error: --hunt: runs the hunted maps only")
