"""Occupancy grids drawn to look like SLAM output, written as ROS map_server files.

A :class:`Canvas` is a grid of cells (``resolution`` metres a side) that are free, occupied or
unknown, in the map's own frame: cell ``[i, j]`` has its centre at
``((j + 0.5) * resolution, (i + 0.5) * resolution)``, row 0 at the bottom. Drawing puts down
what a laser scan of a building leaves: thick walls (a piece between doors is one straight
strip), solid furniture and hollow racks (an occupied rim around an unknown inside, the laser
never saw in), unknown space outside the building, ragged edges and speckle noise.
:func:`write_map` writes the grid as ``NAME.yaml`` beside ``NAME.png`` in map_server's trinary
convention (occupied 0, free 254, unknown 205; ``negate: 0``, ``occupied_thresh: 0.65``,
``free_thresh: 0.196``, the thresholds ROS's map_saver writes).

The drawings (:data:`DRAWINGS`) are seeded: the same seed gives the same grid, cell for cell.
``office`` and ``warehouse`` are the bundled maps (``fuzzy_gym/scenarios/maps/``, drawn by
``benchmarks/draw_maps.py``); ``askew``, ``speckled``, ``unknown`` and ``rock`` are smaller maps
of one difficulty each, for tests and benchmarks. Each returns the canvas and its named
``places``: free points (map frame, metres) at least :data:`PLACE_CLEARANCE` from anything
drawn, between which a robot of radius 0.2 m can drive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, Polygon, box

__all__ = ["Canvas", "Drawing", "DRAWINGS", "draw", "write_map", "map_yaml", "png",
           "rock_polygon",
           "FREE", "OCCUPIED", "UNKNOWN", "PLACE_CLEARANCE"]

#: map_server's trinary pixel values (negate 0): p = (255 - value) / 255 is the occupancy
OCCUPIED, UNKNOWN, FREE = 0, 205, 254
#: metres from a place to the nearest occupied or unknown cell, at least (the drawings keep
#: their places this far from anything they draw)
PLACE_CLEARANCE = 0.5
_MAP_YAML = """image: {image}
mode: trinary
resolution: {resolution}
origin: [{ox}, {oy}, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
"""


@dataclass
class Canvas:
    """A grid ``width`` x ``height`` metres of ``resolution`` m cells, all unknown at first."""

    width: float
    height: float
    resolution: float = 0.05
    occupied: np.ndarray = field(init=False)
    known: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        shape = (round(self.height / self.resolution), round(self.width / self.resolution))
        self.occupied = np.zeros(shape, dtype=bool)
        self.known = np.zeros(shape, dtype=bool)

    def _cells(self, geom: shapely.Geometry) -> tuple[slice, slice, np.ndarray]:
        """The cells whose centres lie in ``geom``: a window of the grid and its mask."""
        res = self.resolution
        x0, y0, x1, y1 = geom.bounds
        rows, cols = self.occupied.shape
        i0, i1 = max(0, int(y0 / res) - 1), min(rows, int(y1 / res) + 2)
        j0, j1 = max(0, int(x0 / res) - 1), min(cols, int(x1 / res) + 2)
        ys = (np.arange(i0, i1) + 0.5) * res
        xs = (np.arange(j0, j1) + 0.5) * res
        mask = shapely.contains_xy(geom, xs[None, :], ys[:, None])
        return slice(i0, i1), slice(j0, j1), mask

    def clear(self, geom: shapely.Geometry) -> None:
        """Known free space: what the laser swept (the floor of a building)."""
        r, c, m = self._cells(geom)
        self.known[r, c] |= m
        self.occupied[r, c] &= ~m

    def solid(self, geom: shapely.Geometry) -> None:
        """Occupied cells (a wall, a cabinet, a pillar)."""
        r, c, m = self._cells(geom)
        self.known[r, c] |= m
        self.occupied[r, c] |= m

    def hollow(self, geom: shapely.Geometry, rim: float = 0.1) -> None:
        """An occupied rim ``rim`` m wide around an unknown inside (a rack, a closed box)."""
        self.solid(geom)
        inside = geom.buffer(-rim, join_style="mitre")
        if not inside.is_empty:
            r, c, m = self._cells(inside)
            self.known[r, c] &= ~m
            self.occupied[r, c] &= ~m

    def wall(self, a: Sequence[float], b: Sequence[float], thickness: float,
             doors: Iterable[tuple[float, float]] = (), askew_deg: float = 0.0) -> None:
        """A straight wall from ``a`` to ``b``, ``thickness`` m, with door gaps ``(from, to)``
        in metres along it, turned by ``askew_deg`` about its middle (a scan a little off).
        The ends reach half the thickness past ``a`` and ``b``, so that walls meet."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        mid, half = (a + b) / 2, (b - a) / 2
        t = math.radians(askew_deg)
        half = np.array([half[0] * math.cos(t) - half[1] * math.sin(t),
                         half[0] * math.sin(t) + half[1] * math.cos(t)])
        a, b = mid - half, mid + half
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        cuts = [-thickness / 2]
        for lo, hi in sorted(doors):
            cuts += [lo, hi]
        cuts.append(length + thickness / 2)
        for lo, hi in zip(cuts[::2], cuts[1::2], strict=True):
            if hi > lo:
                strip = LineString([a + lo * u, a + hi * u]).buffer(thickness / 2,
                                                                   cap_style="flat")
                self.solid(strip)

    def ragged(self, rng: np.random.Generator, p: float = 0.25) -> None:
        """Edges as a scan leaves them: each free cell beside an occupied one becomes occupied,
        and each occupied cell beside a free one becomes free, with probability ``p / 2``."""
        occ, free = self.occupied, self.known & ~self.occupied
        near_occ, near_free = _beside(occ), _beside(free)
        grow = free & near_occ & (rng.random(occ.shape) < p / 2)
        shrink = occ & near_free & (rng.random(occ.shape) < p / 2)
        self.occupied = (occ | grow) & ~shrink

    def speckle(self, rng: np.random.Generator, density: float,
                keep_clear: Iterable[Sequence[float]] = (), radius: float = 0.0) -> None:
        """Single occupied cells strewn over the known free space (a fraction ``density`` of
        it), none within ``radius`` m of the points ``keep_clear``."""
        free = self.known & ~self.occupied
        hit = free & (rng.random(free.shape) < density)
        res = self.resolution
        for x, y in keep_clear:
            i0, j0 = int(y / res), int(x / res)
            k = int(math.ceil(radius / res)) + 1
            hit[max(0, i0 - k):i0 + k + 1, max(0, j0 - k):j0 + k + 1] = False
        self.occupied |= hit

    def pixels(self) -> np.ndarray:
        """The image (uint8, row 0 at the top, as a map_server image is stored)."""
        img = np.full(self.occupied.shape, UNKNOWN, dtype=np.uint8)
        img[self.known] = FREE
        img[self.known & self.occupied] = OCCUPIED
        return img[::-1].copy()

    def clearance(self, x: float, y: float) -> float:
        """Metres from ``(x, y)`` to the nearest centre of an occupied or unknown cell."""
        res = self.resolution
        blocked = ~self.known | self.occupied
        i, j = np.nonzero(blocked)
        if i.size == 0:
            return math.inf
        return float(np.min(np.hypot((j + 0.5) * res - x, (i + 0.5) * res - y)))


def _beside(mask: np.ndarray) -> np.ndarray:
    """Cells with a 4-neighbour in ``mask``."""
    out = np.zeros_like(mask)
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


@dataclass(frozen=True)
class Drawing:
    """A drawn map: its canvas, its named free places (map frame, metres) and the pairs of
    places a robot is sent between (far apart, through doors and aisles)."""

    canvas: Canvas
    places: dict[str, tuple[float, float]]
    pairs: tuple[tuple[str, str], ...]


def map_yaml(canvas: Canvas, image: str, origin: Sequence[float] = (0.0, 0.0)) -> str:
    """The map_server YAML of ``canvas`` with its image at ``image`` (relative to the YAML) and
    its lower-left corner at ``origin`` (x, y in the world, metres)."""
    return _MAP_YAML.format(image=image, resolution=canvas.resolution,
                            ox=float(origin[0]), oy=float(origin[1]))


def png(canvas: Canvas, out) -> None:
    """Write ``canvas``'s image as a PNG to ``out`` (a path or a binary file)."""
    from PIL import Image  # Pillow comes with matplotlib

    Image.fromarray(canvas.pixels()).save(out, format="PNG", optimize=True)


def write_map(canvas: Canvas, path: str | Path, origin: Sequence[float] = (0.0, 0.0)) -> Path:
    """Write ``canvas`` as map_server files: ``path`` (the YAML) beside its image (``.png`` of
    the same stem). ``origin``: the world position of the map's lower-left corner. Returns the
    YAML's path."""
    path = Path(path)
    image = path.with_suffix(".png")
    png(canvas, image)
    path.write_text(map_yaml(canvas, image.name, origin))
    return path


def rock_polygon(rng: np.random.Generator, centre: Sequence[float], radius: float,
                 lobes: int = 5, depth: float = 0.45) -> Polygon:
    """A concave rock: a star-shaped outline whose radius swings by up to ``depth`` of
    ``radius`` over ``lobes`` bulges (pockets between them), with a rough surface."""
    th = np.linspace(0.0, 2 * np.pi, 96, endpoint=False)
    phase = rng.uniform(0, 2 * np.pi)
    r = radius * (1 - depth * (0.5 + 0.5 * np.cos(lobes * th + phase)))
    r *= 1 + 0.06 * rng.standard_normal(th.size)
    ring = np.column_stack([centre[0] + r * np.cos(th), centre[1] + r * np.sin(th)])
    return shapely.make_valid(Polygon(ring)).buffer(0)


# ----------------------------------------------------------------------------- the office
def _office(seed: int) -> Drawing:
    """An office floor 40 x 24 m inside a 46 x 30 m map: an east-west corridor, rooms off it
    to the north and south, a north-south corridor, an open-plan area, doors of 1 m, desks,
    cabinets and pillars; partition walls a degree or two askew in places."""
    rng = np.random.default_rng(seed)
    cv = Canvas(46.0, 30.0)
    x0, y0, x1, y1 = 3.0, 3.0, 43.0, 27.0
    cv.clear(box(x0, y0, x1, y1))
    outer = 0.3
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):
        cv.wall(a, b, outer)
    inner = 0.15
    cs, cn = 13.5, 15.5  # the main corridor's south and north walls
    tilt = lambda: float(rng.choice([0.0, 0.0, rng.uniform(-2.5, 2.5)]))  # noqa: E731
    north = [3.0, 9.0, 15.0, 21.0, 27.0, 33.0]  # room walls north of the corridor (33: open plan)
    doors_n = [(xa - x0 + 2.0 + rng.uniform(0, 2.5),) for xa in north]
    cv.wall((x0, cn), (x1, cn), inner, [(d, d + 1.0) for (d,) in doors_n] + [(34.0, 38.0)])
    for xa in north[1:]:
        cv.wall((xa, cn), (xa, y1), inner, askew_deg=tilt())
    south_w, south_e = [3.0, 9.5, 16.0], [24.0, 30.5, 37.0]
    doors_s = [(xa - x0 + 1.5 + rng.uniform(0, 3.0),) for xa in south_w + south_e]
    cv.wall((x0, cs), (x1, cs), inner, [(d, d + 1.0) for (d,) in doors_s] + [(19.0, 21.0)])
    for xa in (9.5, 16.0, 30.5, 37.0):
        cv.wall((xa, y0), (xa, cs), inner, [(4.0, 5.0)], askew_deg=tilt())  # rooms connect
    cv.wall((22.0, y0), (22.0, cs), inner, askew_deg=tilt())  # the north-south corridor
    cv.wall((24.0, y0), (24.0, cs), inner, [(6.0, 7.0)], askew_deg=tilt())
    places = {}
    for k, xa in enumerate(north[:-1]):
        _furnish(cv, rng, (xa + 0.6, cn + 1.6, xa + 5.4, y1 - 0.6), back_y=y1)
        places[f"north_{k}"] = (xa + 3.0, cn + 1.1)
    for k, (xa, xb) in enumerate(zip(south_w + south_e, [9.5, 16.0, 22.0, 30.5, 37.0, 43.0],
                                     strict=True)):
        _furnish(cv, rng, (xa + 0.6, y0 + 0.6, xb - 0.6, cs - 1.6), back_y=y0)
        places[f"south_{k}"] = ((xa + xb) / 2, cs - 1.1)
    for gx in (35.5, 39.5):  # the open plan: desk islands and pillars
        for gy in (18.5, 23.0):
            cv.solid(box(gx - 1.6, gy - 0.8, gx + 1.6, gy + 0.8))
    cv.solid(box(37.3, 20.6, 37.7, 21.0))
    places.update(open_plan=(41.5, 21.0), corridor_w=(4.5, 14.5), corridor_e=(41.5, 14.5),
                  corridor_s=(23.0, 4.0))
    cv.solid(box(25.0, 14.3, 25.4, 14.7))  # a pillar in the corridor
    cv.ragged(rng)
    cv.speckle(rng, 4e-4, places.values(), PLACE_CLEARANCE)
    pairs = (("north_0", "south_5"), ("south_0", "open_plan"), ("north_2", "south_4"),
             ("corridor_s", "north_4"), ("south_1", "north_3"), ("corridor_w", "open_plan"))
    return Drawing(cv, places, pairs)


