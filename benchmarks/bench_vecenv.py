"""``python benchmarks/bench_vecenv.py [options] [--json PATH]``: the same as ``fuzzy-gym bench
vecenv ...`` (the arguments go to the command line)."""
import sys

from agents.cli import main

if __name__ == "__main__":  # not in the workers a benchmark starts
    raise SystemExit(main(["bench", "vecenv", *sys.argv[1:]]))
