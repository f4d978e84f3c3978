"""``fuzzy-gym import-map``: an occupancy grid (ROS map_server YAML + image) as a scenario file."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from agents.cli import UsageError, check_distinct_outputs, check_output_file
from fuzzy_gym.files import printable
from fuzzy_gym.map_import import DEFAULT_RADIUS, import_map
from fuzzy_gym.trace import DEFAULT_MIN_OBSTACLE_AREA


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import-map",
        help="write the traced polygons of an occupancy grid as an ordinary scenario",
        description="Read a ROS map_server map (MAP.yaml beside its PGM or PNG image), trace "
        "its occupied cells into polygons and write them as a scenario file a user can read "
        "and edit. Without --start or --goal they are placed at the two points of the largest "
        "free region farthest apart (the start facing the goal).",
    )
    p.add_argument("map", metavar="MAP.yaml", help="the map YAML")
    p.add_argument("--out", required=True, metavar="SCENARIO.yaml", help="the scenario to write")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "THETA"), default=None,
                   help="the robot's start pose (m, m, rad)")
    p.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), default=None,
                   help="the goal (m)")
    p.add_argument("--radius", type=float, default=DEFAULT_RADIUS, metavar="M",
                   help=f"the robot radius (default {DEFAULT_RADIUS:g} m)")
    p.add_argument("--name", default=None, help="the scenario's name (default: the map's stem)")
    p.add_argument("--unknown", choices=("occupied", "free"), default="occupied",
                   help="what an unknown cell counts as (default occupied)")
    p.add_argument("--min-obstacle-area", type=float, default=DEFAULT_MIN_OBSTACLE_AREA,
                   metavar="M2", help="specks below this area are dropped "
                   f"(default {DEFAULT_MIN_OBSTACLE_AREA:g} m^2)")
    p.add_argument("--simplify", type=float, default=None, metavar="M",
                   help="outline tolerance, at most one cell (default one cell)")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.set_defaults(func=_run_import_map)


_OPTIONS = {"robot.radius": "--radius", "robot.start": "--start", "goal": "--goal",
            "name": "--name", "min_obstacle_area": "--min-obstacle-area",
            "simplify": "--simplify"}


def _run_import_map(args) -> int:
    from fuzzy_gym.scenario import ScenarioError

    check_output_file("--out", args.out)
    if os.path.exists(args.out) and not args.force:
        raise UsageError(f"--out: {printable(args.out, 200)} exists (give --force to replace it)")
    check_distinct_outputs({"--out": args.out}, [args.map])  # its image: below, once read
    try:
        text, scenario = import_map(args.map, name=args.name, radius=args.radius,
                                    start=args.start, goal=args.goal, unknown=args.unknown,
                                    min_obstacle_area=args.min_obstacle_area,
                                    simplify=args.simplify)
    except ScenarioError as exc:
        if exc.source is None and exc.field.split("[")[0] in _OPTIONS:
            raise UsageError(f"{_OPTIONS[exc.field.split('[')[0]]}: {exc.reason}") from None
        raise
    check_distinct_outputs({"--out": args.out}, scenario.map.files())
    out = Path(os.path.realpath(args.out))  # a symlink is written through
    tmp = out.parent / f".{out.name}.{os.getpid()}.tmp"  # beside it, then renamed over it
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, out)
    except OSError as exc:
        raise UsageError(f"--out: cannot write {printable(args.out, 200)} "
                         f"({exc.strerror or exc})") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    n = sum(len(o) for o in scenario.obstacles)
    print(f"wrote {printable(args.out, 200)}: {scenario.name}, {len(scenario.obstacles)} "
          f"obstacles ({n} vertices), start {list(map(_short, scenario.start))}, goal "
          f"{list(map(_short, scenario.goal))}")
    return 0


def _short(v: float) -> float:
    return round(v, 3)
