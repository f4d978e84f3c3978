"""``fuzzy-gym demo`` end to end: metrics printed, PNG written, user errors are one line and
exit 2."""

import pytest
from tiny_setup import SMALL_300

from agents.cli import main


def test_demo_writes_png_and_prints_metrics(tmp_path, small_file, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--scenario", str(small_file), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for label in ("success", "path length", "optimal length", "path ratio", "steps",
                  "min clearance"):
        assert label in printed
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.png", "small.yaml"]  # no temp left


def test_demo_other_agent(tmp_path, small_file, capsys):
    out = tmp_path / "apf.png"
    assert main(["demo", "--scenario", str(small_file), "--agent", "apf", "--out", str(out)]) == 0
    assert "agent           apf" in capsys.readouterr().out
    assert out.is_file()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--agent", "nope"], "unknown agent 'nope'"),
        (["--out", "{tmp}/missing/demo.png"], "--out: directory"),
        (["--out", "{tmp}"], "is a directory"),
        (["--out", "{tmp}/demo.txt"], "expected a .png"),
        (["--scenario", "{tmp}/none.yaml"], "no such file"),
        (["--max-steps", "0"], "--max-steps"),
    ],
)
def test_demo_user_errors(tmp_path, small_file, capsys, extra, message):
    argv = ["demo", "--scenario", str(small_file), "--out", str(tmp_path / "d.png")]
    argv += [a.replace("{tmp}", str(tmp_path)) for a in extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "d.png").exists()


def test_demo_refuses_a_robot_too_small_for_its_physics(tmp_path, capsys):
    # validate accepts a 0.1 mm robot; the env refuses it (too many physics substeps): one line
    import yaml

    path = tmp_path / "tiny.yaml"
    tiny = {**SMALL_300, "robot": {"radius": 1e-4, "start": [1.0, 4.0, 0.0]}}
    path.write_text(yaml.safe_dump(tiny))
    assert main(["demo", "--scenario", str(path), "--out", str(tmp_path / "d.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "substeps" in err and err.count("\n") == 1
    assert not (tmp_path / "d.png").exists()