def _furnish(cv: Canvas, rng: np.random.Generator, room: tuple[float, float, float, float],
             back_y: float) -> None:
    """A desk and a cabinet in ``room`` (the part of a room kept off its door and walls): a
    desk of 1.6 x 0.8 m, turned by up to 20 degrees, and a hollow cabinet 0.5 m deep against
    the back wall (at ``back_y``)."""
    x0, y0, x1, y1 = room
    if x1 - x0 < 2.5 or y1 - y0 < 2.5:
        return
    cx, cy = rng.uniform(x0 + 1.2, x1 - 1.2), rng.uniform(y0 + 1.0, y1 - 1.0)
    desk = shapely.affinity.rotate(box(cx - 0.8, cy - 0.4, cx + 0.8, cy + 0.4),
                                   float(rng.uniform(-20, 20)))
    cv.solid(desk)
    w = rng.uniform(1.0, 2.0)
    side = float(rng.uniform(x0, x1 - w))
    inward = 1.0 if back_y < y0 else -1.0
    face = back_y + inward * 0.15  # the wall's inner face
    cv.hollow(box(side, min(face, face + inward * 0.5), side + w, max(face, face + inward * 0.5)),
              rim=0.08)


# -------------------------------------------------------------------------- the warehouse
def _warehouse(seed: int) -> Drawing:
    """A warehouse 50 x 30 m inside a 56 x 36 m map: nine rack rows (hollow, 2.2 m deep, 8 m
    long, a few tilted by a degree) in two blocks with 2.8 m aisles and a cross aisle, columns
    every 10 m, a loading area along the south wall with pallets, and a small office."""
    rng = np.random.default_rng(seed)
    cv = Canvas(56.0, 36.0)
    x0, y0, x1, y1 = 3.0, 3.0, 53.0, 33.0
    cv.clear(box(x0, y0, x1, y1))
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):
        cv.wall(a, b, 0.4)
    for k in range(4):  # dock shutters: thinner strips set into the south wall
        cv.wall((12.0 + 8 * k, y0 + 0.25), (15.0 + 8 * k, y0 + 0.25), 0.12)
    places = {}
    racks_x = [6.0 + 5.0 * k for k in range(9)]
    for k, rx in enumerate(racks_x):
        for ya, yb in ((12.5, 20.5), (22.5, 30.5)):
            rack = box(rx, ya, rx + 2.2, yb)
            tilt = float(rng.choice([0.0, 0.0, rng.uniform(-1.2, 1.2)]))
            cv.hollow(shapely.affinity.rotate(rack, tilt), rim=0.1)
        if k < 8:
            places[f"aisle_{k}_s"] = (rx + 3.6, 14.0)
            places[f"aisle_{k}_n"] = (rx + 3.6, 29.0)
    for cx in (13.5, 23.5, 33.5, 43.5):  # columns, in the racks' aisles' ends
        cv.solid(box(cx - 0.25, 11.0 - 0.25, cx + 0.25, 11.0 + 0.25))
    for _ in range(14):  # pallets in the loading area, kept off the west office and the places
        for _try in range(50):
            px, py = rng.uniform(12.0, 51.0), rng.uniform(5.0, 9.5)
            if all(math.hypot(px - qx, py - qy) > 2.2 for qx, qy in
                   [(16.0, 7.0), (30.0, 7.0), (48.0, 7.0)]):
                break
        pallet = shapely.affinity.rotate(box(px - 0.6, py - 0.4, px + 0.6, py + 0.4),
                                         float(rng.uniform(0, 180)))
        cv.solid(pallet)
    cv.wall((x0, 8.0), (8.5, 8.0), 0.15, [(3.0, 4.0)])  # the office: walls and a door
    cv.wall((8.5, y0), (8.5, 8.0), 0.15, askew_deg=1.0)
    cv.solid(box(3.6, 3.6, 5.2, 4.4))  # its desk
    places.update(office=(6.5, 6.0), dock_w=(16.0, 7.0), dock_m=(30.0, 7.0),
                  dock_e=(48.0, 7.0), cross_w=(4.5, 21.5), cross_e=(51.5, 21.5))
    cv.ragged(rng)
    cv.speckle(rng, 4e-4, places.values(), PLACE_CLEARANCE)
    pairs = (("office", "aisle_7_n"), ("dock_e", "aisle_0_n"), ("cross_w", "dock_e"),
             ("aisle_3_n", "aisle_4_s"), ("dock_w", "cross_e"), ("aisle_1_s", "aisle_6_n"))
    return Drawing(cv, places, pairs)


