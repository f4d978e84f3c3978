"""Global convergence map: ``python benchmarks/bench_convergence.py [--spacing 0.5] [--json PATH]``."""
from agents.bench.convergence import main

raise SystemExit(main())
