"""The speed targets in one run: each metric measured, its target, met or missed.

Every ratio is of two figures measured in this run, so the machine's speed cancels; the
cost of building a map is given in PointMaze steps: Gymnasium-Robotics' ``PointMaze_UMaze-v3``
with random actions through ``gym.make`` (the project's ``bench`` extra), timed in this run,
before and after the other cases (the faster of the two). Each case runs ``repeat`` times,
the cases of one row interleaved; the fastest run counts (the others are the machine's load).
``num_maps`` is unset: every reset is a new map.

Rows (metric: how it is measured; target):

- ``residual_step_over_bare_step``: ``FuzzyActionWrapper`` (residual, safety on, random
  residuals) on ``FuzzyNav-v0``, time in ``step`` ÷ a bare ``env.step`` (random actions),
  resets untimed; <= 1.5.
- ``policy_step_over_bare_step``: ``FuzzyPolicy.predict`` + ``env.step`` ÷ a bare
  ``env.step``, the same map; <= 1.5.
- ``one_point_over_per_point_of_10000``: one ``FuzzyPlanner.velocity`` call on one point
  (median of ``calls``, checks included) ÷ a 10,000-point call's time per point, a generated
  map of 30 obstacles; <= 1.5.
- ``ppo_residual_over_pure_steps_per_s``: ``fuzzy-gym bench train`` (PPO, 4
  ``SubprocVecEnv``, one torch thread), its warm ratio (from the end of the first rollout;
  the whole run's beside it), with ``train=True`` only; >= 0.9.
- ``policy_random_maps_over_point_maze``: ``FuzzyPolicy`` over whole episodes on
  ``FuzzyNav-Random-v0``, resets and planner builds timed, steps/s ÷ PointMaze's; >= 0.4
  (the env alone with random actions is reported beside it).
- ``from_scenario_10_obstacles`` / ``from_scenario_50_obstacles``: a generated map's build,
  in PointMaze steps; <= 200 / <= 600.
- ``add_obstacle_on_50``: a 0.6 m square added to the 50-obstacle planner, in PointMaze
  steps; <= 200.
- ``random_v0_reset``: the median of ``resets`` resets of ``FuzzyNav-Random-v0``, in
  PointMaze steps; <= 80 (beside it, not judged: the reset of a map that comes back,
  ``num_maps=1``, its scenario and geometry taken from the env's map cache).
- ``map_50x30m_load_and_build_s``: ``load_scenario`` (map YAML and image read, traced,
  checked) + ``FuzzyPlanner.from_scenario`` of ``fuzzy-gym bench maps``' occupancy grid of
  50 x 30 m at 5 cm (1,000 x 600 cells), medians of ``repeat``, seconds; <= 2.
- ``cold_start_s`` / ``second_process_s``: a fresh process with an empty
  ``NUMBA_CACHE_DIR`` that imports fuzzy_gym, builds the default map's planner and calls
  ``velocity`` once (process wall time, compilation included), then a second one on the
  cache it left; <= 20 s / <= 2 s.

Without ``gymnasium_robotics`` the rows in PointMaze steps give their milliseconds and no
verdict. Rows not measured (``train=False``, ``cold_start=False``) say how to measure them.

    fuzzy-gym bench targets [--steps 2000] [--repeat 3] [--calls 1000] [--resets 20] [--seed 0]
                            [--skip-cold-start] [--train] [--json PATH]
"""

from __future__ import annotations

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

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.bench import BenchError, Log, check_int
from agents.bench import maps as map_bench
from agents.bench.planner import free_points, free_square
from agents.fuzzy_policy import FuzzyPolicy
from fuzzy_gym import FuzzyPlanner, generate_scenario
from fuzzy_gym.kernels import warm_up
from fuzzy_gym.wrappers import FuzzyActionWrapper

__all__ = ["run", "TARGETS", "machine", "cold_start_times"]

#: ``metric: (comparison, limit, unit)`` of every row, in the order printed
TARGETS: dict[str, tuple[str, float, str]] = {
    "residual_step_over_bare_step": ("<=", 1.5, "x"),
    "policy_step_over_bare_step": ("<=", 1.5, "x"),
    "one_point_over_per_point_of_10000": ("<=", 1.5, "x"),
    "ppo_residual_over_pure_steps_per_s": (">=", 0.9, "x"),
    "policy_random_maps_over_point_maze": (">=", 0.4, "x"),
    "from_scenario_10_obstacles": ("<=", 200.0, "PointMaze steps"),
    "from_scenario_50_obstacles": ("<=", 600.0, "PointMaze steps"),
    "add_obstacle_on_50": ("<=", 200.0, "PointMaze steps"),
    "random_v0_reset": ("<=", 80.0, "PointMaze steps"),
    "map_50x30m_load_and_build_s": ("<=", 2.0, "s"),
    "cold_start_s": ("<=", 20.0, "s"),
    "second_process_s": ("<=", 2.0, "s"),
}