# ------------------------------------------------------------- maps of one difficulty each
def _rooms(cv: Canvas, rng: np.random.Generator, drift_deg: float,
           tilt: Callable[[], float]) -> None:
    """A building 18 x 12 m (x, y from 1 to 19 and 13): a corridor 2 m wide from y 6 to 8 at
    the west end, drifting by ``drift_deg`` degrees (both walls, as a scan's heading drifts),
    three rooms north of it and three south, a 1 m door each; the rooms' walls turned by
    ``tilt()`` degrees each."""
    cv.clear(box(1.0, 1.0, 19.0, 13.0))
    for a, b in (((1, 1), (19, 1)), ((19, 1), (19, 13)), ((19, 13), (1, 13)), ((1, 13), (1, 1))):
        cv.wall(a, b, 0.3)
    s = math.tan(math.radians(drift_deg))
    cv.wall((1, 8), (19, 8 + 18 * s), 0.15, [(2.0, 3.0), (8.5, 9.5), (14.0, 15.0)])
    cv.wall((1, 6), (19, 6 + 18 * s), 0.15, [(3.5, 4.5), (9.0, 10.0), (15.0, 16.0)])
    for x in (7.0, 13.0):
        cv.wall((x, 8 + (x - 1) * s), (x, 13), 0.15, askew_deg=tilt())
        cv.wall((x, 1), (x, 6 + (x - 1) * s), 0.15, askew_deg=tilt())


