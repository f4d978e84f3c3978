"""Training throughput: env steps/s of SB3 PPO training with 4 envs, pure and residual.

PPO (``configs/agents/ppo.yml``) on ``FuzzyNav-v0`` with ``SubprocVecEnv``
workers, rollouts and updates included, no evaluation; the residual case runs
the fuzzy planner in every env step (``FuzzyActionWrapper``).

    fuzzy-gym bench train --steps 8192
"""

from __future__ import annotations

import argparse
import os
import platform
from collections.abc import Sequence

from agents.bench import write_json

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench train", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8192, help="env steps per case")
    parser.add_argument("--n-envs", type=int, default=4, help="parallel envs (SubprocVecEnv)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON ('-' for stdout)")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps: must be positive, got {args.steps}")
    if args.n_envs <= 0:
        parser.error(f"--n-envs: must be positive, got {args.n_envs}")

    from agents.train import package_versions, throughput

    v = package_versions()
    print(f"PPO training throughput on FuzzyNav-v0, {args.n_envs} envs (SubprocVecEnv), "
          f"{args.steps} env steps per case")
    print(f"python {v['python']}, torch {v.get('torch')}, stable_baselines3 "
          f"{v.get('stable_baselines3')}, {os.cpu_count()} CPUs, {platform.machine()}")
    print(f"{'case':12s} {'env steps':>10s} {'seconds':>8s} {'steps/s':>8s}")
    results = []
    for mode in ("none", "residual"):
        r = throughput(on_top=mode, n_envs=args.n_envs, timesteps=args.steps)
        results.append(r)
        print(f"{('pure' if mode == 'none' else mode):12s} {r['env_steps']:10d} "
              f"{r['seconds']:8.1f} {r['steps_per_s']:8.0f}")
    if args.json:
        write_json(args.json, {"benchmark": "train", "results": results, "versions": v})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
