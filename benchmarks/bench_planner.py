"""Planner benchmark: ``python benchmarks/bench_planner.py [--max-obstacles N] [--json PATH]``."""
from fuzzy_gym.bench.planner import main

raise SystemExit(main())