#: the middle of each door of :func:`_rooms` without drift
_ROOM_DOORS = ((3.5, 8.0), (10.0, 8.0), (15.5, 8.0), (5.0, 6.0), (10.5, 6.0), (16.5, 6.0))
_ROOM_PLACES = {"nw": (4.0, 10.5), "n": (10.0, 10.5), "ne": (16.0, 10.5),
                "sw": (4.0, 3.5), "s": (10.0, 3.5), "se": (16.0, 3.5), "west": (2.0, 7.0)}
_ROOM_PAIRS = (("nw", "se"), ("sw", "ne"), ("west", "s"))


def _askew(seed: int) -> Drawing:
    """Rooms off a corridor that drifts by 2 to 3 degrees, the rooms' walls turned by 2 to 5
    degrees one way or the other."""
    rng = np.random.default_rng(seed)
    cv = Canvas(20.0, 14.0)
    drift = float(rng.choice([-1, 1]) * rng.uniform(2.0, 3.0))
    _rooms(cv, rng, drift, lambda: float(rng.choice([-1, 1]) * rng.uniform(2.0, 5.0)))
    cv.ragged(rng)
    places = dict(_ROOM_PLACES)
    places["west"] = (2.0, 7.0 + math.tan(math.radians(drift)))
    return Drawing(cv, places, _ROOM_PAIRS)


