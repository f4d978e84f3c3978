"""Large-map benchmark: ``python benchmarks/bench_limits.py [--json PATH]``."""
from agents.bench.limits import main

raise SystemExit(main())
