"""The batched residual's throughput: N planner commands with the safety rules in one call.

The native vector env of ``FuzzyNav-Random-v0`` (``num_maps`` maps, every one built before
timing) with N sub-envs steps with random residuals through
:class:`fuzzy_gym.vector_wrappers.VectorFuzzyActionWrapper`; at each state the timed cases
run on the same robots, interleaved:

- ``batched``: :meth:`fuzzy_gym.batched_follower.BatchedFollower.residual` (the planners kept
  in step with the maps, the state read, one compiled call: the planner's command, its nearest
  surfaces, the sum and the safety rules of version 2 with the braking envelope, for all N);
- ``kernel``: its compiled call alone (:func:`fuzzy_gym.batched_follower.residual_batch`);
- ``single``: the N single followers' one-call steps in a Python loop (what N
  ``FuzzyActionWrapper``\\ s run), on the same states, with the same commands (checked).

Rows per second (a row: one sub-env's command) count: at each state each case runs ``repeat``
times, interleaved (each first in turn), its fastest counts (a loaded machine's preemptions
fall out), and the figure is the rows over the sum of those. ``after_step`` is the batched
call the first time at each state, right after the vector env's step, as training makes it
(the tables of N maps come back into the cache).

    fuzzy-gym bench residual [--steps 300] [--num-envs 64] [--num-maps 64] [--repeat 3]
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import fuzzy_gym  # noqa: F401  (registers the ids)
from agents.bench import Log, check_int
from fuzzy_gym.follower import PlannerFollower
from fuzzy_gym.kernels import warm_up
from fuzzy_gym.vector_wrappers import VectorFuzzyActionWrapper

__all__ = ["run", "TARGET"]

#: the batched residual's target, rows (sub-env commands) per second at N = 64
TARGET = 100_000.0


def _states(steps: int, num_envs: int, num_maps: int, seed: int):
    """The wrapper over the native vector env, every map built, and ``steps`` states reached by
    random residuals (a generator: the robots stand at each state when it yields)."""
    venv = VectorFuzzyActionWrapper(
        gym.make_vec("FuzzyNav-Random-v0", num_envs=num_envs,
                     vectorization_mode="vector_entry_point", num_maps=num_maps),
        scale=0.5)
    native = venv.env.unwrapped
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    seen: set = set()
    while len(seen) < num_maps:  # every map's planner built (the sub-envs share one cache)
        venv.step(rng.uniform(-1, 1, (num_envs, 2)))
        seen.update(native.sub_env(k).map_seed for k in range(num_envs))
        venv.reset()
    for _ in range(steps):
        venv.step(rng.uniform(-1, 1, (num_envs, 2)))
        yield venv, native, rng.uniform(-1, 1, (num_envs, 2))


def _cases(venv, native, followers: list, actions: np.ndarray, scale: float) -> dict:
    """The cases' callables at the current state (nothing committed, so each repeats exactly)."""
    batch = venv.batch
    live = ~venv._autoreset
    batch.residual(actions, scale, commit=False, live=live)  # the rows in step, the state read
    n = batch.num_envs
    sent = np.zeros((n, 2), np.float32)
    flags = np.zeros(n, bool), np.zeros(n, bool)
    hot = batch._inside(live)
    args = (batch.tables, batch.segments, batch.offsets, batch.poses, batch.motor,
            np.ascontiguousarray(actions, dtype=np.float64), scale, batch.dyn, batch.held,
            batch.rules, hot, False, batch.command, sent, batch.r, batch.alpha, *flags,
            batch.nearest)
    kernel = batch._residual_call
    rows = np.flatnonzero(live).tolist()
    for k in rows:  # the single followers read each sub-env's own state
        native.sub_env(k)
        followers[k]._held_turn = float(batch.held[k])
    pairs = [(followers[k], *map(float, actions[k])) for k in rows]

    def single() -> list:
        return [f._residual_step(a0, a1, scale, False)[0] for f, a0, a1 in pairs]

    return {"batched": lambda: batch.residual(actions, scale, commit=False, live=live)[0],
            "kernel": lambda: kernel(*args), "single": single}, rows


def run(*, steps: int = 300, num_envs: int = 64, num_maps: int = 64, repeat: int = 3,
        seed: int = 0, log: Log = print) -> dict[str, Any]:
    """The batched residual against its kernel alone and N single followers, ``steps`` states
    of ``num_envs`` sub-envs on ``num_maps`` maps; returns the figures."""
    steps, num_envs = check_int("steps", steps), check_int("num_envs", num_envs)
    num_maps, repeat = check_int("num_maps", num_maps), check_int("repeat", repeat)
    seed = check_int("seed", seed, least=0)
    warm_up()
    log(f"batched residual (planner + safety rules v2), FuzzyNav-Random-v0 num_maps={num_maps}, "
        f"N={num_envs}, {steps} states; {os.cpu_count()} CPUs, {platform.machine()}")
    totals = {"batched": 0.0, "kernel": 0.0, "single": 0.0, "after_step": 0.0}
    rows_total, identical, followers = 0, True, None
    for t, (venv, native, actions) in enumerate(_states(steps, num_envs, num_maps, seed)):
        if followers is None:
            followers = [PlannerFollower(e) for e in native.envs]
        cases, rows = _cases(venv, native, followers, actions, venv.scale)
        rows_total += len(rows)
        t0 = time.perf_counter()  # the first call at this state, as a training step makes it
        batched = cases["batched"]()
        totals["after_step"] += time.perf_counter() - t0
        best = dict.fromkeys(cases, np.inf)
        names = list(cases)
        for r in range(repeat):  # each case first as often as the others
            k = (t + r) % len(names)
            for name in names[k:] + names[:k]:
                t0 = time.perf_counter()
                out = cases[name]()
                best[name] = min(best[name], time.perf_counter() - t0)
                if name == "single":
                    identical &= bool(np.array_equal(np.array(out).reshape(-1, 2),
                                                     batched[rows]))
        for name, seconds in best.items():
            totals[name] += seconds
    results = {}
    for name, best in totals.items():
        results[name] = {"seconds": best, "rows_per_s": rows_total / best,
                         "us_per_row": 1e6 * best / rows_total}
        log(f"{name:10s} {results[name]['rows_per_s']:12,.0f} rows/s "
            f"{results[name]['us_per_row']:7.2f} us/row")
    ratio = results["single"]["seconds"] / results["batched"]["seconds"]
    share = results["kernel"]["seconds"] / results["batched"]["seconds"]
    met = results["batched"]["rows_per_s"] >= TARGET
    log(f"batched over single followers: {ratio:.2f}x; the compiled call is {share:.0%} of the "
        f"batched step; commands identical: {identical}; target >= {TARGET:,.0f} rows/s: "
        f"{'met' if met else 'missed'}")
    return {"benchmark": "residual", "num_envs": num_envs, "num_maps": num_maps,
            "states": steps, "rows": rows_total, "results": results,
            "batched_over_single": ratio, "kernel_share": share, "identical": identical,
            "target_rows_per_s": TARGET, "met": met,
            "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                        "load": os.getloadavg()[0]}}
