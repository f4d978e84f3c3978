"""The evaluation harness: agents x scenarios x episodes -> per-episode metrics and a summary.

``evaluate(["u_trap"], ["apf", "oracle"], episodes=3, seed=0)`` returns
``{"episodes": [...], "summary": {...}}`` with only JSON-native values (no
NaN: undefined numbers are ``None``). Episode ``i`` of every (scenario, agent)
pair uses seed ``seed + i`` for both ``env.reset`` and ``agent.reset``, so
agents are compared on the same starts. Each episode runs in a fresh env with
a fresh agent, so results do not depend on the order or on the number of
worker processes (``workers``); only ``planner_us_per_step`` is a timing.

Episode fields (a contract: docs/design.md, "Command line and JSON fields"):

=====================  ==================================================================
scenario, agent, seed  scenario name, agent name, episode seed
success                reached the goal (``info["is_success"]`` at the end)
collision              at least one step with contact (``collisions`` counts them)
timeout                truncated by the time limit without reaching the goal
steps, time_s          env steps taken; simulated seconds (``steps * dt``)
path_length            metres driven (polyline through the poses, start included)
optimal_length         oracle shortest path from the start pose, metres (``None``: none)
path_ratio             ``path_length / optimal_length`` (``None`` if undefined)
spl                    success weighted by path length (Anderson et al. 2018)
min_clearance          smallest ``info["clearance"]`` over the episode, metres
mean_abs_turn_rate     mean ``|omega|``, rad/s
jerk                   mean squared jerk of the position, (m/s^3)^2
planner_us_per_step    wall time of ``agent.predict`` per step, microseconds (the kernels'
                       compilation left out: :func:`run_episode` warms them up first for the
                       agents that drive the fuzzy planner)
return                 sum of rewards
obstacles_added        obstacles the agent's map gained during the episode: with
                       ``knowledge="seen"`` those its lidar hit (the walls excepted), else those
                       scenario events added; ``None`` for a map without events in full mode
replan_ms_max          the longest ``agent.predict`` on a step after the agent's map changed
                       (its update to the new map), milliseconds; ``None`` for agents that do
                       not read the map (``uses_map``) or when nothing changed
knowledge              ``"full"`` or ``"seen"`` for agents that read the map, else ``None``
=====================  ==================================================================

For a scenario with events, ``optimal_length`` is that of the initial map from the start
(no agent knows the events in advance), so ``path_ratio`` includes the detours they force.

=====================  ==================================================================
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from agents import metrics
from agents.base import KNOWLEDGE
from agents.fuzzy_policy import FuzzyPolicy
from agents.oracle import optimal_length
from agents.registry import AgentError, agent_reads_map, make_agent, sb3_training_env
from fuzzy_gym.envs.nav_env import FuzzyNavEnv
from fuzzy_gym.files import shown
from fuzzy_gym.kernels import warm_up
from fuzzy_gym.scenario import Scenario, load_scenario

__all__ = ["run_episode", "evaluate", "jsonable", "make_env", "init_worker", "THREAD_VARS",
           "check_unique_names", "summarize", "format_table", "EPISODE_FIELDS"]

EPISODE_FIELDS = (
    "scenario",
    "agent",
    "seed",
    "episode",
    "success",
    "collision",
    "timeout",
    "steps",
    "time_s",
    "path_length",
    "optimal_length",
    "path_ratio",
    "spl",
    "min_clearance",
    "mean_abs_turn_rate",
    "jerk",
    "collisions",
    "return",
    "planner_us_per_step",
    "obstacles_added",
    "replan_ms_max",
    "knowledge",
)
TIMING_FIELDS = ("planner_us_per_step", "replan_ms_max")
#: thread-count variables set to 1 in worker processes (one BLAS/OpenMP thread each)
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def run_episode(env: Any, agent: Any, seed: int, keep_trajectory: bool = False) -> dict[str, Any]:
    """Run one episode of ``agent`` in ``env`` from ``env.reset(seed=seed)``; its metrics as a dict.

    ``agent`` is a :class:`agents.base.ScriptedPolicy` (or any object with
    ``reset(seed)`` and SB3's ``predict``). With ``keep_trajectory`` the dict
    also holds ``"trajectory"``: the ``(T, 2)`` positions (not JSON). For an agent that drives
    the fuzzy planner the package's kernels are compiled (or loaded from numba's cache) first,
    so ``planner_us_per_step`` leaves compilation out (:func:`fuzzy_gym.kernels.warm_up`;
    nothing to do once a process has run them).
    """
    if _drives_the_planner(agent):
        warm_up()
    obs, info = env.reset(seed=int(seed))
    u = env.unwrapped
    if hasattr(agent, "reset"):
        agent.reset(seed=int(seed))
    pose = np.array(u.robot_pose, dtype=float)
    opt = optimal_length(u.scenario, start=pose[:2], obstacles=list(u.obstacles))
    known = getattr(agent, "known_obstacles", None) if getattr(agent, "uses_map", False) else None
    n_start = len(u.obstacles)
    run = _rollout(env, agent, obs, info, pose, known)
    seen = known is not None and getattr(agent, "knowledge", "full") == "seen"
    record = _episode_record(u, agent, seed, run, opt, n_start, known, seen)
    if keep_trajectory:
        record["trajectory"] = run.trajectory
        record["discoveries"] = agent.discoveries if seen else []
    return record


def _drives_the_planner(agent: Any) -> bool:
    """Whether ``agent``'s ``predict`` calls the fuzzy planner's kernels: the fuzzy agent, or a
    model acting on top of it."""
    return isinstance(agent, FuzzyPolicy) or isinstance(getattr(agent, "fuzzy", None), FuzzyPolicy)


@dataclasses.dataclass
class _Rollout:
    """What one episode's loop saw, for its record (:func:`_episode_record`)."""

    trajectory: np.ndarray  # (T, 2) positions, the start included
    omegas: list[float]
    clearances: list[float]
    collisions: int
    ret: float
    predict_ns: int
    steps: int
    replan_ns: int | None
    info: dict[str, Any]  # the last step's (the reset's if none)
    timeout: bool


