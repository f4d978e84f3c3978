"""Training throughput: env steps/s of SB3 PPO training with 4 envs, pure and residual.

PPO (``configs/agents/ppo.yml``) on ``FuzzyNav-v0`` with ``SubprocVecEnv`` workers, rollouts
and updates included, no evaluation; the residual case runs the fuzzy planner in every env
step (``FuzzyActionWrapper``). This process runs one torch thread (as the evaluation's workers
and ``fuzzy-gym bench vecenv`` do), so that the learner does not fight the envs' processes for
the cores: with torch's default of a thread per core, its idle threads spin while the workers
step, and on a loaded machine a run slows by an order of magnitude.

Each case reports the steps/s of the whole run and, warm, from the end of the first rollout to
the end of the last (``warm_steps_per_s``, as many updates as rollouts: each worker process
has by then loaded its compiled kernels from numba's cache and built its planner, a second or
two of CPU that a run pays once, whatever its length; two rollouts at least, ``--steps``
8192 gives four); the residual / pure ratio is the warm one, the whole run's beside it.

    fuzzy-gym bench train --steps 8192 [--n-envs 4] [--json PATH]
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

from agents.bench import Log, check_int
from agents.bench.vecenv import learn_timed
from agents.evaluate import init_worker
from agents.train import package_versions, resolve_config
from fuzzy_gym.kernels import warm_up

__all__ = ["run"]


def _rollout_clock():
    """An SB3 callback noting the time and the env steps at the end of each rollout."""
    from stable_baselines3.common.callbacks import BaseCallback  # torch: deferred

    class RolloutClock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.ends: list[tuple[float, int]] = []

        def _on_rollout_end(self) -> None:
            self.ends.append((time.perf_counter(), int(self.model.num_timesteps)))

        def _on_step(self) -> bool:
            return True

    return RolloutClock()


def _case(on_top: str, n_envs: int, steps: int) -> dict[str, Any]:
    """One PPO run, ``on_top`` ``none`` or ``residual``: its figures."""
    cfg = resolve_config("ppo", "FuzzyNav-v0", on_top=on_top, n_envs=n_envs, timesteps=steps,
                         eval_freq=0)
    clock = _rollout_clock()
    model, t0, t1 = learn_timed(cfg, n_envs, "subproc", clock)
    n = int(model.num_timesteps)
    first_t, first_n = clock.ends[0] if clock.ends else (t1, n)
    # from the end of the first rollout to the end of the last: as many updates as rollouts
    last_t, last_n = clock.ends[-1] if clock.ends else (t1, n)
    warm = (last_n - first_n) / (last_t - first_t) if last_n > first_n else None
    return {"on_top": on_top, "n_envs": n_envs, "env_steps": n, "seconds": t1 - t0,
            "steps_per_s": n / (t1 - t0), "first_rollout_s": first_t - t0,
            "warm_steps_per_s": warm}


def run(*, steps: int = 8192, n_envs: int = 4, log: Log = print) -> dict[str, Any]:
    """PPO training, pure and residual, ``steps`` env steps each over ``n_envs`` envs; returns
    the figures (``benchmark``, one ``results`` row per case, ``ratio``: the warm residual /
    pure, ``whole_run_ratio``, the package ``versions``). The kernels are compiled first (here,
    into numba's cache), so the env processes load them."""
    steps = check_int("steps", steps)
    n_envs = check_int("n_envs", n_envs)
    warm_up()
    init_worker()  # one torch thread in this process (module doc)
    v = package_versions()
    log(f"PPO training throughput on FuzzyNav-v0, {n_envs} envs (SubprocVecEnv), "
        f"{steps} env steps per case, one torch thread")
    log(f"python {v['python']}, torch {v.get('torch')}, stable_baselines3 "
        f"{v.get('stable_baselines3')}, {os.cpu_count()} CPUs, {platform.machine()}")
    log(f"{'case':12s} {'env steps':>10s} {'seconds':>8s} {'steps/s':>8s} {'warm':>8s} "
        f"{'1st rollout s':>14s}")
    results = []
    for mode in ("none", "residual"):
        r = _case(mode, n_envs, steps)
        results.append(r)
        warm = "-" if r["warm_steps_per_s"] is None else f"{r['warm_steps_per_s']:.0f}"
        log(f"{('pure' if mode == 'none' else mode):12s} {r['env_steps']:10d} "
            f"{r['seconds']:8.1f} {r['steps_per_s']:8.0f} {warm:>8s} "
            f"{r['first_rollout_s']:14.1f}")
    pure, res = results
    whole = res["steps_per_s"] / pure["steps_per_s"]
    ratio = (res["warm_steps_per_s"] / pure["warm_steps_per_s"]
             if res["warm_steps_per_s"] and pure["warm_steps_per_s"] else None)
    log(f"residual / pure: {'-' if ratio is None else f'{ratio:.2f}'} warm (from the end of "
        f"the first rollout), {whole:.2f} over the whole run")
    return {"benchmark": "train", "results": results, "ratio": ratio,
            "whole_run_ratio": whole, "versions": v,
            "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
