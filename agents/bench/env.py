"""Env throughput: steps per second through ``gym.make`` (default wrappers), one process.

Random actions are drawn before timing; episodes that end are reset inside
the timed loop (resets count). Each case runs ``--repeat`` times; the median
is printed. Cases: the default scenario and generated
maps with 5, 10, 30, 50 obstacles (20 x 20 m arena) and 100 obstacles (40 x
40 m arena, so that they fit with passable gaps), and Gymnasium-Robotics'
``PointMaze_UMaze-v3`` when ``gymnasium_robotics`` is installed.

    python benchmarks/bench_env.py --steps 20000 --json bench_env.json
    fuzzy-gym bench env --steps 20000
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from agents.bench import timing, write_json

__all__ = ["main", "measure", "cases"]


def measure(
    make: Callable[[], gym.Env], steps: int, seed: int = 0, warmup: int = 500, repeat: int = 3
) -> dict[str, Any]:
    """Time ``steps`` random-action steps of ``make()``, ``repeat`` times (same actions, same env).

    Returns the median steps/s and us/step over the repeats (``runs`` holds
    each), and the resets of one run.
    """
    env = make()
    try:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        actions = [env.action_space.sample() for _ in range(steps + warmup)]
        for a in actions[:warmup]:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        runs = []
        for _ in range(repeat):
            env.reset(seed=seed)
            resets = 0
            step, reset = env.step, env.reset
            t0 = time.perf_counter()
            for a in actions[warmup:]:
                _, _, terminated, truncated, _ = step(a)
                if terminated or truncated:
                    reset()
                    resets += 1
            runs.append(time.perf_counter() - t0)
    finally:
        env.close()
    return timing(steps, runs, resets=resets)


def cases() -> list[tuple[str, Callable[[], gym.Env], dict[str, Any]]]:
    """``(name, factory, facts)`` for every case; the facts describe the map."""
    import fuzzy_gym  # noqa: F401  (registers the ids)
    from fuzzy_gym import generate_scenario, load_scenario

    out: list[tuple[str, Callable[[], gym.Env], dict[str, Any]]] = []
    default = load_scenario("default")
    out.append(("FuzzyNav-v0 default", lambda: gym.make("FuzzyNav-v0"), {"obstacles": len(default.obstacles)}))
    for n in (5, 10, 30, 50, 100):
        arena = (0.0, 0.0, 40.0, 40.0) if n == 100 else (0.0, 0.0, 20.0, 20.0)
        scenario = generate_scenario(0, n_obstacles=n, arena=arena)
        side = f"{arena[2] - arena[0]:g}x{arena[3] - arena[1]:g}"
        out.append(
            (
                f"generated {n} obstacles ({side} m)",
                lambda s=scenario: gym.make("FuzzyNav-v0", scenario=s),
                {"obstacles": n, "arena": side},
            )
        )
    return out


def _segments(make: Callable[[], gym.Env]) -> int | None:
    env = make()
    try:
        scene = getattr(env.unwrapped, "_scene", None)
        return None if scene is None else len(scene.segments)
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench env", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="timed steps per case")
    parser.add_argument("--warmup", type=int, default=500, help="untimed steps before each case")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per case (the median is printed)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON ('-' for stdout)")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps: must be positive, got {args.steps}")
    if args.repeat <= 0:
        parser.error(f"--repeat: must be positive, got {args.repeat}")
    if args.warmup < 0:
        parser.error(f"--warmup: must be >= 0, got {args.warmup}")

    results: list[dict[str, Any]] = []
    print(f"env steps/s, random actions, gym.make default wrappers, one process "
          f"({args.steps} steps per case, median of {args.repeat} runs)")
    print(f"python {platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}, "
          f"{platform.machine()} {platform.processor() or ''}".rstrip())
    print(f"{'case':40s} {'segments':>8s} {'steps/s':>10s} {'us/step':>9s} {'resets':>7s}")
    for name, make, facts in cases():
        r = measure(make, args.steps, warmup=args.warmup, repeat=args.repeat)
        r.update(name=name, segments=_segments(make), **facts)
        results.append(r)
        print(f"{name:40s} {r['segments']!s:>8s} {r['steps_per_s']:10.0f} {r['us_per_step']:9.1f} {r['resets']:7d}")
    try:
        import gymnasium_robotics  # noqa: F401
    except ImportError:
        print("PointMaze_UMaze-v3: gymnasium_robotics is not installed (pip install gymnasium-robotics)")
    else:
        gym.register_envs(gymnasium_robotics)
        r = measure(lambda: gym.make("PointMaze_UMaze-v3"), args.steps, warmup=args.warmup,
                    repeat=args.repeat)
        r.update(name="PointMaze_UMaze-v3")
        results.append(r)
        print(f"{'PointMaze_UMaze-v3':40s} {'-':>8s} {r['steps_per_s']:10.0f} {r['us_per_step']:9.1f} {r['resets']:7d}")
    if args.json:
        payload = {"benchmark": "env", "steps": args.steps, "python": platform.python_version(),
                   "results": results}
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    sys.exit(main())