_FIRST_VELOCITY = """
import fuzzy_gym
fuzzy_gym.FuzzyPlanner.from_scenario("default").velocity([3.0, 3.0])
"""


def machine() -> dict[str, Any]:
    """Where the benchmark runs: platform, processor, CPU count, Python, load average."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "cpus": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "load_average": None if load is None else [round(x, 2) for x in load]}


def cold_start_times() -> dict[str, float]:
    """Wall seconds of a fresh process that imports fuzzy_gym, builds the default map's planner
    and calls ``velocity`` once: with an empty numba cache (``cold_s``: every kernel compiles),
    then again on the cache it left (``second_s``)."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="fuzzy_gym_numba_") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold_s", "second_s"):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", _FIRST_VELOCITY], env=env, check=True,
                           capture_output=True, text=True)
            out[label] = time.perf_counter() - t0
    return out


def _step_seconds(env: gym.Env, actions: list, act: Callable[[Any, Any], Any] | None,
                  reset: Callable[[], None] | None, seed: int) -> float:
    """Seconds spent in the steps of ``actions`` (``act(obs, a)`` picks the sent action, else
    ``a``), the resets between episodes untimed."""
    obs, _ = env.reset(seed=seed)
    if reset is not None:
        reset()
    total = 0.0
    clock = time.perf_counter
    for a in actions:
        t0 = clock()
        if act is not None:
            a = act(obs, a)
        obs, _, terminated, truncated, _ = env.step(a)
        total += clock() - t0
        if terminated or truncated:
            obs, _ = env.reset()
            if reset is not None:
                reset()
    return total


def _step_ratios(steps: int, repeat: int, seed: int, log: Log) -> dict[str, Any]:
    """The bare, residual and policy steps on ``FuzzyNav-v0``, interleaved ``repeat`` times."""
    bare = gym.make("FuzzyNav-v0")
    residual = FuzzyActionWrapper(gym.make("FuzzyNav-v0"), mode="residual")
    policy_env = gym.make("FuzzyNav-v0")
    policy = FuzzyPolicy(policy_env)
    bare.action_space.seed(seed)
    actions = [bare.action_space.sample() for _ in range(steps)]

    def policy_act(obs, _a):
        return policy.predict(obs, deterministic=True)[0]

    cases = {"bare": (bare, None, None), "residual": (residual, None, None),
             "policy": (policy_env, policy_act, policy.reset)}
    runs: dict[str, list[float]] = {k: [] for k in cases}
    try:
        for env, act, reset in cases.values():  # warm up: compile, build the planner
            _step_seconds(env, actions[: min(steps, 200)], act, reset, seed)
        for _ in range(repeat):
            for name, (env, act, reset) in cases.items():
                runs[name].append(_step_seconds(env, actions, act, reset, seed))
    finally:
        for env, _, _ in cases.values():
            env.close()
    us = {k: 1e6 * min(v) / steps for k, v in runs.items()}
    log(f"  FuzzyNav-v0 default map, {steps} steps: bare {us['bare']:.1f} us, residual "
        f"{us['residual']:.1f} us, FuzzyPolicy + step {us['policy']:.1f} us per step")
    return {"steps": steps, "us_per_step": us,
            "runs_us_per_step": {k: [1e6 * r / steps for r in v] for k, v in runs.items()}}


def _velocity_ratio(scenario, calls: int, repeat: int, seed: int, log: Log) -> dict[str, Any]:
    planner = FuzzyPlanner.from_scenario(scenario)
    pts = free_points(scenario, 10_000, seed=seed)
    singles = pts[: min(calls, len(pts))]
    for q in singles[:50]:
        planner.velocity(q)  # warm up
    planner.velocity(pts)
    one, batch = [], []
    for _ in range(repeat):
        for q in singles:
            t0 = time.perf_counter_ns()
            planner.velocity(q)
            one.append(time.perf_counter_ns() - t0)
        t0 = time.perf_counter()
        planner.velocity(pts)
        batch.append(time.perf_counter() - t0)
    one_us = statistics.median(one) / 1e3
    per_point_us = 1e6 * min(batch) / len(pts)
    log(f"  velocity, {len(scenario.obstacles)} obstacles: one point {one_us:.1f} us (median "
        f"of {len(one)}), 10,000 points {1e3 * min(batch):.1f} ms ({per_point_us:.2f} us/point)")
    return {"obstacles": len(scenario.obstacles), "one_point_us": one_us,
            "per_point_us_of_10000": per_point_us, "calls": len(one)}


