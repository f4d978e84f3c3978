"""Global convergence of the reference field (paper, Section 5: "does not fall into local minima").

The field of eq. 17 is integrated for a point robot from every free cell of
a grid, all starts at once (vectorised), and each start is classified as
reaching the goal, leaving the free space (a collision) or stalling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from fuzzy_gym.scenario import Scenario, load_scenario

__all__ = ["ConvergenceReport", "convergence_map", "STILL_WINDOW", "STILL_DISTANCE"]

STILL_WINDOW = 100  # iterations
STILL_DISTANCE = 0.05  # steps: a point that moves less than this in a window is stalled at once


@dataclass
class ConvergenceReport:
    starts: np.ndarray  # (n, 2) grid starts in the free space
    reached: np.ndarray  # (n,) bool
    collided: np.ndarray  # (n,) bool
    ends: np.ndarray  # (n, 2) where each start ended

    @property
    def fraction(self) -> float:
        """Share of the starts that reached the goal."""
        return float(self.reached.mean()) if len(self.reached) else 1.0

    @property
    def stalled(self) -> np.ndarray:
        return ~self.reached & ~self.collided


def convergence_map(planner, scenario: Scenario | str, spacing: float = 0.5, step: float = 0.1,
                    max_iter: int | None = None, starts=None,
                    threads: int = 1) -> ConvergenceReport:
    """Integrate ``planner.velocity`` from a ``spacing`` grid of free cells (cell centres), or
    from given ``starts (n, 2)`` (those outside the free space are dropped).

    Starts in a component of the free space other than the goal's are dropped too (no path
    joins them to the goal). Each iteration moves every live point ``step`` metres along the
    field's direction (less where the field slows near the goal); a point stops when it
    is within the goal tolerance, leaves the free space of the inflated
    obstacles, or when ``max_iter`` (default: room for 3 times the arena's
    perimeter) runs out, which counts as a stall; so does moving less than
    ``STILL_DISTANCE`` steps in ``STILL_WINDOW`` iterations (a sink: it is stopped
    there). ``threads`` is passed to :meth:`~fuzzy_gym.FuzzyPlanner.velocity`.
    """
    s = load_scenario(scenario)
    x0, y0, x1, y1 = s.arena
    if starts is None:
        xs, ys = np.arange(x0 + spacing / 2, x1, spacing), np.arange(y0 + spacing / 2, y1, spacing)
        X, Y = np.meshgrid(xs, ys)
        starts = np.c_[X.ravel(), Y.ravel()]
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    free = s.free_space()
    starts = starts[shapely.contains_xy(free, starts[:, 0], starts[:, 1])]
    parts = list(getattr(free, "geoms", [free]))
    if len(parts) > 1:  # starts that no path joins to the goal are no test of the field
        goal = shapely.Point(s.goal)
        home = min(parts, key=lambda g: g.distance(goal))
        starts = starts[shapely.contains_xy(home, starts[:, 0], starts[:, 1])]
    if max_iter is None:
        max_iter = int(3 * 2 * ((x1 - x0) + (y1 - y0)) / step)
    p = starts.copy()
    alive = np.ones(len(p), bool)
    reached = np.zeros(len(p), bool)
    collided = np.zeros(len(p), bool)
    v_ref = planner.params.v_att
    checkpoint = p.copy()
    for it in range(max_iter):
        # a point that has not moved for a window is held in a sink
        if it % STILL_WINDOW == 0 and it:
            still = alive & (np.linalg.norm(p - checkpoint, axis=1) < STILL_DISTANCE * step)
            alive &= ~still
            checkpoint = p.copy()
        idx = np.flatnonzero(alive)
        if not len(idx):
            break
        v = planner.velocity(p[idx], threads=threads)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        move = (np.divide(v, speed, out=np.zeros_like(v), where=speed > 1e-12)
                * np.minimum(1.0, speed / v_ref))
        p[idx] += step * move
        at_goal = np.linalg.norm(p[idx] - s.goal_xy, axis=1) <= s.goal_tolerance
        out = ~shapely.contains_xy(free, p[idx, 0], p[idx, 1])
        reached[idx[at_goal]] = True
        collided[idx[out & ~at_goal]] = True
        alive[idx[at_goal | out]] = False
    return ConvergenceReport(starts, reached, collided, p)