def _speckled(seed: int) -> Drawing:
    """Rooms off a corridor under heavy noise: ragged edges, single cells over 0.3 % of the
    floor, and clumps of 2 x 2 to 4 x 4 cells (0.01 to 0.04 m^2) kept a metre from the places
    and the doors' middles."""
    rng = np.random.default_rng(seed)
    cv = Canvas(20.0, 14.0)
    _rooms(cv, rng, 0.0, lambda: 0.0)
    cv.ragged(rng, 0.5)
    cv.speckle(rng, 3e-3, (*_ROOM_PLACES.values(), *_ROOM_DOORS), PLACE_CLEARANCE)
    for _ in range(40):
        x, y = rng.uniform(1.5, 18.5), rng.uniform(1.5, 12.5)
        s = 0.05 * int(rng.integers(2, 5))
        if all(math.hypot(x - px, y - py) > 1.0
               for px, py in (*_ROOM_PLACES.values(), *_ROOM_DOORS)):
            cv.solid(box(x, y, x + s, y + s))
    return Drawing(cv, dict(_ROOM_PLACES), _ROOM_PAIRS)


def _unknown(seed: int) -> Drawing:
    """A building half explored: the scan reached the corridor and some rooms; unknown
    tongues run into the floor from the walls (shadows behind furniture never seen round),
    and one room is unknown behind its open door."""
    rng = np.random.default_rng(seed)
    cv = Canvas(20.0, 14.0)
    _rooms(cv, rng, 0.0, lambda: 0.0)
    r, c, m = cv._cells(box(13.0, 8.0, 19.0, 13.0))  # the north-east room never entered
    cv.known[r, c] &= ~m
    cv.occupied[r, c] &= ~m
    for x, y, w, h in ((5.0, 1.2, 1.2, 1.0), (11.0, 12.0, 1.0, 0.9), (17.2, 2.0, 1.7, 1.4),
                       (1.2, 11.0, 0.8, 1.5)):
        r, c, m = cv._cells(box(x, y, x + w, y + h).buffer(0.1 * rng.random()))
        cv.known[r, c] &= ~m
    cv.ragged(rng)
    places = {k: v for k, v in _ROOM_PLACES.items() if k != "ne"}
    return Drawing(cv, places, (("nw", "se"), ("sw", "n"), ("west", "se")))