def _policy_on_random_maps(steps: int, repeat: int, seed: int) -> dict[str, Any]:
    """``FuzzyPolicy`` over whole episodes on ``FuzzyNav-Random-v0``: steps/s, resets (a new map
    each) and planner builds inside the timed loop."""
    env = gym.make("FuzzyNav-Random-v0")
    policy = FuzzyPolicy(env)
    runs, resets = [], 0
    try:
        for r in range(repeat):
            t0 = time.perf_counter()
            obs, _ = env.reset(seed=seed + r)
            policy.reset()
            resets = 0
            for _ in range(steps):
                action, _ = policy.predict(obs, deterministic=True)
                obs, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    obs, _ = env.reset()
                    policy.reset()
                    resets += 1
            runs.append(time.perf_counter() - t0)
    finally:
        env.close()
    return {"steps": steps, "steps_per_s": steps / min(runs), "resets": resets,
            "runs_steps_per_s": [steps / r for r in runs]}


def _env_on_random_maps(steps: int, repeat: int, seed: int) -> dict[str, Any]:
    """Random actions on ``FuzzyNav-Random-v0``, resets timed: the env alone."""
    env = gym.make("FuzzyNav-Random-v0")
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    runs = []
    try:
        for r in range(repeat):  # the first reset (a new map) is timed too
            t0 = time.perf_counter()
            env.reset(seed=seed + r)
            runs.append(_random_steps(env, actions) + time.perf_counter() - t0)
    finally:
        env.close()
    return {"steps": steps, "steps_per_s": steps / min(runs)}


def _random_steps(env: gym.Env, actions: list) -> float:
    """Seconds to step ``env`` through ``actions``, resetting at each episode's end."""
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - t0


def _point_maze(steps: int, repeat: int, seed: int) -> dict[str, Any] | None:
    """PointMaze_UMaze-v3, random actions, resets timed (``None`` without gymnasium_robotics)."""
    try:
        import gymnasium_robotics  # optional: the bench extra
    except ImportError:
        return None
    gym.register_envs(gymnasium_robotics)
    env = gym.make("PointMaze_UMaze-v3")
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    runs = []
    try:
        env.reset(seed=seed)
        for a in actions[:200]:
            env.step(a)
        for _ in range(repeat):
            env.reset(seed=seed)
            runs.append(_random_steps(env, actions))
    finally:
        env.close()
    return {"steps": steps, "steps_per_s": steps / min(runs),
            "runs_steps_per_s": [steps / r for r in runs]}


def _build_ms(maps: dict[int, Any], seed: int, repeat: int) -> dict[str, Any]:
    """``from_scenario`` on each map and ``add_obstacle`` of a 0.6 m square on the largest (ms,
    fastest of ``repeat``)."""
    out: dict[str, Any] = {}
    for n, sc in maps.items():
        FuzzyPlanner.from_scenario(sc)  # warm up
        runs = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            FuzzyPlanner.from_scenario(sc)
            runs.append(time.perf_counter() - t0)
        out[f"from_scenario_{n}_ms"] = 1e3 * min(runs)
    largest = maps[max(maps)]
    square = free_square(largest, seed=seed)
    runs = []
    for _ in range(repeat):
        p = FuzzyPlanner.from_scenario(largest)
        t0 = time.perf_counter()
        p.add_obstacle(square)
        runs.append(time.perf_counter() - t0)
    out[f"add_obstacle_on_{max(maps)}_ms"] = 1e3 * min(runs)
    return out


def _reset_ms(resets: int, seed: int, **kwargs) -> float:
    """Median ms of ``resets`` resets of ``FuzzyNav-Random-v0`` (a new map each, unless
    ``kwargs`` set ``num_maps``)."""
    env = gym.make("FuzzyNav-Random-v0", **kwargs)
    try:
        env.reset(seed=seed)
        times = []
        for _ in range(resets):
            t0 = time.perf_counter()
            env.reset()
            times.append(time.perf_counter() - t0)
    finally:
        env.close()
    return 1e3 * statistics.median(times)


def _row(metric: str, measured: float | None, note: str = "", **details) -> dict[str, Any]:
    op, limit, unit = TARGETS[metric]
    passed = None if measured is None else (measured <= limit if op == "<=" else measured >= limit)
    return {"metric": metric, "measured": measured, "unit": unit, "target": f"{op} {limit:g}",
            "limit": limit, "comparison": op, "passed": passed, "note": note, **details}