def _rollout(env: Any, agent: Any, obs: Any, info: dict[str, Any], pose: np.ndarray,
             known: Callable[[], Any] | None) -> _Rollout:
    """Step ``agent`` in ``env`` from ``obs`` until the episode ends, timing ``predict``."""
    u = env.unwrapped
    positions = [pose[:2].copy()]
    omegas: list[float] = []
    clearances = [info["clearance"]] if "clearance" in info else []
    collisions = 0
    ret = 0.0
    predict_ns = 0
    steps = 0

    # what the agent plans with (the env's map for agents that do not read it)
    def map_size() -> int:
        return len(known()) if known is not None else len(u.obstacles)

    n_seen = 0 if getattr(agent, "knowledge", "full") == "seen" else map_size()
    replan_ns: int | None = None
    terminated = truncated = False
    hard_cap = (
        10 * int(u.scenario.max_steps) + 1000
    )  # the env truncates itself; this only guards a bug
    while not (terminated or truncated) and steps < hard_cap:
        t0 = time.perf_counter_ns()
        action, _ = agent.predict(obs, deterministic=True)
        spent = time.perf_counter_ns() - t0
        predict_ns += spent
        now = map_size()
        if steps > 0 and now != n_seen:  # the map changed since the last predict: this one updated
            replan_ns = spent if replan_ns is None else max(replan_ns, spent)
        n_seen = now
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        ret += float(reward)
        positions.append(np.array(u.robot_pose[:2], dtype=float))
        omegas.append(float(u.robot_velocity[1]))
        if "clearance" in info:
            clearances.append(float(info["clearance"]))
        collisions += int(bool(info.get("collision", False)))
    timeout = bool(truncated or steps >= hard_cap) and not bool(terminated)
    return _Rollout(np.asarray(positions), omegas, clearances, collisions, ret, predict_ns, steps,
                    replan_ns, info, timeout)


