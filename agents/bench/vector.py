"""The native vector env's throughput: aggregate steps/s of N robots stepped in one call, one
process, against Gymnasium's ``SyncVectorEnv`` of the same N in the same run.

Random actions (drawn before timing), episodes reset inside the timed loop (Gymnasium's
next-step autoreset: resets count). Cases: ``FuzzyNav-v0`` (one map) and
``FuzzyNav-Random-v0`` with ``num_maps`` maps, timed after every map has been built once (the
sub-envs share one map cache). Native and sync runs are interleaved, ``repeat`` of each;
the median counts. Steps/s are wall-clock (the targets' figure); the native env's steps/s
over this process's CPU time are printed beside, the figure of a machine with a core free.

    fuzzy-gym bench vector [--steps 1000] [--num-envs 64] [--num-maps 256] [--repeat 3]
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.bench import Log, check_int, timing

__all__ = ["run", "TARGETS"]

#: ``(case, metric, least)``: the targets the figures are held to
TARGETS = (("FuzzyNav-v0", "steps_per_s", 200_000.0), ("FuzzyNav-v0", "ratio", 10.0),
           ("FuzzyNav-Random-v0", "steps_per_s", 100_000.0))


def _make(env_id: str, n: int, mode: str, kwargs: dict[str, Any]):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **kwargs)


def _visit_every_map(venv, num_maps: int, seed: int) -> int:
    """Reset the native vector env until its sub-envs have drawn each of the ``num_maps`` maps
    (each built once, then in the shared cache); the resets it took."""
    env, seen, resets = venv.unwrapped, set(), 0
    venv.reset(seed=seed)
    while len(seen) < num_maps:
        seen.update(env.sub_env(k).map_seed for k in range(env.num_envs))
        venv.reset()
        resets += 1
    return resets


def _timed(venv, actions: np.ndarray, seed: int) -> tuple[float, float, int]:
    """Wall and CPU seconds (this process) for ``len(actions)`` vector steps after a reset,
    and the episodes that ended."""
    venv.reset(seed=seed)
    ends = 0
    step = venv.step
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        ends += int(np.count_nonzero(terminated | truncated))
    return time.perf_counter() - t0, time.process_time() - c0, ends


def _case(env_id: str, kwargs: dict[str, Any], n: int, steps: int, sync_steps: int,
          repeat: int, seed: int, log: Log) -> dict[str, Any]:
    native, sync = _make(env_id, n, "vector_entry_point", kwargs), _make(env_id, n, "sync",
                                                                          kwargs)
    try:
        if "num_maps" in kwargs:
            log(f"{env_id}: every one of {kwargs['num_maps']} maps built first "
                f"({_visit_every_map(native, kwargs['num_maps'], seed)} resets of {n})")
        actions = np.random.default_rng(seed).uniform(
            -1.0, 1.0, (steps, n, 2)).astype(np.float32)
        for venv in (native, sync):  # warm: compiled kernels, caches
            _timed(venv, actions[:20], seed)
        native_runs, sync_runs, native_cpu, sync_cpu, ends = [], [], [], [], 0
        for _ in range(repeat):
            wall, cpu, ends = _timed(native, actions, seed)
            native_runs.append(wall)
            native_cpu.append(cpu)
            wall, cpu, _ = _timed(sync, actions[:sync_steps], seed)
            sync_runs.append(wall)
            sync_cpu.append(cpu)
    finally:
        native.close()
        sync.close()
    fast = timing(steps * n, native_runs, ends=ends)
    slow = timing(sync_steps * n, sync_runs)
    fast["cpu_steps_per_s"] = steps * n / float(np.median(native_cpu))
    slow["cpu_steps_per_s"] = sync_steps * n / float(np.median(sync_cpu))
    return {"case": env_id, "kwargs": kwargs, "num_envs": n, "native": fast, "sync": slow,
            "steps_per_s": fast["steps_per_s"], "cpu_steps_per_s": fast["cpu_steps_per_s"],
            "ratio": fast["steps_per_s"] / slow["steps_per_s"]}


def run(*, steps: int = 1000, num_envs: int = 64, num_maps: int = 256, repeat: int = 3,
        seed: int = 0, log: Log = print) -> dict[str, Any]:
    """Both cases: ``steps`` timed vector steps of ``num_envs`` robots (the sync runs a fifth
    of them), ``repeat`` interleaved runs each; returns the figures and each target's pass or
    miss (``benchmark``, ``machine``, ``results``, ``targets``)."""
    steps = check_int("steps", steps)
    num_envs = check_int("num_envs", num_envs)
    num_maps = check_int("num_maps", num_maps)
    repeat = check_int("repeat", repeat)
    seed = check_int("seed", seed, least=0)
    sync_steps = max(1, steps // 5)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    log(f"native vector env, random actions, {num_envs} sub-envs, one process, resets "
        f"included ({steps} vector steps per run, sync {sync_steps}; median of {repeat}); "
        f"python {platform.python_version()}, {os.cpu_count()} CPUs, load {load}")
    log(f"{'case':20s} {'native steps/s':>15s} {'(CPU time)':>11s} {'sync steps/s':>13s} "
        f"{'ratio':>7s} {'ends':>6s}")
    results = []
    for env_id, kwargs in (("FuzzyNav-v0", {}), ("FuzzyNav-Random-v0", {"num_maps": num_maps})):
        r = _case(env_id, kwargs, num_envs, steps, sync_steps, repeat, seed, log)
        results.append(r)
        log(f"{env_id:20s} {r['steps_per_s']:15.0f} {r['cpu_steps_per_s']:11.0f} "
            f"{r['sync']['steps_per_s']:13.0f} {r['ratio']:6.1f}x {r['native']['ends']:6d}")
    targets = []
    for case, metric, least in TARGETS:
        got = next(r[metric] for r in results if r["case"] == case)
        targets.append({"case": case, "metric": metric, "measured": got, "target": least,
                        "met": got >= least})
        log(f"target {case} {metric} >= {least:g}: {got:.1f} "
            f"{'met' if got >= least else 'missed'}")
    return {"benchmark": "vector", "machine": {"python": platform.python_version(),
                                               "cpus": os.cpu_count(), "load": load},
            "results": results, "targets": targets}
