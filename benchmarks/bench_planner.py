"""Planner benchmark: ``python benchmarks/bench_planner.py [--max-obstacles N] [--json PATH]``."""
from agents.bench.planner import main

raise SystemExit(main())
