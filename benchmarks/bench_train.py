"""PPO training throughput, pure and residual: ``python benchmarks/bench_train.py [--steps N]
[--n-envs K] [--json PATH]``.

The same as ``fuzzy-gym bench train ...``: the arguments go to the command line.
"""
import sys

from agents.cli import main

raise SystemExit(main(["bench", "train", *sys.argv[1:]]))
