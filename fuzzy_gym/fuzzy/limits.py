"""How large a map the fuzzy planner takes: its work is bounded up front.

The planner's construction samples every boundary (arena walls and obstacles) every
``spacing`` metres (the crisp graph is the Voronoi diagram of those samples) and lays grids
of 0.5 m cells over the arena (the surfaces each point can face). Time and memory grow with
the number of samples and of cells, so both are capped; a map beyond a cap is refused before
any work, with the field, the count and the cap (:func:`check_planner_size`). The grids'
reach is set by the map's largest clearance (known once the crisp graph is built), so the
(cell, surface) pairs are capped there (:func:`check_grid_pairs`): obstacles clustered in a
large open arena each reach most of it.

Why these caps: the Voronoi diagram, its passage tests and the grids grow about linearly
with the samples, the cells and the (cell, surface) pairs, so capping those three bounds the
build's time and memory before it starts; they are sized so that the largest maps accepted
(an empty arena at :data:`MAX_ARENA_AREA`, hundreds of obstacles over 200 m x 200 m) build in
seconds and under a gigabyte. ``fuzzy-gym bench limits`` builds such maps and reports the
time and peak memory of each.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzy_gym.scenario import ScenarioError

__all__ = ["sample_spacing", "MAX_ARENA_AREA", "MAX_BOUNDARY_SAMPLES", "MAX_GRID_PAIRS",
           "GRID_CELL", "boundary_samples", "check_planner_size", "grid_pairs_bound",
           "check_grid_pairs"]

GRID_CELL = 0.5  # m, the cell of the planner's surface grids
MAX_ARENA_AREA = 250_000.0  # m^2 (500 m x 500 m): 1,000,000 cells of GRID_CELL
MAX_BOUNDARY_SAMPLES = 100_000  # boundary samples of the crisp graph's Voronoi diagram
# (cell, surface) pairs the surface grid may weigh (about 80 bytes each at its peak)
MAX_GRID_PAIRS = 10_000_000


def sample_spacing(robot_radius: float, spacing: float | None = None) -> float:
    """The boundary sampling of the crisp graph: ``spacing`` if given, else half the robot
    radius, and not below 2 cm (:class:`~fuzzy_gym.FuzzyParams`' ``spacing``)."""
    return float(spacing) if spacing else max(float(robot_radius) / 2.0, 0.02)


def _perimeter(vertices: np.ndarray) -> float:
    v = np.asarray(vertices, dtype=float)
    return float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum())


def boundary_samples(arena, obstacles, spacing: float) -> int:
    """About how many boundary samples the crisp graph needs: the walls' and the obstacles'
    perimeters over ``spacing`` (one sample per ``spacing`` metres, each vertex one more)."""
    xmin, ymin, xmax, ymax = (float(x) for x in arena)
    total = 2.0 * ((xmax - xmin) + (ymax - ymin)) / spacing + 4
    for v in obstacles:
        total += _perimeter(v) / spacing + len(v)
    return int(math.ceil(total))


def _samples_share(obstacles, spacing: float, flat: tuple | None = None) -> float:
    """The obstacles' part of :func:`boundary_samples` (their perimeters over ``spacing`` plus
    their vertices), every perimeter in one pass over all of them; ``flat = (vertices,
    sizes)``: their float vertices in one array and how many each has, where known."""
    if not len(obstacles):
        return 0.0
    if flat is None:
        v = [np.asarray(o, dtype=float).reshape(-1, 2) for o in obstacles]
        flat, size = np.concatenate(v), np.array([len(o) for o in v])
    else:
        flat, size = flat
    nxt = np.arange(1, len(flat) + 1)
    nxt[np.cumsum(size) - 1] = np.cumsum(size) - size  # each ring's last vertex to its first
    return float(np.linalg.norm(flat[nxt] - flat, axis=1).sum() / spacing + len(flat))