def _episode_record(u: Any, agent: Any, seed: int, run: _Rollout, opt: float | None,
                    n_start: int, known: Callable[[], Any] | None, seen: bool) -> dict[str, Any]:
    """The episode's fields (module doc) from its rollout and the optimal length ``opt``."""
    scenario = u.scenario
    success = bool(run.info.get("is_success", False))
    traj, steps = run.trajectory, run.steps
    length = metrics.path_length(traj)
    dt = float(u.dt)
    return {
        "scenario": str(scenario.name),
        "agent": str(getattr(agent, "name", type(agent).__name__)),
        "seed": int(seed),
        "success": success,
        "collision": run.collisions > 0,
        "timeout": run.timeout,
        "steps": int(steps),
        "time_s": metrics.time_s(steps, dt),
        "path_length": length,
        "optimal_length": _num(opt),
        "path_ratio": metrics.path_ratio(length, opt),
        "spl": metrics.spl(success, opt, length),
        "min_clearance": _num(metrics.min_clearance(run.clearances)),
        "mean_abs_turn_rate": metrics.mean_abs_turn_rate(run.omegas),
        "jerk": _num(metrics.jerk(traj, dt)),
        "collisions": int(run.collisions),
        "return": _num(run.ret),
        "planner_us_per_step": run.predict_ns / 1e3 / max(steps, 1),
        "obstacles_added": (len(agent.discoveries) if seen
                            else len(u.obstacles) - n_start
                            if scenario.events or len(u.obstacles) != n_start
                            else None),
        "replan_ms_max": (run.replan_ns / 1e6 if run.replan_ns is not None and known is not None
                          else None),
        "knowledge": getattr(agent, "knowledge", None) if known is not None else None,
    }


def jsonable(x: Any) -> Any:
    """The episode JSON's encoding: a Python-native copy (numpy scalars to int/float/bool,
    NaN/inf to None, tuples to lists), so ``json.dumps(..., allow_nan=False)`` takes it."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    return x



# --- tasks and workers ---------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Task:
    scenario: Scenario
    agent: str
    seed: int
    episode: int
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    agent_kwargs: tuple[tuple[str, Any], ...] = ()
    keep_trajectory: bool = False


def make_env(scenario: Scenario, env_kwargs: Mapping[str, Any]):
    """The bare env an evaluation episode runs in (no Gymnasium wrappers: the harness checks
    actions itself)."""
    return FuzzyNavEnv(scenario=scenario, **dict(env_kwargs))


def _run_task(task: _Task) -> dict[str, Any]:
    env = make_env(task.scenario, dict(task.env_kwargs))
    try:
        agent = make_agent(task.agent, env, **dict(task.agent_kwargs))
        record = run_episode(env, agent, task.seed, keep_trajectory=task.keep_trajectory)
    finally:
        env.close()
    record["agent"] = task.agent
    record["episode"] = task.episode
    return record


def init_worker() -> None:
    """Initialise a worker process: one BLAS/OpenMP thread and one torch thread, so that
    ``workers`` processes do not fight over the cores."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:
        import torch  # optional (the rl extra), and it loads in seconds

        torch.set_num_threads(1)
    except ImportError:
        pass