def _figure(x: float) -> str:
    """Three significant digits, without an exponent for figures up to a million."""
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


def _print_rows(rows: list[dict[str, Any]], log: Log) -> None:
    log(f"{'metric':36s} {'measured':>10s} {'unit':16s} {'target':>8s} {'':5s}")
    for r in rows:
        value = "-" if r["measured"] is None else _figure(r["measured"])
        verdict = "-" if r["passed"] is None else ("pass" if r["passed"] else "MISS")
        log(f"{r['metric']:36s} {value:>10s} {r['unit']:16s} {r['target']:>8s} {verdict:5s}"
            + (f" {r['note']}" if r["note"] else ""))


def _random_map_rows(rows: list[dict[str, Any]], maps: dict, steps: int, repeat: int,
                     resets: int, seed: int, pm_runs: list, log: Log) -> dict | None:
    """The rows of a new map at every reset (episodes, builds, resets), in PointMaze steps
    where PointMaze ran (``pm_runs``: its run before; one more is taken after); appends
    them to ``rows`` and returns PointMaze's figures (None without it)."""
    log("random maps (a new map at every reset):")
    episodes = _policy_on_random_maps(steps, repeat, seed)
    env_alone = _env_on_random_maps(steps, repeat, seed)
    log(f"  FuzzyPolicy episodes {episodes['steps_per_s']:.0f} steps/s ({episodes['resets']} "
        f"resets), the env alone {env_alone['steps_per_s']:.0f} steps/s (random actions)")
    build = _build_ms({n: maps[n] for n in (10, 50)}, seed, repeat)
    reset_ms = _reset_ms(resets, seed)
    repeated_ms = _reset_ms(resets, seed, num_maps=1, start_seed=seed)  # the one map kept
    log(f"  from_scenario 10 / 50 obstacles {build['from_scenario_10_ms']:.1f} / "
        f"{build['from_scenario_50_ms']:.1f} ms, add_obstacle on 50 "
        f"{build['add_obstacle_on_50_ms']:.1f} ms, reset {reset_ms:.1f} ms (a map that "
        f"comes back, num_maps=1: {repeated_ms:.2f} ms)")
    if pm_runs[0] is not None:
        pm_runs.append(_point_maze(steps, repeat, seed))
        pm = {"steps": steps, "steps_per_s": max(r["steps_per_s"] for r in pm_runs),
              "runs_steps_per_s": [x for r in pm_runs for x in r["runs_steps_per_s"]]}
        pm["us_per_step"] = 1e6 / pm["steps_per_s"]
        log(f"  PointMaze_UMaze-v3 {pm['steps_per_s']:.0f} steps/s ({pm['us_per_step']:.1f} "
            "us/step, the faster of before and after)")
    else:
        pm = None
    pm_note = "" if pm is not None else "no PointMaze: bench extra"

    def in_pm_steps(ms: float) -> float | None:
        return None if pm is None else 1e3 * ms / pm["us_per_step"]

    rows.append(_row("policy_random_maps_over_point_maze",
                     None if pm is None else episodes["steps_per_s"] / pm["steps_per_s"],
                     pm_note, policy_steps_per_s=episodes["steps_per_s"],
                     resets=episodes["resets"], env_alone_steps_per_s=env_alone["steps_per_s"],
                     env_alone_over_point_maze=None if pm is None
                     else env_alone["steps_per_s"] / pm["steps_per_s"]))
    for metric, ms in (("from_scenario_10_obstacles", build["from_scenario_10_ms"]),
                       ("from_scenario_50_obstacles", build["from_scenario_50_ms"]),
                       ("add_obstacle_on_50", build["add_obstacle_on_50_ms"]),
                       ("random_v0_reset", reset_ms)):
        rows.append(_row(metric, in_pm_steps(ms), pm_note, ms=ms))
    rows[-1].update(repeated_map_ms=repeated_ms, repeated_map_point_maze_steps=in_pm_steps(
        repeated_ms))
    return pm


