"""Planner timings: construction, ``add_obstacle``, ``velocity`` and the policy in the env loop.

Cases (all maps from :func:`fuzzy_gym.generate_scenario` with seed ``seed``):

- ``FuzzyPlanner.from_scenario`` on 10, 30 and 50 obstacles (20 x 20 m);
- ``planner.add_obstacle(square)`` against a rebuild with the square, 50 obstacles;
- new maps: ``generate_scenario`` (10 obstacles, as ``FuzzyNav-Random-v0`` draws them) and
  ``gym.make("FuzzyNav-Random-v0").reset(seed=s)`` for seeds not seen before, beside a
  random-action step of Gymnasium-Robotics' ``PointMaze_UMaze-v3`` where it is installed (the
  yardstick of the targets: the builds and the reset in PointMaze steps) and one of
  ``FuzzyNav-v0``;
- ``planner.velocity``: one point (median of ``calls`` calls) and 10,000
  points in one call, 30 obstacles, and their ratio (``one_point_ratio``: a one-point call,
  checks included, over the time per point of the 10,000-point call);
- cost per point at the density of 30 obstacles in 20 x 20 m, from 10 to
  ``max_obstacles`` obstacles (arena side ``20 * sqrt(N / 30)`` m), with the guide's floor
  and without it (``guide_floor=0``), beside the map's largest clearance (it sets how far
  the crisp edges a point may face lie, so how long the lists each point reads are). The
  query points are at a fixed density too (:data:`POINT_DENSITY`: 2,000 on the 10-obstacle
  map, 200,000 on the 1,000-obstacle one, in one call): the target is the per-point work as
  the map grows, and with a fixed number of points the points alone would thin out, each
  then reading tables no other point left in the processor's caches (a cost of the memory,
  which a caller meets only when it asks for a few points scattered over a building). That
  cost is reported beside it: 2,000 points over the whole map (``us_per_point_2000``);
- :class:`agents.fuzzy_policy.FuzzyPolicy` plus ``env.step`` on
  ``gym.make("FuzzyNav-v0")`` (resets inside the timed loop count), with the braking
  envelope (the default) and without it, a step of a random residual through
  :class:`fuzzy_gym.wrappers.FuzzyActionWrapper` (safety on) and a bare ``env.step`` (random
  actions), their runs interleaved; each as a ratio to the bare step (``step_ratio``).

Times are wall-clock medians over ``repeat`` runs unless said otherwise.
Query points are drawn uniformly in the free space (outside the obstacles
inflated by the robot radius).

    fuzzy-gym bench planner [--steps 3000] [--repeat 3] [--calls 2000] [--max-obstacles 1000]
                            [--seed 0] [--json bench_planner.json]
"""

from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import shapely
from shapely.geometry import Point, box

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.bench import BenchError, Log, check_int, timing
from agents.fuzzy_policy import FuzzyPolicy
from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.kernels import warm_up
from fuzzy_gym.safety import SAFETY_VERSION
from fuzzy_gym.wrappers import FuzzyActionWrapper

__all__ = ["run", "compile_times", "free_points", "free_square", "SWEEP"]

SWEEP = (10, 30, 100, 300, 1000)
DENSITY_N, DENSITY_SIDE = 30, 20.0
POINT_DENSITY = 2000 / (DENSITY_SIDE ** 2 * 10 / DENSITY_N)
"""Query points per m^2 of the fixed-density sweep: 2,000 on the 10-obstacle map (15 per m^2)."""


