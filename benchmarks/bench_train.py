"""PPO training throughput, pure and residual: ``python benchmarks/bench_train.py [--steps N]``."""
from agents.bench.train import main

raise SystemExit(main())
