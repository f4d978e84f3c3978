"""``benchmarks/bench_*.py``: thin scripts that hand their arguments to ``fuzzy-gym bench``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("what", ["env", "planner", "train", "convergence", "limits"])
def test_script_runs_the_command_line(what):
    script = ROOT / "benchmarks" / f"bench_{what}.py"
    proc = subprocess.run([sys.executable, str(script), "--no-such-option"], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == "error: unrecognized arguments: --no-such-option\n"
    proc = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0 and proc.stdout.startswith(f"usage: fuzzy-gym bench {what} ")
