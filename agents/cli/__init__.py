"""The ``fuzzy-gym`` command line: the top layer (console script ``fuzzy-gym = agents.cli:main``).

Every user error (bad scenario, missing file, unknown agent, bad argument)
prints one line ``error: ...`` to stderr and exits with status 2; no
traceback reaches the user.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from fuzzy_gym.files import InputError, printable, shown
from fuzzy_gym.fuzzy.limits import check_planner_size, sample_spacing
from fuzzy_gym.scenario import ScenarioError, load_scenario, stranding_events


class UsageError(Exception):
    """A user error the CLI reports as one line and exit status 2."""


def as_flag(message: str, options: Mapping[str, str]) -> str:
    """A library error (``"timesteps: must be positive"``) in the command line's words
    (``"--timesteps: must be positive"``): its leading field, when it is a parameter the command
    sets (``options``: parameter name -> option), named as that option; any other message (a
    hyperparameter key, a file) unchanged."""
    field, sep, rest = message.partition(": ")
    return f"{options[field]}: {rest}" if sep and field in options else message


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        raise UsageError(message)


def seed_arg(text: str) -> int:
    """argparse type of every ``--seed``: a non-negative integer (what Gymnasium's reset
    accepts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {shown(text)}"
                                         ) from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {shown(value)}")
    return value


def cpu_count() -> int:
    """The cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def cap_workers(option: str, workers: int | None) -> int | None:
    """``workers`` local processes, at most :func:`cpu_count` (a ``note:`` on stderr when
    capped; more processes than cores only share them)."""
    if workers is not None and workers > cpu_count():
        print(f"note: {option} {shown(workers)} capped at {cpu_count()}, the cores this "
              "process may use", file=sys.stderr)
        return cpu_count()
    return workers


def _check_writable_dir(option: str, directory: Path) -> None:
    """Create and remove a file in ``directory``: the only test that holds for every file system
    (permission bits say nothing of /proc, read-only mounts or root)."""
    try:
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".fuzzy-gym-probe.")
    except OSError as exc:
        raise UsageError(f"{option}: cannot write in {directory} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(option: str, value: str | None, allow_stdout: bool = False) -> None:
    """A file the command will write, checked before any work: not a directory, and writable
    (an existing file or FIFO opened for writing; a new file in a directory that exists and
    takes new files). Symlinks are followed."""
    if value is None or (allow_stdout and value == "-"):
        return
    if os.path.isdir(value):
        raise UsageError(f"{option}: {value} is a directory")
    if os.path.exists(value) and not os.path.isfile(value):  # a FIFO or a device: written in place
        if not os.access(value, os.W_OK):
            raise UsageError(f"{option}: {value} is not writable")
        return
    real = Path(os.path.realpath(value))
    if not real.parent.is_dir():
        link = f"{value} (a symlink to {real}): " if os.path.islink(value) else ""
        raise UsageError(f"{option}: {link}directory {real.parent} does not exist")
    _check_writable_dir(option, real.parent)  # the file is written next to itself, then renamed


def _identity(path: str | os.PathLike) -> tuple | str | None:
    """What names one file: device and inode where it exists (hard links, symlinks), else its
    resolved path; ``None`` for a FIFO or a device (written in place, e.g. /dev/stdout)."""
    try:
        st = os.stat(path)
    except OSError:
        return os.path.realpath(path)
    return (st.st_dev, st.st_ino) if os.path.isfile(path) else None


def check_distinct_outputs(outputs: Mapping[str, str | None],
                           inputs: Iterable[str | os.PathLike | None]) -> None:
    """Before any work: no output file (option -> path; ``None`` and ``-`` skipped) is one of
    the ``inputs`` (scenario, suite, model files) or the file of another output."""
    given = {}
    for p in inputs:
        if p is not None and os.path.exists(p):
            ident = _identity(p)
            if ident is not None:
                given.setdefault(ident, p)
    taken: dict = {}
    for option, value in outputs.items():
        if value is None or value == "-":
            continue
        ident = _identity(value)
        if ident is None:
            continue
        if ident in given:
            raise UsageError(f"{option}: {value} is the input {given[ident]}: writing it would "
                             "replace the input")
        if ident in taken:
            raise UsageError(f"{option}: {value} is also the file of {taken[ident]}: one output "
                             "would replace the other")
        taken[ident] = option


def check_output_dir(option: str, value: str) -> None:
    """A directory the command will create if needed, checked before any work: nothing on its
    way is a file, and its nearest existing ancestor takes new files."""
    p = Path(value).absolute()
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                raise UsageError(f"{option}: {q} exists and is not a directory")
            _check_writable_dir(option, q)
            return


def _cmd_validate(args: argparse.Namespace) -> int:
    status = 0
    for path in args.files:
        try:
            s = load_scenario(path)
        except ScenarioError as exc:
            if _is_map_yaml(exc):
                status = max(status, _validate_map(path))
                continue
            print(f"error: {printable(str(exc), 2000)}", file=sys.stderr)
            status = 2
        else:
            print(f"ok {s.name}")
            for i, reason in stranding_events(s):
                print(f"warning: {printable(path, 200)}: events[{i}]: {reason}", file=sys.stderr)
            try:  # valid for the env; the planner's caps are said, not an error
                check_planner_size(s.arena, [*s.obstacles, *(e.add for e in s.events)],
                                   sample_spacing(s.robot_radius))
            except ScenarioError as exc:
                print(f"warning: {printable(path, 200)}: {exc} (the env runs this map; "
                      "the fuzzy planner refuses it)",
                      file=sys.stderr)
    return status


def _is_map_yaml(exc: ScenarioError) -> bool:
    """Whether a scenario's refusal says the file is a map YAML (a map_server key at the top)."""
    from fuzzy_gym.occupancy import MAP_KEYS

    return exc.field in MAP_KEYS and exc.reason.startswith("unknown key")


def _validate_map(path: str) -> int:
    """``validate`` of a map YAML: read and traced, ``ok map ...`` or the map's error line."""
    from fuzzy_gym.occupancy import load_map
    from fuzzy_gym.trace import trace_obstacles

    try:
        occ = load_map(path)
        polygons = trace_obstacles(occ)
    except ScenarioError as exc:
        print(f"error: {printable(str(exc), 2000)}", file=sys.stderr)
        return 2
    rows, cols = occ.shape
    x0, y0, x1, y1 = occ.extent
    print(f"ok map {printable(path, 200)}: {cols} x {rows} cells at {occ.resolution:g} m "
          f"({x1 - x0:g} x {y1 - y0:g} m), {len(polygons)} obstacles traced")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fuzzy-gym", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("validate", help="check scenario files (and map YAMLs)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.set_defaults(func=_cmd_validate)

    # deferred, a cycle: agents.cli.commands imports this module's helpers (seed_arg, UsageError)
    from agents.cli import commands

    commands.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from agents.caveats import show  # a table's caveats as one line each

    try:
        with warnings.catch_warnings():
            warnings.showwarning = show
            parser = build_parser()
            args = parser.parse_args(argv)
            return int(args.func(args) or 0)
    except (UsageError, ScenarioError, InputError) as exc:
        print(f"error: {printable(str(exc), 2000)}", file=sys.stderr)  # escaped, one line
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
