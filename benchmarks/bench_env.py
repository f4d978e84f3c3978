"""Env throughput benchmark: ``python benchmarks/bench_env.py [--steps N] [--json PATH]``."""
import sys
from fuzzy_gym.bench.env import main
sys.exit(main())
