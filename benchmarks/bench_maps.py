"""Occupancy-grid benchmark: ``python benchmarks/bench_maps.py [--repeat N] [--json PATH]``.

The same as ``fuzzy-gym bench maps ...``: the arguments go to the command line.
"""
import sys

from agents.cli import main

if __name__ == "__main__":  # not in the workers a benchmark starts
    raise SystemExit(main(["bench", "maps", *sys.argv[1:]]))
