"""Procedural maps: random obstacles, start and goal, and events that block the route.

:func:`generate_scenario` draws a map from a seed (``FuzzyNav-Random-v0``, the
``generated-N`` suites); with ``n_events`` it adds walls that appear across the route the
robot takes at the start, a few metres before it gets there (``FuzzyNav-Dynamic-v0``), by
:func:`blocking_events`.
"""

from __future__ import annotations

import numpy as np
import shapely
from numba import njit
from shapely.geometry import LineString, Point, Polygon, box

from fuzzy_gym.checks import is_integer
from fuzzy_gym.files import shown
from fuzzy_gym.hull import convex_hull_ring
from fuzzy_gym.scenario import (
    DEFAULT_MAX_STEPS,
    Event,
    Scenario,
    ScenarioError,
    check_name,
    check_number,
    check_polygon,
    check_vector,
    connected,
    drawn_scenario,
    free_space,
    load_scenario,
    with_drawn_events,
)

__all__ = ["generate_scenario", "MapGenerator", "blocking_events", "grid_route"]

EVENT_TRIGGER = 3.0  # m: a blocking wall appears when the robot's centre comes this close
WALL_THICKNESS = 0.2  # m
WALL_HALF_LENGTH = 4.0  # m at most on each side of the route
# a drawn polygon is compared (shapely's distance) only with the placed ones whose bounding
# boxes come closer than min_gap plus this margin: the others are surely min_gap apart
BOX_MARGIN = 1e-6  # m
# failed tries in a row after which the arena counts as full (besides the cap of 200 tries per
# obstacle in all): no map of the suites, the stall hunter's families or the benchmarks comes
# near it, and an arena asked for far more obstacles than fit is refused in a second or two
FULL_AFTER = 10_000
ROUTE_CELL = 0.25  # m, the raster of grid_route (coarser on large arenas: 200 cells a side at most)
# The start and the goal are drawn in one component of the free space with twice the robot's
# clearance (:func:`_start_and_goal`), then rounded to mm (0.71 mm at most). That component
# lies in one component of the loader's free space (clearance r: an obstacle grown by 2r
# covers it grown by r, shapely's buffers of 16 segments a quarter circle within a factor
# cos(pi/64) of a disc), and a point moved by the rounding stays in it while
# r * (2 cos(pi/64) - 1) > 0.71 mm, r > 0.71 mm. From this radius on, the loader is told so
# and does not compute that free space's union again. The same bound keeps the start and the
# goal more than r from every obstacle, and (the arena shrunk by 2r, moved by 0.5 mm at most
# on each axis) from the walls; the obstacles were drawn valid inside the arena: the scenario
# is then made without those checks (scenario.drawn_scenario), the goal tolerance's alone
# left to refuse a draw.
REACHABLE_MIN_RADIUS = 0.01  # m
# two polygons this many clearances apart have buffers (16 segments a quarter circle, the input
# simplified by a hundredth of the clearance) that surely do not meet (_grown_parts)
GROWN_APART = 2.1


