"""``fuzzy-gym bench convergence`` end to end on a coarse grid."""

import json

import pytest

from agents.bench import convergence as bench_convergence
from agents.cli import main


def test_bench_convergence_writes_json(tmp_path, capsys):
    path = tmp_path / "conv.json"
    argv = ["--scenario", "u_trap", "--generated", "1", "--obstacles", "4", "--spacing", "2.0",
            "--json", str(path)]
    assert bench_convergence.main(argv) == 0
    out = capsys.readouterr().out
    assert "u_trap" in out and "generated_4-s0" in out
    data = json.loads(path.read_text())
    assert data["spacing"] == 2.0 and [m["map"] for m in data["maps"]] == ["u_trap", "generated_4-s0"]
    u = data["maps"][0]
    # the U-trap's field leads out of the trap from every start of the 2 m grid
    assert u["starts"] > 50 and u["reached_fraction"] == 1.0 and u["stalled"] == 0 and u["collided"] == 0


def test_bench_convergence_bad_input(capsys):
    with pytest.raises(SystemExit) as exc:
        bench_convergence.main(["--spacing", "0"])
    assert exc.value.code == 2 and "--spacing" in capsys.readouterr().err
    assert main(["bench", "convergence", "--steps", "10"]) == 2
    err = capsys.readouterr().err
    assert "--steps" in err and len(err.strip().splitlines()) == 1
    assert main(["bench", "planner", "--json", "/no/such/folder/p.json"]) == 2  # refused before it runs
    err = capsys.readouterr().err
    assert "--json" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("option", ["--threads", "--workers"])
def test_bench_convergence_in_parallel(tmp_path, capsys, option):
    # two kernel threads, or two worker processes, give the same maps as one, in the same order
    runs = {}
    for n in (1, 2):
        path = tmp_path / f"{n}.json"
        argv = ["--scenario", "u_trap", "--scenario", "corridor", "--spacing", "3.0", option, str(n),
                "--json", str(path)]
        assert bench_convergence.main(argv) == 0
        runs[n] = json.loads(path.read_text())
    assert runs[2][option[2:]] == 2 and runs[1][option[2:]] == 1
    for one, two in zip(runs[1]["maps"], runs[2]["maps"], strict=True):
        assert two["map"] == one["map"] and two["starts"] == one["starts"] > 5
        assert two["reached_fraction"] == one["reached_fraction"] == 1.0
    capsys.readouterr()
    for argv in (["bench", "convergence", option, "0"], ["bench", "env", option, "2"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert option in err and len(err.strip().splitlines()) == 1
