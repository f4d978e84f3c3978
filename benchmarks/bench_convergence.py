"""Global convergence map: ``python benchmarks/bench_convergence.py [--spacing 0.5] [--json PATH]``."""
from fuzzy_gym.bench.convergence import main

raise SystemExit(main())
