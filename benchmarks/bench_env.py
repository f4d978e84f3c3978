"""Env throughput: ``python benchmarks/bench_env.py [--steps N] [--warmup N] [--repeat N]
[--json PATH]``.

The same as ``fuzzy-gym bench env ...``: the arguments go to the command line.
"""
import sys

from agents.cli import main

raise SystemExit(main(["bench", "env", *sys.argv[1:]]))