class _Progress:
    """tqdm when installed (and stderr is a terminal), else a plain counter on a terminal."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done = total, 0
        self.bar = None
        self.enabled = enabled and sys.stderr.isatty()
        if enabled:
            try:
                from tqdm import tqdm  # optional: a plain counter without it

                self.bar = tqdm(
                    total=total, desc="episodes", unit="ep", file=sys.stderr, disable=None
                )
            except ImportError:
                self.bar = None

    def update(self, text: str = "") -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(1)
        elif self.enabled:
            print(f"\r{self.done}/{self.total} {text}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


def check_unique_names(scenarios: Sequence[Scenario]) -> None:
    """Refuse two scenarios of one name: the results are keyed by the scenario's name, so their
    episodes would be pooled into one row and could not be told apart (``ValueError``)."""
    first: dict[str, Scenario] = {}
    for s in scenarios:
        if s.name in first:
            where = [str(x.source) if x.source else "a dict" for x in (first[s.name], s)]
            how = (f"{where[0]} given twice" if where[0] == where[1]
                   else f"{where[0]} and {where[1]}")
            raise ValueError(f"scenarios: two are named {s.name!r} ({how}); "
                             "names must be unique in one run")
        first[s.name] = s


def evaluate(
    scenarios: Iterable[Scenario | str | os.PathLike | Mapping],
    agents: Sequence[str],
    episodes: int = 1,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
    agent_kwargs: Mapping[str, Mapping[str, Any]] | None = None,
    max_steps: int | None = None,
    keep_trajectories: bool = False,
    knowledge: str = "full",
) -> dict[str, Any]:
    """Every agent on every scenario for ``episodes`` episodes (seeds ``seed + i``).

    Parameters
    ----------
    scenarios : scenarios (paths, bundled names, dicts or ``Scenario`` objects).
    agents : agent names for :func:`agents.registry.make_agent`.
    episodes : episodes per (scenario, agent) pair, >= 1.
    workers : processes (``spawn`` context, one BLAS/torch thread each); the
        results equal those of one worker apart from ``planner_us_per_step``.
    env_kwargs : passed to ``FuzzyNavEnv`` (e.g. ``collision="ignore"``).
    agent_kwargs : ``{agent_name: {param: value}}`` for the agents' constructors.
    max_steps : overrides every scenario's ``max_steps``.
    keep_trajectories : also return ``"trajectories"``, the ``(T, 2)`` arrays
        of the episodes in order, and ``"discoveries"`` (seen mode: where each obstacle
        became known; not JSON, used for plots).
    knowledge : ``"full"`` (every obstacle present now) or ``"seen"`` (those the lidar has hit)
        for the agents that read the map (:func:`agents.registry.agent_reads_map`).

    Episodes come back ordered by scenario, then agent, then episode index.
    """
    _check_counts(episodes, workers, knowledge)
    scen = _load_scenarios(scenarios, max_steps)
    check_trained_maps(agents, scen)
    tasks = _tasks(scen, agents, episodes, seed, env_kwargs, agent_kwargs, knowledge,
                   keep_trajectories)
    records = _run_tasks(tasks, workers, progress)
    trajectories = [r.pop("trajectory", None) for r in records]
    discoveries = [r.pop("discoveries", []) for r in records]
    ordered = [{k: r[k] for k in EPISODE_FIELDS if k in r} for r in records]
    out: dict[str, Any] = {"episodes": ordered, "summary": summarize(ordered, agents)}
    if keep_trajectories:
        out["trajectories"] = trajectories
        out["discoveries"] = discoveries
    return out


def check_trained_maps(agents: Sequence[str], scenarios: Sequence[Scenario]) -> None:
    """Refuse an ``sb3:`` model on maps it trained on (:class:`agents.registry.AgentError`, one
    line): maps of its random-map training range, the same maps by seed and generator
    parameters (:func:`agents.seed_ranges.trained_on`). A model trained on one fixed scenario
    and evaluated on it is said (:class:`agents.caveats.TableWarning`), not refused: training on
    one map and scoring it there is a single-task benchmark, and :func:`agents.compare.compare`
    scores such a model on its own suite."""
    import warnings

    from agents.caveats import TableWarning
    from agents.seed_ranges import describe, trained_on, training_maps

    for name in dict.fromkeys(a for a in agents if a.startswith("sb3:")):
        trained = sb3_training_env(name[4:])
        if trained is None:
            continue
        env_id, env_kwargs, recorded = trained
        try:
            train = training_maps(env_id, env_kwargs)
            if "seeds" in train and "scenario" not in train and recorded is None:
                _unrecorded(name, train, scenarios)
                continue
            drawn, fixed = trained_on(env_id, env_kwargs, scenarios, recorded or train)
        except (ValueError, KeyError, TypeError, gym_error()) as exc:  # ids or keywords unknown
            raise AgentError(f"{name}: config.yml: env_id, env_kwargs, train_maps: "
                             f"{type(exc).__name__}: {exc}") from None
        train = recorded or train
        shown_names = ", ".join((drawn or fixed)[:3]) + (
            f" and {len(drawn or fixed) - 3} more" if len(drawn or fixed) > 3 else "")
        if drawn:
            raise AgentError(
                f"{name}: trained on {len(drawn)} of the maps evaluated ({shown_names}: the "
                f"maps of {train['env_id']}, {describe(train)}, with the same generator "
                "parameters); evaluate it on maps outside its training range")
        if fixed:
            warnings.warn(TableWarning(
                f"{name}: trained on the scenario {train['scenario']}, evaluated on it "
                f"({shown_names}): those rows score the map it trained on"), stacklevel=2)


def gym_error() -> type[Exception]:
    """Gymnasium's error base class (an unknown id in a model's config.yml)."""
    import gymnasium

    return gymnasium.error.Error


def _unrecorded(name: str, train: Mapping[str, Any], scenarios: Sequence[Scenario]) -> None:
    """The caveat of a random-map model whose config.yml records no ``train_maps`` (an earlier
    version, whose random ids drew the maps of seeds 0, 1, ... as well): its training maps are
    not known, so generated maps evaluated may be among them."""
    import warnings

    from agents.caveats import TableWarning
    from agents.seed_ranges import generated_seed

    generated = [s.name for s in scenarios if generated_seed(s.name) is not None]
    if generated:
        warnings.warn(TableWarning(
            f"{name}: its config.yml records no train_maps (an earlier version's "
            f"{train['env_id']} drew maps of any seed, those of the generated suites "
            f"included): {len(generated)} generated maps evaluated may be maps it trained on"),
            stacklevel=3)


def _check_counts(episodes: int, workers: int, knowledge: str) -> None:
    """Refuse fewer than one episode or worker, and an unknown ``knowledge`` (``ValueError``)."""
    if int(episodes) < 1:
        raise ValueError(f"episodes: must be >= 1, got {shown(episodes)}")
    if int(workers) < 1:
        raise ValueError(f"workers: must be >= 1, got {shown(workers)}")
    if knowledge not in KNOWLEDGE:
        raise ValueError(f"knowledge: expected one of {', '.join(map(repr, KNOWLEDGE))}, "
                         f"got {knowledge!r}")


def _load_scenarios(scenarios: Iterable[Scenario | str | os.PathLike | Mapping],
                    max_steps: int | None) -> list[Scenario]:
    """The scenarios loaded, their names unique, with ``max_steps`` (when given) in each."""
    scen = [load_scenario(s) for s in scenarios]
    check_unique_names(scen)
    if max_steps is not None:
        if int(max_steps) < 1:
            raise ValueError(f"max_steps: must be >= 1, got {shown(max_steps)}")
        scen = [dataclasses.replace(s, max_steps=int(max_steps)) for s in scen]
    return scen


def _tasks(scen: list[Scenario], agents: Sequence[str], episodes: int, seed: int,
           env_kwargs: Mapping[str, Any] | None,
           agent_kwargs: Mapping[str, Mapping[str, Any]] | None, knowledge: str,
           keep_trajectories: bool) -> list[_Task]:
    """One task per scenario, agent and episode, in that order (seeds ``seed + i``)."""
    env_kw = tuple(sorted((env_kwargs or {}).items()))
    agent_kw = {a: {**({"knowledge": knowledge} if agent_reads_map(a) else {}),
                    **((agent_kwargs or {}).get(a) or {})}
                for a in agents}
    return [
        _Task(
            s,
            a,
            int(seed) + i,
            i,
            env_kw,
            tuple(sorted(agent_kw[a].items())),
            keep_trajectories,
        )
        for s in scen
        for a in agents
        for i in range(int(episodes))
    ]


def _run_tasks(tasks: list[_Task], workers: int, progress: bool) -> list[dict[str, Any]]:
    """The tasks' records, in order: here with one worker (or one task), else in a pool."""
    bar = _Progress(len(tasks), progress)
    records: list[dict[str, Any]] = []
    try:
        if int(workers) == 1 or len(tasks) == 1:
            for t in tasks:
                records.append(_run_task(t))
                bar.update(f"{t.agent}@{t.scenario.name}")
        else:
            records = _run_pool(tasks, min(int(workers), len(tasks)), bar.update)
    finally:
        bar.close()
    return records


