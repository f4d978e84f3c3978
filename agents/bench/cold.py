"""Cold start: the first calls of a fresh process, with an empty numba cache and with a full one.

Fresh Python processes in turn, each timing ``import fuzzy_gym``,
``FuzzyPlanner.from_scenario("default")``, the first ``velocity`` call (one point) and the first
``gym.make("FuzzyNav-v0")`` + reset + step (the lidar), and counting the compile notices
(:class:`fuzzy_gym.kernels.CompileWarning`) it printed:

- ``cold``: an empty ``NUMBA_CACHE_DIR``, as a first process on a machine: the build's kernels
  compile here while a child process compiles the field's (:mod:`fuzzy_gym.compile_ahead`);
- ``one_process``: another empty folder with ``FUZZY_GYM_COMPILE_AHEAD=0``: every kernel
  compiles in this process, one after the other (the same run's reference);
- ``cached``: a second process on the first one's folder: it loads what was cached.

Each gives wall clock figures and CPU time: ``import_to_velocity_cpu_s`` is what the process
itself spent up to its first ``velocity`` (the child's compile not included), ``process_cpu_s``
what the process and its children used in all (user + system, where the platform says; a
compile child still at the triangulation when its process exits finishes alone, and its CPU
time is then not counted). On
an idle machine with two cores the cold wall time is about the larger of the process's and
the child's CPU time; on a busy one the wall time grows with the load and the CPU times are
the steadier figures (compare the two empty-cache rows of one run). ``child_after_s``: how long
a compile child left to finish ran on after its process had exited; the next process starts
only then, so no row runs beside another's child.

    fuzzy-gym bench cold [--json bench_cold.json]
"""

from __future__ import annotations

import glob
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

try:
    import fcntl
except ImportError:  # Windows: no compile child, nothing to wait for
    fcntl = None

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
c3 = time.process_time()
import gymnasium as gym
env = gym.make("FuzzyNav-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
t4 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "from_scenario_s": t2 - t1, "velocity_s": t3 - t2,
                  "env_s": t4 - t3, "import_to_velocity_s": t3 - t0,
                  "import_to_velocity_cpu_s": c3}))
"""
"""The script each fresh process runs; it prints its timings as one JSON line."""


def first_calls(cache_dir: str, ahead: bool = True) -> dict[str, Any]:
    """:data:`FIRST_CALLS` in a fresh process whose numba cache is ``cache_dir`` (``ahead``:
    the field's kernels may compile in a child process, else ``FUZZY_GYM_COMPILE_AHEAD=0``): its
    timings (``import_to_velocity_cpu_s``: the process's CPU time to its first ``velocity``),
    the process's wall time (``process_s``, interpreter start included), its CPU time
    (``process_cpu_s``, user + system; ``None`` where the platform does not say) and the
    compile notices it printed (``notices``)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    env.pop("FUZZY_GYM_COMPILE_AHEAD", None)
    if not ahead:
        env["FUZZY_GYM_COMPILE_AHEAD"] = "0"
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
    out["child_after_s"] = _wait_for_children(cache_dir)
    return out


def _wait_for_children(cache_dir: str, limit_s: float = 300.0) -> float:
    """Seconds until no compile child writes the cache ``cache_dir`` (every
    ``fuzzy_gym-*.lock`` under it free, at most ``limit_s``): a child left to finish at its
    process's exit (:mod:`fuzzy_gym.compile_ahead`) would otherwise run beside the next one."""
    t0 = time.perf_counter()
    if fcntl is None:
        return 0.0
    for path in glob.glob(os.path.join(cache_dir, "**", "fuzzy_gym-*.lock"), recursive=True):
        try:
            fd = os.open(path, os.O_RDWR)
        except OSError:
            continue
        try:
            while time.perf_counter() - t0 < limit_s:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError:
                    time.sleep(0.05)
        finally:
            os.close(fd)  # the lock, where taken, goes with it
    return time.perf_counter() - t0


def _children_cpu() -> float | None:
    """User + system seconds of this process's finished children (``None`` without
    :mod:`resource`)."""
    if resource is None:
        return None
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(*, log: Log = print) -> dict[str, Any]:
    """The three processes (module doc); returns their figures (``cold``, ``one_process``,
    ``cached``) and the machine's."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    out: dict[str, Any] = {"benchmark": "cold", "python": platform.python_version(),
                           "machine": platform.machine(), "cpus": os.cpu_count(),
                           "load_average_at_start": load}
    log("first calls in fresh processes (wall clock, s; CPU: user + system s, to the first "
        "velocity in the process itself / in all, its children included)")
    log(f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs"
        + ("" if load is None else f", load average {load[0]:.2f} at start"))
    log("")
    log(f"{'numba cache':34s} {'import':>7s} {'planner':>8s} {'velocity':>9s} "
        f"{'import..vel':>12s} {'CPU':>6s} {'env':>6s} {'process':>8s} {'CPU all':>8s} "
        f"{'notices':>8s} {'child after':>12s}")
    with tempfile.TemporaryDirectory(prefix="fuzzy_gym-cold-") as cache, \
            tempfile.TemporaryDirectory(prefix="fuzzy_gym-cold-") as alone:
        for label, what, folder, ahead in (
                ("cold", "empty (compiles, field ahead)", cache, True),
                ("one_process", "empty (compiles, one process)", alone, False),
                ("cached", "second process (loads)", cache, True)):
            r = first_calls(folder, ahead)
            out[label] = r
            log(f"{what:34s} {r['import_s']:7.2f} {r['from_scenario_s']:8.2f} "
                f"{r['velocity_s']:9.2f} {r['import_to_velocity_s']:12.2f} "
                f"{r['import_to_velocity_cpu_s']:6.2f} {r['env_s']:6.2f} {r['process_s']:8.2f} "
                f"{_seconds(r['process_cpu_s']):>8s} {r['notices']:8d} "
                f"{r['child_after_s']:12.2f}")
    end = os.getloadavg() if hasattr(os, "getloadavg") else None
    out["load_average_at_end"] = end
    if end is not None:
        log(f"load average {end[0]:.2f} at end")
    return out


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"
