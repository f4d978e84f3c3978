"""Large-map benchmark: ``python benchmarks/bench_limits.py [--json PATH]``."""
from fuzzy_gym.bench.limits import main

raise SystemExit(main())
