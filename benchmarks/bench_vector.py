"""The native vector env's throughput: ``python benchmarks/bench_vector.py [--steps N]
[--num-envs N] [--num-maps N] [--repeat N] [--json PATH]``.

The same as ``fuzzy-gym bench vector ...``: the arguments go to the command line.
"""
import sys

from agents.cli import main

if __name__ == "__main__":  # not in the workers a benchmark starts
    raise SystemExit(main(["bench", "vector", *sys.argv[1:]]))