def _random_convex(rng: np.random.Generator, centre: np.ndarray, size: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A convex polygon of 3-7 vertices drawn around ``centre`` (radii ``size`` times 0.55 to
    1): the convex hull of the points, rounded to mm (:func:`_rounded_mm`: the vertices and
    their bounds)."""
    k = int(rng.integers(3, 8))
    # rng.uniform(0, 2 pi, k), then rng.uniform(0.55, 1.0, k): low + (high - low) * u of the
    # next 2 k doubles, bit for bit, drawn in one call
    u = rng.random(2 * k)
    angles = _TWO_PI * u[:k]
    angles.sort()
    verts, lo, hi, pts, ok = _convex_mm(centre, size, u[k:], np.cos(angles), np.sin(angles))
    if not ok:  # a hull the compiled one does not follow: shapely's
        ring = shapely.get_coordinates(shapely.convex_hull(shapely.polygons(pts)))
        verts, lo, hi = _rounded_mm(ring[:-1])
    return verts, lo, hi


@njit(cache=True)
def _convex_mm(centre: np.ndarray, size: float, u: np.ndarray, cos: np.ndarray,
               sin: np.ndarray) -> tuple:
    """``(verts, lo, hi, pts, ok)`` of :func:`_random_convex`: the points ``pts`` ``(k, 2)`` at the
    radii ``size * rng.uniform(0.55, 1.0)`` of the draws ``u`` (``0.55 + (1.0 - 0.55) * u``)
    in the directions of ``cos``, ``sin`` (numpy's, from the sorted angles), their convex hull
    as ``Polygon(pts).convex_hull`` (:func:`fuzzy_gym.hull.convex_hull_ring`) rounded to mm,
    and its bounds; ``ok`` is False where the compiled hull does not follow shapely's (then
    ``verts``, ``lo`` and ``hi`` are empty)."""
    k = len(cos)
    pts = np.empty((k, 2))
    for i in range(k):
        radius = size * (0.55 + _RADIUS_SPAN * u[i])
        # centre + np.stack((radii * cos, radii * sin), axis=1), the same sums
        pts[i, 0] = centre[0] + radius * cos[i]
        pts[i, 1] = centre[1] + radius * sin[i]
    ring, ok = convex_hull_ring(pts)
    if not ok:
        return np.empty((0, 2)), np.empty(0), np.empty(0), pts, False
    verts, lo, hi = _rounded_mm(ring[:-1])
    return verts, lo, hi, pts, True


_TWO_PI = 2 * np.pi - 0.0  # rng.uniform(0, 2 pi)'s range, high - low
_RADIUS_SPAN = 1.0 - 0.55  # rng.uniform(0.55, 1.0)'s range
_THICKNESS_SPAN = 0.3 - 0.18  # rng.uniform(0.18, 0.3)'s range
_KINDS = ("U", "L", "C")
_HEADING_SPAN = np.pi - -np.pi  # rng.uniform(-pi, pi)'s range


def _random_concave(rng: np.random.Generator, centre: np.ndarray, size: float) -> np.ndarray:
    """A U, L or C shape of outer size ``size`` with wall thickness ~size/4, randomly rotated."""
    kind = _KINDS[rng.integers(0, 3, dtype=np.int64)]  # rng.choice(_KINDS), the same draw
    # rng.uniform(lo, hi) is lo + (hi - lo) * rng.random(), bit for bit, without its checks
    s, t = size, max(size * (0.18 + _THICKNESS_SPAN * rng.random()), 0.25)
    a = s * 0.45  # the C's arms
    # the corners' coordinates, each one of these numbers (_SHAPES: which, corner by corner)
    pts = np.array((-s, s, s - t, -s + t, -a, a))[_SHAPES[kind]]
    theta = _TWO_PI * rng.random()  # rng.uniform(0, 2 pi)
    cos, sin = np.cos(theta), np.sin(theta)
    rot = np.array([[cos, -sin], [sin, cos]])
    return centre + pts @ rot.T


# the corners of the U, L and C shapes of _random_concave, as indices into its numbers
# (-s, s, s - t, -s + t, -a, a) of the outer half-size s, the wall thickness t and the C's arm a
_SHAPES = {
    "U": np.array([(0, 0), (1, 0), (1, 1), (2, 1), (2, 3), (3, 3), (3, 1), (0, 1)]),
    "L": np.array([(0, 0), (1, 0), (1, 3), (3, 3), (3, 1), (0, 1)]),
    # a U with its arms turned inward
    "C": np.array([(0, 0), (1, 0), (1, 4), (2, 4), (3, 3), (3, 2), (2, 5), (1, 5), (1, 1),
                   (0, 1)]),
}
for _corners in _SHAPES.values():
    _corners.flags.writeable = False


def generate_scenario(
    rng: np.random.Generator | int | None = None,
    n_obstacles: int = 10,
    concave_fraction: float = 0.3,
    arena: tuple[float, float, float, float] = (0.0, 0.0, 20.0, 20.0),
    robot_radius: float = 0.2,
    size_range: tuple[float, float] = (0.6, 2.0),
    min_gap: float | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    name: str | None = None,
    n_events: int | tuple[int, int] = 0,
) -> Scenario:
    """A seeded random map: ``n_obstacles`` polygons, ``concave_fraction`` of them U/L/C shapes.

    Obstacles keep at least ``min_gap`` metres between each other and from the
    walls (default ``2.5 * robot_radius``, so every gap is passable). Start and
    goal are drawn in the free space with clearance, far apart, in one
    connected component; the result always passes :func:`load_scenario`.

    ``n_events`` (an integer, or ``(lo, hi)`` for a count drawn in that range) adds events
    that block the route at the start (:func:`blocking_events`); the map itself is the one the
    same seed gives without events, unless no such wall fits on it (its route is shorter than
    ``4 * EVENT_TRIGGER``, or it has one way through): then the next map drawn is used (never
    on the default 20 m arena in 200 seeds; in a 12 m arena 11 seeds of 40 move on).

    Each attempt places the obstacles (:func:`_place_obstacles`), draws the start and the goal
    (:func:`_start_and_goal`) and the events; a map with no room for them is drawn again.
    ``MapGenerator(**arguments).draw(rng)`` is the same map, the arguments checked once.
    """
    return MapGenerator(n_obstacles, concave_fraction, arena, robot_radius, size_range, min_gap,
                        max_steps, name, n_events).draw(rng)


def seeded(rng) -> np.random.Generator:
    """``rng`` as a numpy ``Generator``: a ``Generator`` itself, else what
    ``np.random.default_rng`` takes (``None`` for fresh entropy, an integer seed >= 0, a
    sequence of them, a ``SeedSequence``, a ``BitGenerator``, a ``RandomState``); anything else
    is refused, naming ``rng`` (a float, a negative number, a string: numpy's own error names
    nothing), and so is a bool (numpy would take ``True`` as the seed 1)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if not isinstance(rng, (bool, np.bool_)):
        try:
            return np.random.default_rng(rng)
        except (TypeError, ValueError):
            pass
    raise ValueError(f"rng: expected a numpy Generator, None or an integer seed >= 0, "
                     f"got {shown(rng)}")
    if rng is not None and not (is_integer(rng) and rng >= 0):
        raise ValueError(f"rng: expected a numpy Generator, None or an integer seed >= 0, "
                         f"got {shown(rng)}")
    return np.random.default_rng(rng)


class MapGenerator:
    """:func:`generate_scenario` for one set of its arguments: they are checked once (the same
    errors, raised here), and what they fix is computed once: the region the obstacles are
    placed in and the arena shrunk by the start's clearance. :meth:`draw` gives
    ``generate_scenario(rng, **arguments)``, map for map; an env that draws a new map at every
    reset holds one."""

    def __init__(self, n_obstacles: int = 10, concave_fraction: float = 0.3,
                 arena: tuple[float, float, float, float] = (0.0, 0.0, 20.0, 20.0),
                 robot_radius: float = 0.2, size_range: tuple[float, float] = (0.6, 2.0),
                 min_gap: float | None = None, max_steps: int = DEFAULT_MAX_STEPS,
                 name: str | None = None, n_events: int | tuple[int, int] = 0):
        (self.n_obstacles, self.concave_fraction, self.robot_radius, self.n_events,
         self.arena) = _checked_arguments(n_obstacles, concave_fraction, robot_radius,
                                          size_range, min_gap, max_steps, n_events, name, arena)
        self.size_range, self.max_steps = size_range, max_steps
        self.name = name or f"generated_{self.n_obstacles}"
        self.gap = 2.5 * self.robot_radius if min_gap is None else float(min_gap)
        xmin, ymin, xmax, ymax = self.arena
        self._inner = box(xmin, ymin, xmax, ymax).buffer(-self.gap)
        shapely.prepare(self._inner)  # asked whether it contains every polygon drawn
        self._inside = _rectangle(self._inner)
        # free_space's arena of the start's clearance (Scenario.free_space(margin=radius))
        self._clear = box(*self.arena).buffer(-2.0 * self.robot_radius, join_style="mitre")
        if self._clear.is_empty:
            raise ValueError(f"arena: {xmax - xmin:g} x {ymax - ymin:g} m leaves no room for a "
                             f"start or a goal {2.0 * self.robot_radius:g} m (two robot radii) "
                             f"clear of its walls")

    def draw(self, rng: np.random.Generator | int | None = None) -> Scenario:
        """A map (:func:`generate_scenario`'s, for these arguments)."""
        rng = seeded(rng)
        events_lo, events_hi = self.n_events
        no_room_for_events = False
        refused = "no room for a start and a goal far apart"
        for _attempt in range(50):
            placed, polygons = _place_obstacles(rng, self.n_obstacles, self.concave_fraction,
                                                self.arena, self._inner, self.gap,
                                                self.size_range, self._inside)
            ends = _start_and_goal(rng, polygons, self._clear, 2.0 * self.robot_radius)
            if ends is None:
                continue
            try:
                scenario = self._scenario(placed, *ends)
            except ScenarioError as e:
                refused = str(e)
                continue
            if events_hi == 0:
                return scenario
            events = blocking_events(scenario, rng,
                                     int(rng.integers(events_lo, events_hi + 1)), min_gap=self.gap)
            if events is not None:
                # scenario.with_events(events), whose start, goal and obstacles were just checked
                return with_drawn_events(scenario, events)
            no_room_for_events = True
        if no_room_for_events:
            raise ValueError(f"n_events: none of the maps drawn had room for {events_lo}-"
                             f"{events_hi} walls across its route (routes shorter than "
                             f"{4 * EVENT_TRIGGER:g} m, or one way through); lower n_events or "
                             f"enlarge the arena")
        if self.n_obstacles == 0:  # nothing to lower: the arena itself is too small
            xmin, ymin, xmax, ymax = self.arena
            raise ValueError(f"arena: {xmax - xmin:g} x {ymax - ymin:g} m has no room for a map "
                             f"without obstacles (50 draws; the last refused: {refused})")
        raise RuntimeError("generate_scenario: could not place a valid map; lower n_obstacles "
                           "or size_range")

    def _scenario(self, placed: list[np.ndarray], start: list[float],
                  goal: list[float]) -> Scenario:
        """The scenario of a drawn map, a :class:`ScenarioError` where the loader refuses it.
        From :data:`REACHABLE_MIN_RADIUS` on, :func:`~fuzzy_gym.scenario.drawn_scenario`
        (the checks the drawing has not shown to pass, with the loader's errors); below it,
        the loader itself."""
        if self.robot_radius >= REACHABLE_MIN_RADIUS:
            return drawn_scenario(self.name, self.arena, self.robot_radius, start, goal, placed,
                                  self.max_steps)
        return load_scenario({
            "name": self.name,
            "arena": list(self.arena),
            "robot": {"radius": self.robot_radius, "start": start},
            "goal": goal,
            "obstacles": [v.tolist() for v in placed],
            "max_steps": self.max_steps,
        })


def _checked_arguments(n_obstacles, concave_fraction, robot_radius, size_range, min_gap,
                       max_steps, n_events, name, arena):
    """:func:`generate_scenario`'s arguments checked, in their order: ``(n_obstacles,
    concave_fraction, robot_radius, (events_lo, events_hi), arena)`` as numbers."""
    if not is_integer(n_obstacles) or n_obstacles < 0:
        raise ValueError(f"n_obstacles: must be an integer >= 0, got {shown(n_obstacles)}")
    n_obstacles = int(n_obstacles)
    concave_fraction = check_number(concave_fraction, "concave_fraction")
    if not 0.0 <= concave_fraction <= 1.0:
        raise ValueError(f"concave_fraction: must be in [0, 1], got {concave_fraction}")
    robot_radius = check_number(robot_radius, "robot_radius")
    if robot_radius <= 0:
        raise ValueError(f"robot_radius: must be positive, got {robot_radius}")
    lo, hi = check_vector(size_range, 2, "size_range")
    if not 0 < lo <= hi:
        raise ValueError(f"size_range: expected 0 < min <= max, got {shown(size_range)}")
    if min_gap is not None and check_number(min_gap, "min_gap") < 0:
        raise ValueError(f"min_gap: must be >= 0, got {min_gap}")
    if not is_integer(max_steps) or max_steps <= 0:
        raise ValueError(f"max_steps: must be a positive integer, got {shown(max_steps)}")
    events = _event_range(n_events)
    if name is not None and not (isinstance(name, str) and name.strip()):
        raise ValueError(f"name: must be a non-empty string or None, got {shown(name)}")
    if name is not None:
        check_name(name.strip(), "name")  # it names files: refused here, not after 50 draws
    arena = check_vector(arena, 4, "arena")
    if not (arena[0] < arena[2] and arena[1] < arena[3]):
        raise ValueError(f"arena: expected xmin < xmax and ymin < ymax, got {list(arena)}")
    return n_obstacles, concave_fraction, robot_radius, events, arena


def _place_obstacles(rng: np.random.Generator, n_obstacles: int, concave_fraction: float, arena,
                     inner: Polygon, gap: float, size_range, inside: tuple | None
                     ) -> tuple[list[np.ndarray], list[Polygon]]:
    """The vertices of ``n_obstacles`` random polygons (the concave ones first) inside ``inner``
    (``inside``: its bounds where it is that rectangle, :func:`_rectangle`) and ``gap`` apart,
    drawn until they fit (a ``ValueError`` after 200 tries per obstacle, or
    :data:`FULL_AFTER` failed tries in a row), and their shapely polygons (each valid)."""
    xmin, ymin, xmax, ymax = arena
    placed: list[np.ndarray] = []
    grown: list[Polygon] = []
    boxes = np.empty((max(n_obstacles, 1), 4))  # the placed polygons' bounds
    n_concave = int(round(n_obstacles * concave_fraction))
    width, height = xmax - xmin, ymax - ymin
    # rng.uniform(*size_range) is low + (high - low) * rng.random(), bit for bit
    size_low = float(size_range[0])
    size_span = float(size_range[1]) - size_low
    tries = last = 0
    while (len(placed) < n_obstacles and tries < 200 * max(n_obstacles, 1)
           and tries - last < FULL_AFTER):
        tries += 1
        # the size, then rng.uniform((xmin, ymin), (xmax, ymax)): corner + span * u, bit for bit
        u_size, u_x, u_y = rng.random(3).tolist()
        size = size_low + size_span * u_size
        centre = np.array((xmin + width * u_x, ymin + height * u_y))
        concave = len(placed) < n_concave
        # np.round(..., 3) and the bounds, compiled
        if concave:
            verts, lo, hi = _rounded_mm(_random_concave(rng, centre, size))
        else:
            verts, lo, hi = _random_convex(rng, centre, size)
        if inside is not None:
            # inner is that rectangle: a valid polygon lies in it iff its vertices do
            if not (inside[0] <= lo[0] and inside[1] <= lo[1] and hi[0] <= inside[2]
                    and hi[1] <= inside[3]):
                continue
            poly = shapely.polygons(verts)
            if not poly.is_valid:
                continue
        else:
            poly = shapely.polygons(verts)
            if not poly.is_valid or not inner.contains(poly):
                continue
        if _too_close(poly, lo, hi, grown, boxes[:len(grown)], gap):
            continue
        boxes[len(grown)] = (*lo, *hi)
        placed.append(verts)
        grown.append(poly)
        last = tries
    if len(placed) < n_obstacles:  # the arena is full
        raise ValueError(
            f"n_obstacles: only {len(placed)} of {n_obstacles} fit in the arena {list(arena)} "
            f"with min_gap {gap:g} m and size_range {list(size_range)}; lower n_obstacles or "
            f"the sizes")
    return placed, grown


@njit(cache=True)
def _rounded_mm(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.round(v, 3)`` (numpy's arithmetic: ``rint(x * 1000) / 1000``) of the vertices
    ``v (n, 2)``, and its least and greatest ``x, y``."""
    out = np.empty((len(v), 2))
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for i in range(len(v)):
        for j in range(2):
            x = np.rint(v[i, j] * 1000.0) / 1000.0
            out[i, j] = x
            lo[j] = min(lo[j], x)
            hi[j] = max(hi[j], x)
    return out, lo, hi


def _rectangle(region: Polygon) -> tuple[float, float, float, float] | None:
    """``region``'s bounds where it is exactly that axis-aligned rectangle, else ``None``."""
    if region.is_empty or len(region.interiors) or len(region.exterior.coords) != 5:
        return None
    bounds = region.bounds
    if not shapely.equals_exact(shapely.normalize(region), shapely.normalize(box(*bounds)), 0.0):
        return None
    return bounds


def _too_close(poly: Polygon, lo: np.ndarray, hi: np.ndarray, grown: list[Polygon],
               boxes: np.ndarray, gap: float) -> bool:
    """Whether ``poly`` (bounds ``lo``, ``hi``) comes within ``gap`` of a placed polygon:
    shapely's distance to each whose bounding box is nearer than ``gap`` (plus
    :data:`BOX_MARGIN`); a box farther away holds a polygon at least that far."""
    for i in _near_boxes(boxes, lo, hi, gap + BOX_MARGIN):
        if poly.distance(grown[i]) < gap:
            return True
    return False


@njit(cache=True)
def _near_boxes(boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray, limit: float) -> np.ndarray:
    """The rows of ``boxes`` ``(n, 4)`` nearer than ``limit`` to the box ``lo``, ``hi`` along
    ``x`` or ``y`` (the greater of the gaps below ``limit``), in order."""
    out = np.empty(len(boxes), np.int64)
    k = 0
    for i in range(len(boxes)):
        apart = max(max(boxes[i, 0] - hi[0], lo[0] - boxes[i, 2]),
                    max(boxes[i, 1] - hi[1], lo[1] - boxes[i, 3]))
        if apart < limit:
            out[k] = i
            k += 1
    return out[:k]


def _start_and_goal(rng: np.random.Generator, polygons: list[Polygon], clear: Polygon,
                    clearance: float) -> tuple[list[float], list[float]] | None:
    """``([x, y, heading], [x, y])`` far apart in the largest free component of the map with the
    obstacles ``polygons`` (their vertices rounded to mm), or ``None`` where it has no room for
    them; ``clear`` is the arena shrunk by ``clearance``, twice the robot's radius."""
    # the free space of the disc with a margin of one more radius (Scenario.free_space(margin=
    # robot_radius) of these obstacles)
    region = _largest_part(_free_region(clear, polygons, clearance))
    if region is None:
        return None
    shapely.prepare(region)  # asked whether it contains every point drawn
    pts = _sample_in(rng, region, 64)
    if len(pts) < 2:
        return None
    # a far pair, but not always the farthest: pick among the pairs above the 90th percentile
    far = _far_pairs(pts)
    i, j = divmod(int(far[rng.integers(len(far))]), len(pts))
    if i == j:
        return None
    heading = -np.pi + _HEADING_SPAN * rng.random()  # rng.uniform(-pi, pi), bit for bit
    start = [round(float(pts[i, 0]), 3), round(float(pts[i, 1]), 3), round(heading, 3)]
    return start, [round(float(pts[j, 0]), 3), round(float(pts[j, 1]), 3)]


def _free_region(clear: Polygon, polygons: list[Polygon], clearance: float) -> shapely.Geometry:
    """:func:`~fuzzy_gym.scenario.free_space` of the obstacles ``polygons`` for ``clearance``
    (``clear``: ``box(*arena).buffer(-clearance, join_style="mitre")``): the same region, from
    the same shapely buffers, with the same vertices (its rings may start elsewhere and come
    in another order: ``shapely.normalize`` makes the two equal). What the drawing reads of it
    is then the same: its components' bounds, the points each contains, and their areas (up
    to the last bits of sums taken from another vertex: an exact tie of two areas alone could
    turn out otherwise)."""
    if not polygons:
        return clear
    polys = np.array(polygons, dtype=object)
    grown = shapely.buffer(polys, clearance, quad_segs=16)
    return _clear_less(clear, _grown_parts(polys, grown, clearance))


def _grown_parts(polys: np.ndarray, grown: np.ndarray, clearance: float) -> np.ndarray:
    """The parts of ``shapely.union_all(grown)``, the buffers ``grown`` of the polygons ``polys``
    by ``clearance``, with the same vertices (in another order: see :func:`_free_region`).

    The overlay of a union nodes every segment it is given, also of the buffers that meet no
    other. Two buffers may meet only where their polygons come within :data:`GROWN_APART`
    clearances of each other; where each buffer may meet one other at most, the pairs are
    united alone (one shapely call), the other buffers kept as they are. A node of a pair is
    then the intersection of the same two input segments as in the union of all (the
    homogeneous formula of GEOS gives it whichever segment comes first or which way each
    runs); where three or more buffers may meet, a segment may be cut at a node before it
    meets the next, and the union of all is computed."""
    n = len(polys)
    limit = GROWN_APART * clearance
    b = shapely.bounds(polys)
    x0, y0, x1, y1 = b.T[:, :, None]
    # the boxes' gap along x or y (the greater): at most the polygons' distance
    gap = np.maximum(np.maximum(x0.T - x1, x0 - x1.T), np.maximum(y0.T - y1, y0 - y1.T))
    i, j = np.nonzero(gap < limit)
    keep = i < j
    i, j = i[keep], j[keep]
    near = shapely.distance(polys[i], polys[j]) < limit
    i, j = i[near], j[near]
    if len(i) and np.bincount(np.concatenate((i, j))).max() > 1:  # a buffer in two pairs
        return shapely.get_parts(shapely.union_all(grown))
    alone = np.ones(n, dtype=bool)
    alone[i] = alone[j] = False
    return np.concatenate((grown[alone], shapely.get_parts(shapely.union(grown[i], grown[j]))))


def _clear_less(clear: Polygon, parts: np.ndarray) -> shapely.Geometry:
    """``clear.difference`` of the polygons ``parts`` (disjoint: :func:`_grown_parts`), with the
    same vertices (in another order: see :func:`_free_region`). A part strictly inside
    ``clear`` meets nothing there: the overlay keeps its ring as a hole of the component it
    lies in. Only the other parts are cut from ``clear``, then each hole is put in the
    component that holds its first vertex; where a part has holes of its own (a component
    inside it), or a vertex is not in exactly one component, the overlay of all is computed."""
    inside = shapely.contains_properly(clear, parts)
    if not inside.any() or shapely.get_num_interior_rings(parts).any():
        return _less_all(clear, parts)
    cut = parts[~inside]
    rest = clear.difference(cut[0] if len(cut) == 1 else shapely.multipolygons(cut)
                            ) if len(cut) else clear
    comps = shapely.get_parts(rest)
    rings = shapely.get_exterior_ring(parts[inside])
    first = shapely.get_coordinates(shapely.get_point(rings, 0))
    held = np.array([shapely.contains_xy(c, first[:, 0], first[:, 1]) for c in comps])
    if len(comps) == 0 or not (held.sum(axis=0) == 1).all():
        return _less_all(clear, parts)
    out = [shapely.polygons(shapely.get_exterior_ring(c), holes=[*c.interiors, *rings[held[k]]])
           if held[k].any() else c for k, c in enumerate(comps)]
    return out[0] if len(out) == 1 else shapely.multipolygons(out)


def _less_all(clear: Polygon, parts: np.ndarray) -> shapely.Geometry:
    """``clear.difference`` of every one of the polygons ``parts``: the overlay of all."""
    return clear.difference(parts[0] if len(parts) == 1 else shapely.multipolygons(parts))


def _largest_part(free: shapely.Geometry) -> Polygon | None:
    """The component of ``free`` of the greatest area (the first of them on a tie: the order of
    a stable sort by area, largest first), ``None`` where ``free`` is empty."""
    parts = shapely.get_parts(free)
    if not len(parts):
        return None
    region = parts[int(np.argmax(shapely.area(parts)))]
    return None if region.is_empty else region


def _far_pairs(pts: np.ndarray) -> np.ndarray:
    """The pairs ``(i, j)`` of the points ``pts`` ``(m, 2)`` at least the 90th percentile of the
    ``m * m`` distances apart, as the flat indices ``i * m + j`` in order (``np.argwhere``'s
    pairs, row-major), numpy's numbers without ``np.quantile``'s dispatch: a distance
    ``np.linalg.norm``'s (``sqrt(dx * dx + dy * dy)``), the percentile the linear interpolation
    between the order statistics around the virtual index ``(m * m - 1) * 0.9``, in
    ``np.quantile``'s arithmetic (its ``_lerp``)."""
    x, y = pts[:, 0].copy(), pts[:, 1].copy()
    # dx * dx + dy * dy, then its square root, in place: the same operations on the same numbers
    d = np.subtract.outer(x, x)
    d *= d
    dy = np.subtract.outer(y, y)
    dy *= dy
    d += dy
    np.sqrt(d, out=d)
    virtual = (d.size - 1) * 0.9
    lo = int(virtual)  # np.floor of a number >= 0
    # the order statistics lo and lo + 1: one selection, then the least of those above it
    part = np.partition(d.ravel(), lo)
    a, b = part[lo], part[lo + 1:].min()
    gamma = virtual - lo
    diff = b - a
    q = b - diff * (1.0 - gamma) if gamma >= 0.5 else a + diff * gamma
    return np.flatnonzero(d >= q)


def _sample_in(rng: np.random.Generator, region, n: int) -> np.ndarray:
    """``n`` points ``(n, 2)`` drawn uniformly in ``region`` (prepared): those inside of rounds
    of ``4 n`` drawn in its bounds, in order; fewer where 50 rounds do not find them. A round's
    points are tested in two goes, the first one and a half times as many as are still
    needed: where those hold enough, the rest would only have been cut off."""
    minx, miny, maxx, maxy = region.bounds
    low, span = np.array((minx, miny)), np.array((maxx - minx, maxy - miny))
    out: list[np.ndarray] = []
    found = 0
    for _ in range(50):
        # rng.uniform([minx, miny], [maxx, maxy], size=(4 n, 2)): low + (high - low) * u
        cand = low + span * rng.random((4 * n, 2))
        head = min(len(cand), (n - found) * 3 // 2)
        got = cand[:head][shapely.contains_xy(region, cand[:head, 0], cand[:head, 1])]
        if len(got) < n - found:
            tail = cand[head:]
            got = np.concatenate([got, tail[shapely.contains_xy(region, tail[:, 0],
                                                                 tail[:, 1])]])
        out.append(got)
        found += len(got)
        if found >= n:
            break
    return np.concatenate(out)[:n]


def _event_range(n_events) -> tuple[int, int]:
    def count(v) -> int:
        if not is_integer(v) or v < 0:
            raise ValueError(f"n_events: expected an integer >= 0 or a (lo, hi) pair of them, "
                             f"got {shown(n_events)}")
        return int(v)

    if isinstance(n_events, (tuple, list)):
        if len(n_events) != 2:
            raise ValueError(f"n_events: expected an integer >= 0 or a (lo, hi) pair of them, "
                             f"got {shown(n_events)}")
        lo, hi = count(n_events[0]), count(n_events[1])
        if lo > hi:
            raise ValueError(f"n_events: expected lo <= hi, got {shown(n_events)}")
        return lo, hi
    n = count(n_events)
    return n, n


def grid_route(free, start, goal, cell: float = ROUTE_CELL) -> np.ndarray | None:
    """A shortest 8-connected route ``(k, 2)`` from ``start`` to ``goal`` over the cells of a
    raster whose centres lie in ``free`` (a shapely region), or ``None`` if there is none."""
    x0, y0, x1, y1 = free.bounds
    cell = max(cell, (x1 - x0) / 200, (y1 - y0) / 200)
    nx, ny = max(int(np.ceil((x1 - x0) / cell)), 1), max(int(np.ceil((y1 - y0) / cell)), 1)
    xs, ys = x0 + (np.arange(nx) + 0.5) * cell, y0 + (np.arange(ny) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    ok = shapely.contains_xy(free, gx, gy)

    def nearest_cell(p) -> tuple[int, int] | None:
        d = np.where(ok, (gx - p[0]) ** 2 + (gy - p[1]) ** 2, np.inf)
        k = int(np.argmin(d))
        return None if not np.isfinite(d.flat[k]) else (k // ny, k % ny)

    s, g = nearest_cell(start), nearest_cell(goal)
    if s is None or g is None:
        return None
    cells = _bfs_route(ok, s[0] * ny + s[1], g[0] * ny + g[1])
    if cells is None:
        return None
    pts = np.c_[xs[cells // ny], ys[cells % ny]]
    return np.r_[[np.asarray(start, float)[:2]], pts, [np.asarray(goal, float)]]


_STEPS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _bfs_parents(ok: np.ndarray, source: int, target: int, steps: np.ndarray) -> np.ndarray:
    """Breadth-first search over the 8-connected cells ``ok`` (``(nx, ny)`` bool; cell
    ``i * ny + j``) from ``source`` until ``target`` is found: each found cell's parent (the
    cell it was first reached from; the source its own, -1: not found), neighbours tried in
    the order of ``steps``."""
    nx_, ny_ = ok.shape
    parent = np.full(nx_ * ny_, -1, np.int64)
    queue = np.empty(nx_ * ny_, np.int64)
    parent[source] = source
    queue[0] = source
    head, tail = 0, 1
    while head < tail and parent[target] < 0:
        c = queue[head]
        head += 1
        i, j = c // ny_, c % ny_
        for k in range(len(steps)):
            qi, qj = i + steps[k, 0], j + steps[k, 1]
            if 0 <= qi < nx_ and 0 <= qj < ny_ and ok[qi, qj] and parent[qi * ny_ + qj] < 0:
                parent[qi * ny_ + qj] = c
                queue[tail] = qi * ny_ + qj
                tail += 1
    return parent


def _bfs_route(ok: np.ndarray, source: int, target: int) -> np.ndarray | None:
    """The cells ``(k,)`` of a shortest 8-connected way from ``source`` to ``target`` over
    ``ok`` (:func:`_bfs_parents`), source first, or ``None`` where there is none."""
    parent = _bfs_parents(np.ascontiguousarray(ok, dtype=np.bool_), source, target, _STEPS)
    if parent[target] < 0:
        return None
    cells = [target]
    while cells[-1] != source:
        cells.append(int(parent[cells[-1]]))
    return np.array(cells[::-1], dtype=np.int64)


def blocking_events(scenario: Scenario, rng: np.random.Generator, k: int, tries: int = 20,
                    min_gap: float | None = None) -> tuple[Event, ...] | None:
    """``k`` events, each a wall across the route from the start to the goal on the map with
    the events before it, a few metres from the robot when it appears
    (``when_near: EVENT_TRIGGER``), and always leaving the goal reachable from the start.

    The route is :func:`grid_route` on the free space (a stand-in for the way the planner
    takes: through the same corridors). Each wall crosses it at a random point of its middle
    part (30-70 % of its length), perpendicular to it, as far as the nearest obstacles (2 cm
    short of them) or ``WALL_HALF_LENGTH`` on each side; a free end keeps ``min_gap`` (default
    ``2.5 * robot_radius``, as :func:`generate_scenario`'s obstacles) from everything else, so
    every gap a wall leaves is either closed or passable. ``None`` when no such wall fits (a
    map with one way through).
    """
    r = scenario.robot_radius
    gap = 2.5 * r if min_gap is None else float(min_gap)
    arena = box(*scenario.arena)
    obstacles = [np.asarray(o, float) for o in scenario.obstacles]
    start, goal = np.asarray(scenario.start[:2]), np.asarray(scenario.goal)
    events: list[Event] = []
    polys = [Polygon(o) for o in obstacles]
    free = free_space(scenario.arena, obstacles, r)  # then that of the obstacles and the walls
    for _ in range(k):
        route = grid_route(free, start, goal)
        if route is None:
            return None
        room = _Room(arena, shapely.union_all(polys) if polys else None)
        wall = None
        for _attempt in range(tries):
            wall = _wall_across(route, rng, room, r)
            if wall is None:
                continue
            poly = Polygon(wall)
            if (poly.distance(Point(*goal)) < r + 0.5
                    or poly.distance(Point(*start)) < EVENT_TRIGGER + r + 0.5
                    or _tight(poly, polys, arena, gap)):
                wall = None
                continue
            free = free_space(scenario.arena, [*obstacles, wall], r)
            if not connected(free, start, goal):
                wall = None
                continue
            break
        if wall is None:
            return None
        obstacles.append(wall)
        polys.append(poly)
        events.append(Event(check_polygon(wall.tolist(), "events"), when_near=EVENT_TRIGGER))
    return tuple(events)


class _Room:
    """What :func:`_wall_across` cuts its walls from on one map, each computed when first
    asked and then kept for the map's other tries: the arena (``arena``), the obstacles'
    union (``blocked``, None: none), the arena less that union (``room``), the union grown by
    2 cm (``margin``) and the arena shrunk by 1 cm (``inside``)."""

    def __init__(self, arena: Polygon, blocked: shapely.Geometry | None):
        self.arena, self.blocked = arena, blocked
        self._room = self._margin = self._inside = None

    @property
    def room(self) -> shapely.Geometry:
        if self._room is None:
            self._room = (self.arena.difference(self.blocked) if self.blocked is not None
                          else self.arena)
        return self._room

    @property
    def margin(self) -> shapely.Geometry:
        if self._margin is None:
            self._margin = self.blocked.buffer(0.02)
        return self._margin

    @property
    def inside(self) -> shapely.Geometry:
        if self._inside is None:
            self._inside = self.arena.buffer(-0.01, join_style="mitre")
        return self._inside


def _tight(wall: Polygon, polys: list, arena, gap: float) -> bool:
    """Whether ``wall`` leaves a gap to an obstacle (``polys``) or the arena's walls that is
    neither closed (within 5 cm) nor ``gap`` wide."""
    d = shapely.distance(wall, np.array([arena.exterior, *polys], dtype=object))
    return bool(np.any((d > 0.05) & (d < gap)))


def _wall_across(route: np.ndarray, rng: np.random.Generator, room: _Room,
                 r: float) -> np.ndarray | None:
    """A thin rectangle across ``route`` at a random point of its middle part (see
    :func:`blocking_events`), clear of the obstacles (``room.blocked``, their union, or None),
    or ``None`` where the point has no room."""
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    if arc[-1] < 4 * EVENT_TRIGGER:
        return None
    line = LineString(route)
    s = rng.uniform(0.3, 0.7) * arc[-1]
    p = np.array(line.interpolate(s).coords[0])
    a, b = (np.array(line.interpolate(s - 0.5).coords[0]),
            np.array(line.interpolate(s + 0.5).coords[0]))
    t = b - a
    if np.linalg.norm(t) < 1e-9:
        return None
    t /= np.linalg.norm(t)
    n = np.array([-t[1], t[0]])
    across = LineString([p - WALL_HALF_LENGTH * n, p + WALL_HALF_LENGTH * n]).intersection(
        room.room)
    pieces = [g for g in shapely.get_parts(across) if g.distance(Point(*p)) < 1e-9 and g.length > 0]
    if not pieces:
        return None
    (qa, qb) = np.asarray(pieces[0].coords)[[0, -1]]
    u = (qb - qa) / np.linalg.norm(qb - qa)
    # 2 cm short of what it meets: no overlap, no gap a robot fits
    qa, qb = qa + 0.02 * u, qb - 0.02 * u
    if np.linalg.norm(qb - qa) < 2 * r:
        return None
    h = 0.5 * WALL_THICKNESS * t
    # the rectangle's corners cut 2 cm clear of the obstacles and 1 cm inside the walls
    rect = Polygon([qa - h, qb - h, qb + h, qa + h]).intersection(room.inside)
    if room.blocked is not None:
        rect = rect.difference(room.margin)
    parts = [g for g in shapely.get_parts(rect)
             if isinstance(g, Polygon) and g.distance(Point(*p)) < 1e-9]
    if not parts:
        return None
    wall = shapely.simplify(parts[0], 1e-4)
    return np.round(np.asarray(wall.exterior.coords[:-1]), 3)