def run_in_pool(fn: Callable[[Any], Any], items: list[Any], workers: int,
                on_done: Callable[[Any, Any], None] = lambda item, result: None) -> list[Any]:
    """``[fn(item) for item in items]`` in a pool of spawned processes, in order.

    Each worker runs numpy/BLAS and torch on one thread, so ``workers`` processes
    do not fight over the cores; ``on_done(item, result)`` is called as results arrive.
    """
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    os.environ.update({v: "1" for v in THREAD_VARS})  # inherited by the spawned workers
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=init_worker) as pool:
            futures = [pool.submit(fn, item) for item in items]
            out = []
            for item, f in zip(items, futures, strict=True):
                out.append(f.result())
                on_done(item, out[-1])
            return out
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _run_pool(
    tasks: list[_Task], workers: int, tick: Callable[[str], None]
) -> list[dict[str, Any]]:
    return run_in_pool(_run_task, tasks, workers, lambda t, _: tick(f"{t.agent}@{t.scenario.name}"))


# --- summary -------------------------------------------------------------------------------


def _mean(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(sum(xs) / len(xs)) if xs else None


def _stats(eps: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(eps)
    wins = [e for e in eps if e["success"]]
    ratios = [e["path_ratio"] for e in wins if e.get("path_ratio") is not None]
    return {
        "n": n,
        "success_rate": len(wins) / n if n else None,
        "collision_rate": sum(bool(e["collision"]) for e in eps) / n if n else None,
        "timeout_rate": sum(bool(e["timeout"]) for e in eps) / n if n else None,
        "path_ratio_median": float(statistics.median(ratios)) if ratios else None,
        "path_ratio_mean": _mean(ratios),
        "spl_mean": _mean([e.get("spl") for e in eps]),
        "min_clearance_min": min(
            (e["min_clearance"] for e in eps if e.get("min_clearance") is not None), default=None
        ),
        "steps_mean": _mean([e["steps"] for e in eps]),
        "planner_us_per_step_mean": _mean([e.get("planner_us_per_step") for e in eps]),
    }


def summarize(
    episodes: list[dict[str, Any]], agents: Sequence[str] | None = None
) -> dict[str, Any]:
    """Rates and means per agent (``per_agent``) and per agent and scenario
    (``per_agent_scenario``).

    Path ratios are over successful episodes only; the SPL mean over all.
    """
    order = list(dict.fromkeys([*(agents or []), *(e["agent"] for e in episodes)]))
    per_agent: dict[str, Any] = {}
    per_pair: dict[str, dict[str, Any]] = {}
    for a in order:
        mine = [e for e in episodes if e["agent"] == a]
        if not mine:
            continue
        per_agent[a] = _stats(mine)
        names = list(dict.fromkeys(e["scenario"] for e in mine))
        per_pair[a] = {s: _stats([e for e in mine if e["scenario"] == s]) for s in names}
    return {"per_agent": per_agent, "per_agent_scenario": per_pair}


def format_table(summary: Mapping[str, Any]) -> str:
    """A plain-text table of the summary: one row per agent and scenario, then the agent's total."""

    def pct(x):
        return "-" if x is None else f"{100 * x:.0f}%"

    def f2(x):
        return "-" if x is None else f"{x:.2f}"

    def f0(x):
        return "-" if x is None else f"{x:.0f}"

    header = (
        "agent",
        "scenario",
        "n",
        "success",
        "collision",
        "timeout",
        "ratio_med",
        "spl",
        "us/step",
    )
    rows = []
    for a, by_s in summary["per_agent_scenario"].items():
        items = list(by_s.items())
        if len(items) > 1:
            items.append(("(all)", summary["per_agent"][a]))
        for s, st in items:
            rows.append(
                (
                    a,
                    s,
                    str(st["n"]),
                    pct(st["success_rate"]),
                    pct(st["collision_rate"]),
                    pct(st["timeout_rate"]),
                    f2(st["path_ratio_median"]),
                    f2(st["spl_mean"]),
                    f0(st["planner_us_per_step_mean"]),
                )
            )
    widths = [
        max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)
    ]
    lines = [
        "  ".join(
            h.ljust(w) if i < 2 else h.rjust(w)
            for i, (h, w) in enumerate(zip(header, widths, strict=True))
        )
    ]
    for r in rows:
        lines.append(
            "  ".join(
                c.ljust(w) if i < 2 else c.rjust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
    return "\n".join(lines)
