"""Cold start: the first calls of a fresh process, with an empty numba cache and with a full one.

Two fresh Python processes in turn, both with ``NUMBA_CACHE_DIR`` set to one new empty folder:
the first compiles every kernel it calls and writes the cache, the second loads it. Each
times ``import fuzzy_gym``, ``FuzzyPlanner.from_scenario("default")``, the first
``velocity`` call (one point), the first ``gym.make("FuzzyNav-v0")`` + reset + step (the
lidar) and its whole run (wall clock, and the CPU time it used: user + system, where the
platform reports it; on a busy machine the CPU time is the steadier figure, as the compile
runs in one thread), and counts the compile notices (:class:`fuzzy_gym.kernels.CompileWarning`)
it printed: one in the first process, none in the second.

    fuzzy-gym bench cold [--json bench_cold.json]
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from typing import Any

from agents.bench import BenchError, Log

try:
    import resource
except ImportError:  # Windows has no resource module: no CPU time there
    resource = None

__all__ = ["run", "first_calls", "FIRST_CALLS"]

FIRST_CALLS = """
import json, time, warnings
t0 = time.perf_counter()
import fuzzy_gym
t1 = time.perf_counter()
planner = fuzzy_gym.FuzzyPlanner.from_scenario("default")
t2 = time.perf_counter()
planner.velocity([3.0, 3.0])
t3 = time.perf_counter()
import gymnasium as gym
env = gym.make("FuzzyNav-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
t4 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "from_scenario_s": t2 - t1, "velocity_s": t3 - t2,
                  "env_s": t4 - t3, "import_to_velocity_s": t3 - t0}))
"""
"""The script each fresh process runs; it prints its timings as one JSON line."""


def first_calls(cache_dir: str) -> dict[str, Any]:
    """:data:`FIRST_CALLS` in a fresh process whose numba cache is ``cache_dir``: its timings,
    the process's wall time (``process_s``, interpreter start included), its CPU time
    (``process_cpu_s``, user + system; ``None`` where the platform does not say) and the
    compile notices it printed (``notices``)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    before = _children_cpu()
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", FIRST_CALLS], env=env, capture_output=True,
                         text=True)
    wall = time.perf_counter() - t0
    after = _children_cpu()
    if res.returncode != 0:
        raise BenchError(f"cold: the fresh process failed: {res.stderr.strip()[-500:]}")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["process_s"] = wall
    out["process_cpu_s"] = None if before is None else after - before
    out["notices"] = res.stderr.count("CompileWarning")
    return out


def _children_cpu() -> float | None:
    """User + system seconds of this process's finished children (``None`` without
    :mod:`resource`)."""
    if resource is None:
        return None
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(*, log: Log = print) -> dict[str, Any]:
    """Both processes (module doc); returns their figures (``cold``, ``cached``) and the
    machine's."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    out: dict[str, Any] = {"benchmark": "cold", "python": platform.python_version(),
                           "machine": platform.machine(), "cpus": os.cpu_count(),
                           "load_average_at_start": load}
    log("first calls in fresh processes (wall clock, s; CPU: the process's user + system s)")
    log(f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs"
        + ("" if load is None else f", load average {load[0]:.2f} at start"))
    log("")
    log(f"{'numba cache':28s} {'import':>7s} {'planner':>8s} {'velocity':>9s} {'import..vel':>12s} "
        f"{'env':>6s} {'process':>8s} {'CPU':>6s} {'notices':>8s}")
    with tempfile.TemporaryDirectory(prefix="fuzzy_gym-cold-") as cache:
        for label, what in (("cold", "empty (compiles)"), ("cached", "second process (loads)")):
            r = first_calls(cache)
            out[label] = r
            log(f"{what:28s} {r['import_s']:7.2f} {r['from_scenario_s']:8.2f} "
                f"{r['velocity_s']:9.2f} {r['import_to_velocity_s']:12.2f} {r['env_s']:6.2f} "
                f"{r['process_s']:8.2f} {_seconds(r['process_cpu_s']):>6s} {r['notices']:8d}")
    end = os.getloadavg() if hasattr(os, "getloadavg") else None
    out["load_average_at_end"] = end
    if end is not None:
        log(f"load average {end[0]:.2f} at end")
    return out


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"