def _time(fn: Callable[[], Any], repeat: int) -> tuple[float, list[float]]:
    """Median seconds of ``repeat`` calls of ``fn`` (and each run)."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return float(statistics.median(runs)), runs


def _free_space(scenario):
    blocked = shapely.union_all([p.buffer(scenario.robot_radius)
                                 for p in scenario.obstacle_polygons()])
    r = scenario.robot_radius
    x0, y0, x1, y1 = scenario.arena
    return box(x0 + r, y0 + r, x1 - r, y1 - r).difference(blocked)


def free_points(scenario, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points drawn uniformly in the free space of ``scenario`` (``(n, 2)``)."""
    free = _free_space(scenario)
    shapely.prepare(free)
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = scenario.arena
    out: list[np.ndarray] = []
    have = 0
    while have < n:
        cand = rng.uniform((x0, y0), (x1, y1), size=(2 * n, 2))
        keep = cand[shapely.contains_xy(free, cand[:, 0], cand[:, 1])]
        out.append(keep)
        have += len(keep)
    return np.concatenate(out)[:n]


def free_square(scenario, side: float = 0.6, seed: int = 0) -> list[list[float]]:
    """A ``side`` x ``side`` square in free space, clear of the start and the goal."""
    free = _free_space(scenario).buffer(-(side / 2 + scenario.robot_radius))
    keep_clear = Point(scenario.start[:2]).buffer(1.5).union(Point(scenario.goal).buffer(1.5))
    free = free.difference(keep_clear)
    if free.is_empty:
        raise RuntimeError("no free place for the added square")
    shapely.prepare(free)
    for c in free_points(scenario, 2000, seed):
        if free.contains(Point(c)):
            sq = box(c[0] - side / 2, c[1] - side / 2, c[0] + side / 2, c[1] + side / 2)
            return [[float(x), float(y)] for x, y in sq.exterior.coords[:-1]]
    raise RuntimeError("no free place for the added square")


def _with_obstacle(scenario, verts: list[list[float]]):
    obstacles = (*scenario.obstacles, tuple(tuple(v) for v in verts))
    return dataclasses.replace(scenario, obstacles=obstacles)


class _Loop:
    """One env loop of the policy case: ``run(steps)`` times ``steps`` steps from a reset of
    seed ``seed`` (episodes that end are reset inside the timed loop) and returns
    ``(seconds, resets)``. ``kind``: ``"bare"`` (random actions drawn before timing),
    ``"policy"`` (``FuzzyPolicy.predict`` + ``env.step``, ``shield`` as given) or
    ``"residual"`` (a random residual through ``FuzzyActionWrapper``, safety on)."""

    def __init__(self, kind: str, seed: int, shield: bool = True):
        self.kind, self.seed = kind, seed
        env = gym.make("FuzzyNav-v0")
        self.policy = FuzzyPolicy(env, shield=shield) if kind == "policy" else None
        self.env = FuzzyActionWrapper(env) if kind == "residual" else env
        rng = np.random.default_rng(seed)
        self.actions = rng.uniform(-1.0, 1.0, (1024, 2)).astype(np.float32)

    def run(self, steps: int) -> tuple[float, int]:
        env, policy, actions = self.env, self.policy, self.actions
        obs, _ = env.reset(seed=self.seed)
        if policy is not None:
            policy.reset(seed=self.seed)
        resets = 0
        t0 = time.perf_counter()
        for i in range(steps):
            if policy is not None:
                action, _ = policy.predict(obs, deterministic=True)
            else:
                action = actions[i % len(actions)]
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                obs, _ = env.reset()
                if policy is not None:
                    policy.reset()
                resets += 1
        return time.perf_counter() - t0, resets

    def close(self) -> None:
        self.env.close()


def _env_loops(steps: int, warmup: int, seed: int, repeat: int) -> dict[str, dict[str, Any]]:
    """The loops of :class:`_Loop` (``bare``, ``policy``, ``unshielded``, ``residual``), their
    runs interleaved (each repeat runs every loop once), so their ratios are of one stretch of
    the machine's load: :func:`timing` of each."""
    loops = {"bare": _Loop("bare", seed), "policy": _Loop("policy", seed),
             "unshielded": _Loop("policy", seed, shield=False),
             "residual": _Loop("residual", seed)}
    try:
        for loop in loops.values():  # includes building the planner once
            loop.run(warmup)
        runs: dict[str, list[float]] = {name: [] for name in loops}
        resets: dict[str, int] = {}
        for _ in range(repeat):
            for name, loop in loops.items():
                seconds, resets[name] = loop.run(steps)
                runs[name].append(seconds)
    finally:
        for loop in loops.values():
            loop.close()
    return {name: timing(steps, runs[name], resets=resets[name]) for name in loops}


