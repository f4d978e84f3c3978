"""Draw the bundled occupancy-grid maps: ``python benchmarks/draw_maps.py [--check]``.

Writes, from the seeded drawings of :mod:`fuzzy_gym.map_drawing`:

- ``fuzzy_gym/scenarios/maps/NAME.yaml`` + ``NAME.png``: the map in map_server's format;
- ``fuzzy_gym/scenarios/NAME.yaml``: the bundled scenario on it (its first route; registered
  as ``FuzzyNav-Office-v0``, ``FuzzyNav-Warehouse-v0``);
- ``fuzzy_gym/scenarios/maps/routes/NAME_K.yaml``: one scenario per route of the drawing
  (the ``maps`` suite).

The same seed gives the same files, byte for byte. ``--check`` writes nothing and exits 1 if
a file on disk differs from what would be written.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from pathlib import Path

from fuzzy_gym import map_drawing

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "fuzzy_gym" / "scenarios"
#: the bundled maps: name, seed, the world position of the map's lower-left corner (a SLAM
#: map's frame starts where the robot did, not at a corner)
MAPS = (("office", 25, (-12.5, -7.5)), ("warehouse", 52, (-20.0, -4.0)))
#: what each map is, for the scenario files' first line
ABOUT = {"office": "An office floor of 40 x 24 m: rooms off two corridors, 1 m doors, desks",
         "warehouse": "A warehouse of 50 x 30 m: rack rows with aisles, a loading area"}
RADIUS = 0.2
MAX_STEPS = 3000


def _scenario(name: str, map_file: str, start, goal, origin, comment: str) -> str:
    sx, sy = start[0] + origin[0], start[1] + origin[1]
    gx, gy = goal[0] + origin[0], goal[1] + origin[1]
    heading = round(math.atan2(gy - sy, gx - sx), 3)
    return (f"# {comment}\n"
            f"name: {name}\n"
            f"map: {map_file}\n"
            f"robot:\n  radius: {RADIUS}\n  start: [{sx:.2f}, {sy:.2f}, {heading}]\n"
            f"goal: [{gx:.2f}, {gy:.2f}]\n"
            f"max_steps: {MAX_STEPS}\n")


def files() -> dict[Path, bytes]:
    """Every file this script writes, and its contents."""
    out: dict[Path, bytes] = {}
    for name, seed, origin in MAPS:
        d = map_drawing.draw(name, seed)
        buf = io.BytesIO()
        tmp = SCENARIOS / "maps" / f"{name}.yaml"
        out[tmp] = map_drawing.map_yaml(d.canvas, f"{name}.png", origin).encode()
        map_drawing.png(d.canvas, buf)
        out[tmp.with_suffix(".png")] = buf.getvalue()
        a, b = d.pairs[0]
        out[SCENARIOS / f"{name}.yaml"] = _scenario(
            name, f"maps/{name}.yaml", d.places[a], d.places[b], origin,
            f"{ABOUT[name]}.\n# map_server format, 5 cm cells, drawn by benchmarks/draw_maps.py;"
            f" from {a} to {b}").encode()
        for k, (a, b) in enumerate(d.pairs, start=1):
            out[SCENARIOS / "maps" / "routes" / f"{name}_{k}.yaml"] = _scenario(
                f"{name}_{k}", f"../{name}.yaml", d.places[a], d.places[b], origin,
                f"The {name} map from {a} to {b} (drawn by benchmarks/draw_maps.py)").encode()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--check", action="store_true", help="compare, write nothing")
    args = p.parse_args(argv)
    stale = []
    for path, data in files().items():
        if args.check:
            if not path.exists() or path.read_bytes() != data:
                stale.append(path)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        print(f"{path.relative_to(ROOT)}: {len(data):,} bytes")
    for path in stale:
        print(f"differs: {path.relative_to(ROOT)}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
