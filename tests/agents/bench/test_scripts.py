"""``benchmarks/bench_*.py``: thin scripts that hand their arguments to ``fuzzy-gym bench``."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("what", ["env", "planner", "train", "convergence", "limits", "soak",
                                  "safety", "targets", "maps", "vector"])
def test_script_runs_the_command_line(what, monkeypatch, capsys):
    script = ROOT / "benchmarks" / f"bench_{what}.py"
    # as a program of its own: the package found from the benchmarks folder, the exit status
    # and the one-line error of the command line
    proc = subprocess.run([sys.executable, str(script), "--no-such-option"], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == "error: unrecognized arguments: --no-such-option\n"
    # its arguments are the subcommand's: --help is `fuzzy-gym bench WHAT`'s
    monkeypatch.setattr(sys, "argv", [str(script), "--help"])
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(script), run_name="__main__")
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: fuzzy-gym bench {what} ")
