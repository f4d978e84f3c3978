"""Large-map benchmark: ``python benchmarks/bench_limits.py [--json PATH]``.

The same as ``fuzzy-gym bench limits ...``: the arguments go to the command line.
"""
import sys

from agents.cli import main

raise SystemExit(main(["bench", "limits", *sys.argv[1:]]))
