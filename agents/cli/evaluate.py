"""``fuzzy-gym evaluate``: argument checks, output files, table and plots.

All input is checked before the first episode runs; every user error is a
``UsageError`` (one line ``error: ...``, exit 2). Output files are written to
a temporary file beside the target and renamed into place at the end, so a
failed run leaves no partial file.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from agents.cli import (
    UsageError,
    cap_workers,
    check_distinct_outputs,
    check_output_dir,
    check_output_file,
)
from agents.evaluate import (
    EPISODE_FIELDS,
    check_unique_names,
    evaluate,
    format_table,
    jsonable,
    make_env,
)
from agents.plots import plot_episodes
from agents.registry import AgentError, check_agent_name, make_agent
from agents.suites import MAX_GENERATED, SUITE_DIR, SuiteError, generated_scenarios, load_suite
from fuzzy_gym.files import shown
from fuzzy_gym.scenario import load_scenario

__all__ = ["run", "to_json", "write_atomic"]


def to_json(result: dict[str, Any]) -> str:
    data = {"episodes": result["episodes"], "summary": result["summary"]}
    return json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"


def _to_csv(episodes: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(EPISODE_FIELDS), lineterminator="\n")
    w.writeheader()
    for e in episodes:
        w.writerow({k: ("" if e.get(k) is None else e.get(k)) for k in EPISODE_FIELDS})
    return buf.getvalue()


def write_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader never sees half a file.

    A regular file (new, or replaced) is written to a temporary file in its directory and
    renamed into place, with the mode a new file gets from the umask (a replaced file keeps
    its own). A symlink is followed (its target is replaced; the link stays). A FIFO or a
    device (``/dev/stdout``) is written in place.
    """
    if os.path.exists(path) and not os.path.isfile(path):  # also /proc/self/fd/1 on a pipe
        with open(path, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        return
    path = Path(os.path.realpath(path))
    if path.exists():
        mode = path.stat().st_mode & 0o7777
    else:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _scenarios(args) -> list:
    out = [load_scenario(s) for s in args.scenario]  # ScenarioError -> one line, exit 2
    for name in args.suite:
        try:
            out += load_suite(name)
        except SuiteError as exc:
            raise UsageError(str(exc)) from None
    if args.generated is not None:
        if not 1 <= args.generated <= MAX_GENERATED:  # every map is built before the first run
            raise UsageError(f"--generated: expected 1 to {MAX_GENERATED:,} maps, "
                             f"got {shown(args.generated)}")
        try:
            out += generated_scenarios(args.generated, args.seed)
        except (SuiteError, RuntimeError) as exc:
            raise UsageError(f"--generated: {exc}") from None
    if not out:
        raise UsageError("evaluate: give at least one --scenario, --suite or --generated")
    try:
        check_unique_names(out)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return out


def _check_agents(names: list[str], scenario) -> None:
    if not names:
        raise UsageError(
            "evaluate: give at least one --agent (fuzzy, apf, oracle, random, sb3:PATH.zip)"
        )
    env = None
    try:
        for name in names:
            try:
                check_agent_name(name)
                if env is None:
                    env = make_env(scenario, {})
                    env.reset(seed=0)
                make_agent(name, env)  # e.g. an SB3 model whose observations do not fit the env
            except ValueError as exc:
                raise UsageError(str(exc)) from None
    finally:
        if env is not None:
            env.close()


def _inputs(args, scenarios) -> list:
    """The files the run reads: scenario and suite files, and sb3 models with their configs."""
    files = [s.source for s in scenarios]
    files += [f for s in scenarios if s.map is not None for f in s.map.files()]
    files += [name if os.path.exists(name) else SUITE_DIR / f"{name}.yaml" for name in args.suite]
    for name in args.agent:
        if name.startswith("sb3:"):
            model = Path(name[4:])
            files += [model, model.with_name("config.yml"), model.with_name("vecnormalize.pkl")]
    return files


def _write_outputs(args, result) -> None:
    """Every output written, even when one fails; a failure is then one error line."""
    failed = []
    if args.json == "-":
        sys.stdout.write(to_json(result))
        sys.stdout.flush()
    for option, path, text in (("--json", args.json, lambda: to_json(result)),
                               ("--csv", args.csv, lambda: _to_csv(result["episodes"]))):
        if path is None or path == "-":
            continue
        try:
            write_atomic(path, text())
        except OSError as exc:
            failed.append(f"{option}: cannot write {path} ({exc.strerror or exc})")
    if failed:
        raise UsageError("; ".join(failed))


def run(args) -> int:
    if args.episodes < 1:
        raise UsageError(f"--episodes: must be >= 1, got {shown(args.episodes)}")
    if args.workers < 1:
        raise UsageError(f"--workers: must be >= 1, got {shown(args.workers)}")
    args.workers = cap_workers("--workers", args.workers)
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError(f"--max-steps: must be >= 1, got {shown(args.max_steps)}")
    check_output_file("--json", args.json, allow_stdout=True)
    check_output_file("--csv", args.csv)
    if args.plot is not None:
        check_output_dir("--plot", args.plot)
    scenarios = _scenarios(args)
    check_distinct_outputs({"--json": args.json, "--csv": args.csv}, _inputs(args, scenarios))
    agents = list(dict.fromkeys(args.agent))
    _check_agents(agents, scenarios[0])
    try:
        result = evaluate(
            scenarios,
            agents,
            episodes=args.episodes,
            seed=args.seed,
            workers=args.workers,
            progress=not args.no_progress,
            max_steps=args.max_steps,
            keep_trajectories=args.plot is not None,
            knowledge=args.knowledge,
        )
    except AgentError as exc:  # e.g. an sb3: model on maps it trained on
        raise UsageError(str(exc)) from None
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(format_table(result["summary"]), file=table_out)
    lost = None  # the --json/--csv failure, reported with the plot's if that fails too
    try:
        _write_outputs(args, result)
    except UsageError as exc:
        lost = exc
    finally:
        if args.plot is not None:
            try:
                files = plot_episodes(result, scenarios, agents, args.episodes, args.plot)
            except OSError as exc:
                message = f"--plot: cannot write in {args.plot} ({exc.strerror or exc})"
                raise UsageError(message if lost is None else f"{lost}; {message}") from None
            print(f"wrote {len(files)} plots to {args.plot}", file=sys.stderr)
    if lost is not None:
        raise lost
    return 0
