"""PPO training throughput, pure and residual: ``python benchmarks/bench_train.py [--steps N]``."""
from fuzzy_gym.bench.train import main

raise SystemExit(main())