def _rock(seed: int) -> Drawing:
    """A cave floor 20 x 14 m: concave rocks with pockets between their lobes, the cave's
    edge unknown, the floor known."""
    rng = np.random.default_rng(seed)
    cv = Canvas(20.0, 14.0)
    cv.clear(box(0.8, 0.8, 19.2, 13.2).buffer(0.5, join_style="round"))
    rocks = [((6.0, 7.0), 2.4), ((13.5, 4.5), 2.0), ((13.0, 10.5), 1.8), ((3.0, 11.5), 1.0),
             ((17.5, 8.0), 1.1)]
    for centre, radius in rocks:
        cv.solid(rock_polygon(rng, centre, radius, int(rng.integers(3, 6))))
    cv.ragged(rng)
    places = {"west": (1.8, 4.0), "east": (18.3, 12.3), "north": (8.5, 12.4),
              "south": (9.5, 1.7), "middle": (9.8, 7.2)}
    return Drawing(cv, places, (("west", "east"), ("south", "north"), ("middle", "east")))


#: ``name: drawer(seed) -> Drawing`` of every map this module draws
DRAWINGS: dict[str, Callable[[int], Drawing]] = {
    "office": _office, "warehouse": _warehouse, "askew": _askew, "speckled": _speckled,
    "unknown": _unknown, "rock": _rock,
}


def draw(name: str, seed: int = 0) -> Drawing:
    """The drawing ``name`` (one of :data:`DRAWINGS`) from ``seed``."""
    if name not in DRAWINGS:
        raise ValueError(f"name: no drawing named {name!r} (have: {', '.join(DRAWINGS)})")
    return DRAWINGS[name](int(seed))
