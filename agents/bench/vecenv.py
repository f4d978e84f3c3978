"""SB3 PPO's env steps/s on the native vector env (:class:`agents.vec_env.FuzzyNavVecEnv`)
against ``SubprocVecEnv``, the same number of envs, in one run.

PPO as ``fuzzy-gym train`` runs it (``configs/agents/ppo.yml``, ``VecNormalize``) on
``FuzzyNav-v0``, the residual on top by default; each case trains ``steps`` env steps (two
rollouts by default) and reports the env steps/s of the whole run (rollouts and updates) and
of the rollouts alone (the time between SB3's rollout start and end: the policy's forward
passes and the env steps). This process runs one torch thread (as the evaluation's workers
do), so the learner does not fight the envs' processes for the cores.

    fuzzy-gym bench vecenv [--steps N] [--n-envs 16] [--on-top residual]
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

from agents.bench import BenchError, Log, check_int
from agents.evaluate import init_worker
from agents.train import build_vec_env, make_model, package_versions, resolve_config
from fuzzy_gym.kernels import warm_up

__all__ = ["run", "TARGET"]

#: the native vector env's PPO env steps/s over SubprocVecEnv's, the same N
TARGET = 2.0


def _rollout_timer():
    """An SB3 callback summing the seconds of the rollouts (``seconds``)."""
    from stable_baselines3.common.callbacks import BaseCallback  # torch: deferred

    class RolloutTimer(BaseCallback):
        def __init__(self):
            super().__init__()
            self.seconds, self._t0 = 0.0, 0.0

        def _on_rollout_start(self) -> None:
            self._t0 = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.seconds += time.perf_counter() - self._t0

        def _on_step(self) -> bool:
            return True

    return RolloutTimer()


def learn_timed(cfg: dict[str, Any], n_envs: int, kind: str,
                callback) -> tuple[Any, float, float]:
    """PPO on ``n_envs`` envs of ``kind`` (``VecNormalize`` where ``cfg`` asks for it), trained
    for ``cfg["timesteps"]`` with ``callback``: the model and ``time.perf_counter()`` when
    ``learn`` began and when it ended."""
    from stable_baselines3.common.vec_env import VecNormalize  # torch: deferred

    venv = build_vec_env(cfg, n_envs, cfg["seed"], kind)
    try:
        if cfg["normalize"]:
            venv = VecNormalize(venv, gamma=cfg["hyperparams"].get("gamma", 0.99),
                                **cfg["normalize"])
        model = make_model(cfg, venv)
        t0 = time.perf_counter()
        model.learn(total_timesteps=cfg["timesteps"], callback=callback)
        return model, t0, time.perf_counter()
    finally:
        venv.close()


def _case(kind: str, n_envs: int, on_top: str, steps: int | None) -> dict[str, Any]:
    """One PPO run on ``kind`` (``native`` or ``subproc``) envs: its figures."""
    kw = {"on_top": on_top, "n_envs": n_envs, "eval_freq": 0}
    if steps is None:  # two rollouts
        steps = 2 * resolve_config("ppo", "FuzzyNav-v0", **kw)["hyperparams"]["n_steps"] * n_envs
    cfg = resolve_config("ppo", "FuzzyNav-v0", timesteps=steps, **kw)
    timer = _rollout_timer()
    model, t0, t1 = learn_timed(cfg, n_envs, kind, timer)
    seconds = t1 - t0
    n = int(model.num_timesteps)
    return {"vec_env": kind, "n_envs": n_envs, "on_top": on_top, "env_steps": n,
            "seconds": seconds, "steps_per_s": n / seconds,
            "rollout_seconds": timer.seconds, "rollout_steps_per_s": n / timer.seconds}


def run(*, steps: int | None = None, n_envs: int = 16, on_top: str = "residual",
        log: Log = print) -> dict[str, Any]:
    """PPO on ``n_envs`` envs of the native vector env and of ``SubprocVecEnv``, ``steps`` env
    steps each (default: two rollouts); returns the figures."""
    n_envs = check_int("n_envs", n_envs)
    steps = None if steps is None else check_int("steps", steps)
    if on_top not in ("none", "residual"):
        raise BenchError(f"on_top: expected none or residual, got {on_top!r:.40}")
    warm_up()
    init_worker()  # one torch thread in this process, as in each SubprocVecEnv worker
    v = package_versions()
    log(f"PPO on FuzzyNav-v0 (on top: {on_top}), {n_envs} envs: FuzzyNavVecEnv against "
        f"SubprocVecEnv; {os.cpu_count()} CPUs, {platform.machine()}, torch {v.get('torch')}")
    log(f"{'vec env':10s} {'env steps':>10s} {'seconds':>8s} {'steps/s':>9s} "
        f"{'rollouts':>9s}")
    results = {}
    for kind in ("native", "subproc"):
        r = results[kind] = _case(kind, n_envs, on_top, steps)
        log(f"{kind:10s} {r['env_steps']:10d} {r['seconds']:8.1f} {r['steps_per_s']:9.0f} "
            f"{r['rollout_steps_per_s']:9.0f}")
    ratio = results["native"]["steps_per_s"] / results["subproc"]["steps_per_s"]
    rollouts = (results["native"]["rollout_steps_per_s"]
                / results["subproc"]["rollout_steps_per_s"])
    log(f"native over subproc: {ratio:.2f}x (rollouts alone {rollouts:.2f}x); target >= "
        f"{TARGET:.0f}x: {'met' if ratio >= TARGET else 'missed'}")
    return {"benchmark": "vecenv", "results": list(results.values()), "ratio": ratio,
            "rollout_ratio": rollouts, "target": TARGET, "met": ratio >= TARGET,
            "versions": v, "machine": {"platform": platform.platform(),
                                       "cpus": os.cpu_count(), "load": os.getloadavg()[0]}}