_FIRST_CALLS = """
import time
t0 = time.perf_counter()
import gymnasium as gym
import fuzzy_gym
from fuzzy_gym.fuzzy import field
assert not field.field_batch.signatures, "import fuzzy_gym compiled a kernel"
t1 = time.perf_counter()
planner = fuzzy_gym.FuzzyPlanner.from_scenario("default")
planner.velocity([3.0, 3.0])
env = gym.make("FuzzyNav-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
print(t1 - t0, time.perf_counter() - t1)
"""


def compile_times() -> dict[str, float]:
    """Seconds of ``import fuzzy_gym`` and of the first planner build, ``velocity`` call and env
    step in a fresh process: once with an empty numba cache (everything compiles) and once
    more in a second process that loads what the first one cached."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "cached"):
            t0 = time.perf_counter()
            res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], env=env,
                                 capture_output=True, text=True, check=True)
            imp, first = (float(x) for x in res.stdout.split())
            out[f"{label}_import_s"], out[f"{label}_first_calls_s"] = imp, first
            out[f"{label}_process_s"] = time.perf_counter() - t0
    return out


def run(*, steps: int = 3000, repeat: int = 3, calls: int = 2000,
        max_obstacles: int = SWEEP[-1], seed: int = 0, cold_compile: bool = True,
        log: Log = print) -> dict[str, Any]:
    """Every case of the module doc on maps of seed ``seed``: ``steps`` timed policy + env
    steps, medians of ``repeat`` runs, ``calls`` single-point ``velocity`` calls, the
    fixed-density sweep up to ``max_obstacles``; returns the figures (one key per case, the
    machine and its load average). ``cold_compile=False`` leaves out the first calls in fresh
    processes (:func:`compile_times`: a minute or more, every kernel compiled from nothing);
    ``compile`` is then ``None``."""
    steps = check_int("steps", steps)
    repeat = check_int("repeat", repeat)
    calls = check_int("calls", calls)
    max_obstacles = check_int("max_obstacles", max_obstacles, least=0)
    seed = check_int("seed", seed, least=0)
    out: dict[str, Any] = {"benchmark": "planner", "python": platform.python_version(),
                           "numpy": np.__version__, "machine": platform.machine(), "seed": seed}
    t_start = time.perf_counter()
    log(f"planner timings (wall clock, one process; medians of {repeat} runs unless said "
        "otherwise)")
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    out["cpus"] = os.cpu_count()
    out["load_average_at_start"] = load
    log(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs"
        + ("" if load is None else f", load average {load[0]:.2f} at start"))
    log("")
    if not isinstance(cold_compile, bool):
        raise BenchError(f"cold_compile: must be a bool, got {cold_compile!r}")
    out["compile"] = _compile_case(log) if cold_compile else None
    warm_up()  # every timing below leaves compilation out
    maps = {n: generate_scenario(seed, n_obstacles=n) for n in (10, 30, 50)}
    out["construction"] = _construction_case(maps, repeat, log)
    out["add_obstacle"] = _add_obstacle_case(maps[50], seed, repeat, log)
    out["new_maps"] = _new_maps_case(out["construction"], out["add_obstacle"], seed, repeat, log)
    out.update(_velocity_case(maps[30], seed, calls, repeat, log))
    out["fixed_density"] = _fixed_density_case(seed, max_obstacles, repeat, log)
    out.update(_policy_env_case(steps, seed, repeat, log))
    out["total_s"] = time.perf_counter() - t_start
    end_load = os.getloadavg() if hasattr(os, "getloadavg") else None
    out["load_average_at_end"] = end_load
    log(f"total {out['total_s']:.0f} s"
        + ("" if end_load is None else f", load average {end_load[0]:.2f} at end"))
    return out


def _compile_case(log: Log) -> dict[str, float]:
    ct = compile_times()
    log("first calls in a fresh process (planner build + velocity + env step), import excluded:")
    log(f"{'  empty numba cache (compiles)':40s} {ct['cold_first_calls_s']:10.2f} s")
    log(f"{'  second process (loads the cache)':40s} {ct['cached_first_calls_s']:10.2f} s")
    log(f"{'  import fuzzy_gym (compiles nothing)':40s} {ct['cached_import_s']:10.2f} s")
    log("")
    return ct


def _construction_case(maps: dict[int, Any], repeat: int, log: Log) -> list[dict[str, Any]]:
    """``FuzzyPlanner.from_scenario`` on each map of ``maps`` (obstacles -> scenario)."""
    log(f"{'FuzzyPlanner.from_scenario (20x20 m)':40s} {'ms':>10s} {'surfaces':>9s} "
        f"{'branches':>9s}")
    rows = []
    for n, sc in maps.items():
        built: dict[str, Any] = {}
        med, runs = _time(lambda sc=sc, built=built: built.update(p=FuzzyPlanner.from_scenario(sc)),
                          repeat)
        p = built["p"]
        row = {"obstacles": n, "ms": 1e3 * med, "runs_ms": [1e3 * r for r in runs],
               "surfaces": len(p.surfaces), "branches": len(p.crisp.branch_geoms)}
        rows.append(row)
        log(f"{f'{n} obstacles':40s} {row['ms']:10.1f} {row['surfaces']:9d} {row['branches']:9d}")
    log("")
    return rows


def _add_obstacle_case(sc50, seed: int, repeat: int, log: Log) -> dict[str, Any]:
    """``planner.add_obstacle`` of a 0.6 m square against a rebuild with it, 50 obstacles."""
    square = free_square(sc50, seed=seed)
    add_runs, rebuild_runs = [], []
    for _ in range(repeat):
        p = FuzzyPlanner.from_scenario(sc50)
        t0 = time.perf_counter()
        p.add_obstacle(square)
        add_runs.append(time.perf_counter() - t0)
        sc51 = _with_obstacle(sc50, square)
        t0 = time.perf_counter()
        FuzzyPlanner.from_scenario(sc51)
        rebuild_runs.append(time.perf_counter() - t0)
    add_ms = 1e3 * statistics.median(add_runs)
    rebuild_ms = 1e3 * statistics.median(rebuild_runs)
    log(f"{'add_obstacle(0.6 m square), 50 obstacles':40s} {'ms':>10s}")
    log(f"{'  planner.add_obstacle':40s} {add_ms:10.1f}")
    log(f"{'  rebuild (from_scenario with it)':40s} {rebuild_ms:10.1f}")
    log(f"{'  rebuild / add':40s} {rebuild_ms / add_ms:10.2f}")
    log("")
    return {"obstacles": 50, "square_side_m": 0.6, "add_ms": add_ms, "rebuild_ms": rebuild_ms,
            "speedup": rebuild_ms / add_ms, "add_runs_ms": [1e3 * r for r in add_runs],
            "rebuild_runs_ms": [1e3 * r for r in rebuild_runs]}


def _step_us(env_id: str, seed: int, steps: int = 2000) -> float:
    """Microseconds per random-action ``env.step`` of ``env_id`` (resets excluded), best of 3."""
    env = gym.make(env_id)
    try:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        actions = [env.action_space.sample() for _ in range(steps)]
        best = np.inf
        for _ in range(3):
            t, n = 0.0, 0
            for a in actions:
                t0 = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(a)
                t += time.perf_counter() - t0
                n += 1
                if terminated or truncated:
                    env.reset()
            best = min(best, 1e6 * t / n)
    finally:
        env.close()
    return float(best)


def _point_maze_step_us(seed: int) -> float | None:
    """A ``PointMaze_UMaze-v3`` random step (us), or ``None`` without gymnasium-robotics."""
    try:
        import gymnasium_robotics  # optional: the bench extra
    except ImportError:
        return None
    gym.register_envs(gymnasium_robotics)
    return _step_us("PointMaze_UMaze-v3", seed)


def _new_maps_case(construction: list[dict[str, Any]], add: dict[str, Any], seed: int,
                   repeat: int, log: Log) -> dict[str, Any]:
    """``generate_scenario`` and a ``FuzzyNav-Random-v0`` reset on new seeds (the median over
    ``10 * repeat`` seeds from ``seed + 1000``), and the builds in PointMaze steps."""
    seeds = range(seed + 1000, seed + 1000 + 10 * repeat)
    gen = []
    for s in seeds:
        t0 = time.perf_counter()
        generate_scenario(s)
        gen.append(time.perf_counter() - t0)
    env = gym.make("FuzzyNav-Random-v0")
    try:
        env.reset(seed=seed)
        resets = []
        for s in seeds:
            t0 = time.perf_counter()
            env.reset(seed=s)
            resets.append(time.perf_counter() - t0)
    finally:
        env.close()
    out = {"generate_ms": 1e3 * statistics.median(gen), "reset_ms": 1e3 * statistics.median(resets),
           "seeds": len(seeds), "env_step_us": _step_us("FuzzyNav-v0", seed),
           "point_maze_step_us": _point_maze_step_us(seed)}
    log(f"{'new maps (10 obstacles, new seeds)':40s} {'ms':>10s}")
    log(f"{'  generate_scenario':40s} {out['generate_ms']:10.1f}")
    log(f"{'  FuzzyNav-Random-v0 reset':40s} {out['reset_ms']:10.1f}")
    log(f"{'  FuzzyNav-v0 random step':40s} {out['env_step_us'] / 1e3:10.3f}")
    unit = out["point_maze_step_us"]
    if unit is None:
        log("  PointMaze_UMaze-v3: not installed (pip install -e \".[bench]\"): no figures in "
            "PointMaze steps")
    else:
        log(f"{'  PointMaze_UMaze-v3 random step':40s} {unit / 1e3:10.3f}")
        rows = [(f"from_scenario, {r['obstacles']} obstacles", r["ms"]) for r in construction]
        rows += [("add_obstacle, 50 obstacles", add["add_ms"]),
                 ("FuzzyNav-Random-v0 reset", out["reset_ms"])]
        out["in_point_maze_steps"] = {label: 1e3 * ms / unit for label, ms in rows}
        log("  in PointMaze steps:")
        for label, steps in out["in_point_maze_steps"].items():
            log(f"    {label:36s} {steps:10.0f}")
    log("")
    return out


def _velocity_case(sc30, seed: int, calls: int, repeat: int, log: Log) -> dict[str, Any]:
    """``planner.velocity`` with the guide's floor (``velocity``) and without it
    (``velocity_rules_only``): one point, ``calls`` times, and 10,000 points in one call."""
    pts = free_points(sc30, 10_000, seed=seed)
    singles = pts[: min(calls, len(pts))]
    log(f"{'planner.velocity, 30 obstacles':40s} {'floor':>10s} {'guide_floor=0':>14s}")
    out, rows = {}, {}
    for key, kw in (("velocity", {}), ("velocity_rules_only", {"guide_floor": 0.0})):
        p30 = FuzzyPlanner.from_scenario(sc30, **kw)
        for q in singles[:50]:
            p30.velocity(q)  # warm up
        one = []
        for q in singles:
            t0 = time.perf_counter_ns()
            p30.velocity(q)
            one.append(time.perf_counter_ns() - t0)
        p30.velocity(pts)
        batch_s, batch_runs = _time(lambda p=p30: p.velocity(pts), repeat)
        rows[key] = (statistics.median(one) / 1e3, 1e3 * batch_s)
        per_point_us = 1e6 * batch_s / len(pts)
        out[key] = {"obstacles": 30, "one_point_us_median": rows[key][0],
                    "one_point_us_p90": float(np.percentile(one, 90)) / 1e3, "calls": len(one),
                    "points_10000_ms": rows[key][1], "runs_ms": [1e3 * r for r in batch_runs],
                    "batch_us_per_point": per_point_us,
                    "one_point_ratio": rows[key][0] / per_point_us}
    floor, rules = rows["velocity"], rows["velocity_rules_only"]
    label = f"  one point (median of {len(singles)} calls)"
    log(f"{label:40s} {floor[0]:7.1f} us {rules[0]:11.1f} us")
    log(f"{'  10,000 points in one call':40s} {floor[1]:7.1f} ms {rules[1]:11.1f} ms")
    log(f"{'  one point / a point of the 10,000':40s} {out['velocity']['one_point_ratio']:8.2f}x "
        f"{out['velocity_rules_only']['one_point_ratio']:12.2f}x")
    log("")
    return out


def _fixed_density_case(seed: int, max_obstacles: int, repeat: int, log: Log) -> list[dict]:
    """Cost per point at the density of 30 obstacles in 20 x 20 m, up to ``max_obstacles``."""
    log(f"fixed density ({DENSITY_N} obstacles per {DENSITY_SIDE:g}x{DENSITY_SIDE:g} m), "
        f"velocity on free points at {POINT_DENSITY:g} per m^2 in one call (us/point; 2k: "
        f"2,000 points over the map), single-point median of 200 calls")
    log(f"{'obstacles':>9s} {'arena m':>8s} {'generate s':>10s} {'build s':>8s} "
        f"{'points':>7s} {'us/point':>9s} {'2k us/pt':>9s} {'1-pt us':>8s} "
        f"{'rules us/point':>14s} {'clearance m':>11s}")
    sweep = []
    for n in [n for n in SWEEP if n <= max_obstacles]:
        row = _density_row(n, seed, repeat)
        sweep.append(row)
        if "error" in row:
            log(f"{n:9d} {row['arena_side_m']:8.1f} generation failed: {row['error']}")
            break
        log(f"{n:9d} {row['arena_side_m']:8.1f} {row['generate_s']:10.2f} {row['build_s']:8.2f} "
            f"{row['points']:7d} {row['us_per_point_batch']:9.1f} "
            f"{row['us_per_point_2000']:9.1f} {row['one_point_us_median']:8.0f} "
            f"{row['rules_us_per_point_batch']:14.1f} {row['largest_clearance_m']:11.2f}")
    done = [r for r in sweep if "error" not in r]
    if len(done) > 1:
        first, last = done[0], done[-1]
        log(f"per point, {first['obstacles']} -> {last['obstacles']} obstacles: "
            f"{last['us_per_point_batch'] / first['us_per_point_batch']:.2f}x at a fixed point "
            f"density (target <= 1.3x), "
            f"{last['us_per_point_2000'] / first['us_per_point_2000']:.2f}x for 2,000 points")
    log("")
    return sweep


def _density_row(n: int, seed: int, repeat: int) -> dict[str, Any]:
    """One map of the fixed-density sweep: ``n`` obstacles in ``20 * sqrt(n / 30)`` m."""
    side = DENSITY_SIDE * float(np.sqrt(n / DENSITY_N))
    t0 = time.perf_counter()
    try:
        sc = generate_scenario(seed, n_obstacles=n, arena=(0.0, 0.0, side, side))
    except (RuntimeError, ValueError) as exc:
        return {"obstacles": n, "arena_side_m": side, "error": str(exc)}
    gen_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    p = FuzzyPlanner.from_scenario(sc)
    build_s = time.perf_counter() - t0
    q = free_points(sc, max(2000, round(POINT_DENSITY * side * side)), seed=seed)
    q2k = q[:2000]  # uniform too: the first 2,000 drawn
    p.velocity(q[:10])
    med, _ = _time(lambda p=p, q=q: p.velocity(q), repeat)
    med_2k, _ = _time(lambda p=p, q=q2k: p.velocity(q), repeat)
    ones = []
    for x in q2k[:200]:
        t1 = time.perf_counter_ns()
        p.velocity(x)
        ones.append(time.perf_counter_ns() - t1)
    rules = FuzzyPlanner.from_scenario(sc, guide_floor=0.0)
    rules.velocity(q[:10])
    med_rules, _ = _time(lambda p=rules, q=q: p.velocity(q), repeat)
    return {"obstacles": n, "arena_side_m": side, "generate_s": gen_s, "build_s": build_s,
            "points": len(q), "us_per_point_batch": 1e6 * med / len(q),
            "us_per_point_2000": 1e6 * med_2k / len(q2k),
            "one_point_us_median": statistics.median(ones) / 1e3,
            "rules_us_per_point_batch": 1e6 * med_rules / len(q),
            "largest_clearance_m": float(p.crisp.max_clearance),
            "surfaces": len(p.surfaces), "branches": len(p.crisp.branch_geoms)}


def _policy_env_case(steps: int, seed: int, repeat: int, log: Log) -> dict[str, Any]:
    """``FuzzyPolicy`` + ``env.step`` with the braking envelope and without it, a residual
    step through ``FuzzyActionWrapper`` (safety on) and a bare ``env.step`` (random actions),
    interleaved: ``policy_env`` (with ``step_ratio``, its time per step over the bare step's)
    and ``residual_env`` (the same for the residual)."""
    t = _env_loops(steps, warmup=200, seed=seed, repeat=repeat)
    r, bare, unshielded, residual = t["policy"], t["bare"], t["unshielded"], t["residual"]
    ratio = r["steps_per_s"] / unshielded["steps_per_s"]
    step_ratio = r["us_per_step"] / bare["us_per_step"]
    residual_ratio = residual["us_per_step"] / bare["us_per_step"]
    log(f"{'FuzzyPolicy + env.step, FuzzyNav-v0':40s} {r['steps_per_s']:10.0f} steps/s "
        f"({r['us_per_step']:.0f} us/step, {r['steps']} steps, {r['resets']} resets); "
        f"without the braking envelope {unshielded['steps_per_s']:.0f} steps/s ({ratio:.2f}x)")
    log(f"{'  bare env.step (random actions)':40s} {bare['steps_per_s']:10.0f} steps/s "
        f"({bare['us_per_step']:.0f} us/step); FuzzyPolicy + env.step {step_ratio:.2f}x the "
        f"bare step, {unshielded['us_per_step'] / bare['us_per_step']:.2f}x without the envelope")
    log(f"{'FuzzyActionWrapper step, random residual':40s} {residual['steps_per_s']:10.0f} "
        f"steps/s ({residual['us_per_step']:.0f} us/step, safety on): "
        f"{residual_ratio:.2f}x the bare step")
    return {
        "policy_env": {"env": "FuzzyNav-v0", "scenario": "default", **r,
                       "unshielded_steps_per_s": unshielded["steps_per_s"],
                       "shielded_ratio": ratio, "bare_steps_per_s": bare["steps_per_s"],
                       "bare_us_per_step": bare["us_per_step"], "step_ratio": step_ratio,
                       "unshielded_step_ratio": unshielded["us_per_step"] / bare["us_per_step"]},
        "residual_env": {"env": "FuzzyNav-v0", "scenario": "default", **residual,
                         "safety": True, "safety_version": SAFETY_VERSION,
                         "bare_steps_per_s": bare["steps_per_s"], "step_ratio": residual_ratio},
    }