def _process_rows(rows: list[dict[str, Any]], cold_start: bool, train: bool,
                  log: Log) -> None:
    """The rows of fresh processes (cold start, second process) and, with ``train``, of
    ``fuzzy-gym bench train``'s PPO ratio (fourth row); not-run rows otherwise."""
    if cold_start:
        log("cold start (fresh processes):")
        cs = cold_start_times()
        log(f"  empty numba cache {cs['cold_s']:.1f} s, second process {cs['second_s']:.1f} s")
        rows.append(_row("cold_start_s", cs["cold_s"]))
        rows.append(_row("second_process_s", cs["second_s"]))
    else:
        for metric in ("cold_start_s", "second_process_s"):
            rows.append(_row(metric, None, "not run: leave out --skip-cold-start"))

    if train:
        from agents.bench import train as train_bench  # torch: loaded only when asked

        log("PPO training (fuzzy-gym bench train):")
        tr = train_bench.run(log=lambda line: log("  " + line))
        pure, res = tr["results"]
        rows.insert(3, _row("ppo_residual_over_pure_steps_per_s", tr["ratio"],
                            pure_steps_per_s=pure["warm_steps_per_s"],
                            residual_steps_per_s=res["warm_steps_per_s"],
                            whole_run_ratio=tr["whole_run_ratio"]))
    else:
        rows.insert(3, _row("ppo_residual_over_pure_steps_per_s", None,
                            "not run: --train, or fuzzy-gym bench train"))


def run(*, steps: int = 2000, repeat: int = 3, calls: int = 1000, resets: int = 20,
        seed: int = 0, cold_start: bool = True, train: bool = False,
        log: Log = print) -> dict[str, Any]:
    """Every row of the module doc: ``steps`` timed steps per step case (``repeat`` runs,
    interleaved, the fastest), ``calls`` single-point ``velocity`` calls, ``resets`` timed
    resets; maps of seed ``seed``. ``cold_start=False`` leaves out the fresh processes (a
    minute or more on 2 cores); ``train=True`` adds ``fuzzy-gym bench train``'s PPO figures
    (8192 env steps each, pure and residual). Returns ``{"benchmark", "machine", "point_maze",
    "rows", ...}``: each row ``metric, measured, unit, target, passed`` (None where not
    measured) and its figures."""
    steps = check_int("steps", steps)
    repeat = check_int("repeat", repeat)
    calls = check_int("calls", calls)
    resets = check_int("resets", resets)
    seed = check_int("seed", seed, least=0)
    for name, value in (("cold_start", cold_start), ("train", train)):
        if not isinstance(value, bool):
            raise BenchError(f"{name}: must be a bool, got {value!r}")
    t_start = time.perf_counter()
    warm_up()  # every figure leaves compilation out, the compiled triangulation's included
    host = machine()
    log(f"speed targets, one run: {host['platform']}, {host['cpus']} CPUs, python "
        f"{host['python']}" + ("" if host["load_average"] is None
                               else f", load average {host['load_average'][0]:.2f}"))
    pm_runs = [_point_maze(steps, repeat, seed)]
    if pm_runs[0] is None:
        log("PointMaze_UMaze-v3: not measured, gymnasium-robotics is not installed: "
            "pip install -e \".[bench]\"; the rows in PointMaze steps give milliseconds only")
    rows: list[dict[str, Any]] = []

    log("steps:")
    st = _step_ratios(steps, repeat, seed, log)
    us = st["us_per_step"]
    rows.append(_row("residual_step_over_bare_step", us["residual"] / us["bare"],
                     bare_us=us["bare"], residual_us=us["residual"]))
    rows.append(_row("policy_step_over_bare_step", us["policy"] / us["bare"],
                     bare_us=us["bare"], policy_us=us["policy"]))

    maps = {n: generate_scenario(seed, n_obstacles=n) for n in (10, 30, 50)}
    vel = _velocity_ratio(maps[30], calls, repeat, seed, log)
    rows.append(_row("one_point_over_per_point_of_10000",
                     vel["one_point_us"] / vel["per_point_us_of_10000"], **vel))

    pm = _random_map_rows(rows, maps, steps, repeat, resets, seed, pm_runs, log)

    log("an occupancy grid of 50 x 30 m at 5 cm (fuzzy-gym bench maps):")
    grid = map_bench.run(repeat=repeat, log=lambda line: log("  " + line))
    rows.append(_row("map_50x30m_load_and_build_s", grid["load_trace_planner_s"],
                     **{k: grid[k] for k in ("cells", "obstacles", "vertices", "load_map_s",
                                             "trace_s", "load_scenario_s", "planner_build_s")}))

    _process_rows(rows, cold_start, train, log)

    log("")
    _print_rows(rows, log)
    total = time.perf_counter() - t_start
    log(f"total {total:.0f} s")
    return {"benchmark": "targets", "machine": host, "steps": steps, "repeat": repeat,
            "seed": seed, "num_maps": None, "point_maze": pm, "rows": rows,
            "steps_detail": st, "total_s": total, "load_average_at_end": machine()["load_average"]}
