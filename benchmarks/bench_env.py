"""Env throughput benchmark: ``python benchmarks/bench_env.py [--steps N] [--json PATH]``."""
from agents.bench.env import main

raise SystemExit(main())