def _samples_bound(arena, share: float, spacing: float) -> float:
    """An upper bound of :func:`boundary_samples` from the obstacles' ``share``
    (:func:`_samples_share`, or sums of it): a margin far above the rounding of either sum."""
    xmin, ymin, xmax, ymax = (float(x) for x in arena)
    total = 2.0 * ((xmax - xmin) + (ymax - ymin)) / spacing + 4 + share
    return total * (1 + 1e-9) + 1 if math.isfinite(total) else math.inf


def check_planner_size(arena, obstacles, spacing: float, added: int = 0,
                       known: tuple[int, float] | None = None,
                       flat: tuple | None = None) -> float:
    """Refuse a map the planner cannot build within its caps (``ScenarioError`` naming ``arena``
    or ``obstacles``, with the count and the cap); ``added`` names the obstacle being added
    (``obstacle``) rather than the map. Returns the obstacles' share of the samples' bound,
    which a later check of the same obstacles and more takes as ``known = (count, share)``:
    the first ``count`` obstacles' share, not summed again. ``flat``: ``(vertices, sizes)`` of
    the obstacles (without ``known``) as float arrays, where already made."""
    xmin, ymin, xmax, ymax = (float(x) for x in arena)
    area = (xmax - xmin) * (ymax - ymin)
    if area > MAX_ARENA_AREA:
        raise ScenarioError("arena", f"{area:,.0f} m^2 is more than the fuzzy planner's limit of "
                                     f"{MAX_ARENA_AREA:,.0f} m^2 (500 m x 500 m: its grids of "
                                     f"{GRID_CELL} m cells would need "
                                     f"{math.ceil(area / GRID_CELL ** 2):,} cells)")
    count, share = (0, 0.0) if known is None else known
    share += _samples_share(obstacles[count:], spacing, flat if known is None else None)
    if _samples_bound(arena, share, spacing) <= MAX_BOUNDARY_SAMPLES:
        return share  # the count is below the cap by more than its rounding: no exact count
    n = boundary_samples(arena, obstacles, spacing)
    if n > MAX_BOUNDARY_SAMPLES:
        field = "obstacle" if added else "obstacles"
        raise ScenarioError(field, f"the walls and obstacles need {n:,} boundary samples at "
                                   f"{spacing:g} m spacing, more than the fuzzy planner's limit of "
                                   f"{MAX_BOUNDARY_SAMPLES:,}")
    return share


def grid_pairs_bound(seg_a: np.ndarray, seg_b: np.ndarray, arena, reach: float,
                     cell: float = GRID_CELL) -> int:
    """The (cell, surface) pairs the surface grid weighs: for each surface (padded segment
    arrays ``(K, E, 2)``), the cells of its bounding box grown by ``reach``, clipped to the
    arena. The reach is set by the largest clearance of the map, so obstacles clustered in a
    corner of a large open arena make every surface reach most of the arena."""
    if len(seg_a) == 0:
        return 0
    xmin, ymin, xmax, ymax = (float(x) for x in arena)
    nx, ny = max(1, math.ceil((xmax - xmin) / cell)), max(1, math.ceil((ymax - ymin) / cell))
    ends = np.concatenate([seg_a, seg_b], axis=1)
    # (K, 2, 2): the box's low and high corner, each as cell columns (x) and rows (y)
    box = np.stack([ends.min(axis=1) - reach, ends.max(axis=1) + reach], axis=1)
    ij = np.clip(np.floor((box - (xmin, ymin)) / cell), 0, (nx - 1, ny - 1))
    span = ij[:, 1] - ij[:, 0] + 1
    return int((span[:, 0] * span[:, 1]).sum())


def check_grid_pairs(n: int, reach: float, field: str = "obstacles") -> None:
    """Refuse a surface grid of more than :data:`MAX_GRID_PAIRS` pairs (``ScenarioError``)."""
    if n > MAX_GRID_PAIRS:
        raise ScenarioError(field, f"the planner's surface grid would weigh {n:,} (cell, surface) "
                                   f"pairs, more than its limit of {MAX_GRID_PAIRS:,}: the largest "
                                   f"free space sets a reach of {reach:.3g} m for every surface "
                                   f"(obstacles spread over the arena, or a smaller arena, fit)")
