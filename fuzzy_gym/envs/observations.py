"""The env's observation layouts: one small class per ``obs_type``, its space and its vector.

Both start from the lidar (each range over ``lidar_range``); :class:`VectorObservation` adds
the goal's distance and bearing and the motor state, :class:`GoalObservation` (for HER) keeps
everything derived from the goal out of ``observation`` and gives the positions apart, with a
batched ``compute_reward``. The tables are in the env's docstring.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

__all__ = ["VectorObservation", "GoalObservation", "OBSERVATIONS"]


class VectorObservation:
    """``obs_type="vector"``: ``Box((n_beams + 5,))``, the lidar then the goal's distance over
    the arena diagonal, the cos and sin of its bearing in the robot frame, the forward speed
    over ``max_speed`` and the turn rate over ``max_turn_rate``."""

    def __init__(self, n_beams: int, lidar_range: float, max_speed: float,
                 max_turn_rate: float, arena: Sequence[float]):
        self.n_beams, self.lidar_range = n_beams, lidar_range
        self.max_speed, self.max_turn_rate = max_speed, max_turn_rate
        self._buf = np.zeros(n_beams + 5, dtype=np.float32)
        self.space = self._space(arena)
        self.set_goal((0.0, 0.0), 0.0, arena)

    def _space(self, arena: Sequence[float]) -> spaces.Space:
        n = self.n_beams
        low = np.concatenate([np.zeros(n + 1), [-1.0, -1.0, -1.0, -1.0]]).astype(np.float32)
        high = np.ones(n + 5, dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)

    def set_goal(self, goal: Sequence[float], tolerance: float, arena: Sequence[float]) -> None:
        """The map of the episode: its goal (m), goal tolerance (m) and arena."""
        self.goal_x, self.goal_y = goal
        self.tol2 = tolerance * tolerance
        x0, y0, x1, y1 = arena
        self.inv_diag = 1.0 / math.hypot(x1 - x0, y1 - y0)

    def reached(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` is within the goal tolerance of the goal."""
        dx, dy = x - self.goal_x, y - self.goal_y
        return dx * dx + dy * dy <= self.tol2

    def observe(self, ranges: np.ndarray, x: float, y: float, heading: float, v: float,
                w: float, distance: float):
        """The observation for lidar ``ranges`` (m), the pose, the motor state and the goal's
        ``distance`` (m)."""
        self._fill(ranges, x, y, heading, v, w, distance)
        return self._buf.copy()

    def _fill(self, ranges: np.ndarray, x: float, y: float, heading: float, v: float, w: float,
              d: float) -> None:
        buf, n = self._buf, self.n_beams
        # the float64 quotients rounded to float32, as np.divide(..., out=buf[:n]) writes them
        # (its output cast costs more than the assignment's)
        buf[:n] = ranges / self.lidar_range
        if d > 0.0:
            gx, gy = self.goal_x - x, self.goal_y - y
            c, s = math.cos(heading), math.sin(heading)
            cb, sb = (c * gx + s * gy) / d, (c * gy - s * gx) / d
        else:
            cb, sb = 1.0, 0.0
        buf[n:] = (
            min(d * self.inv_diag, 1.0),
            min(max(cb, -1.0), 1.0),
            min(max(sb, -1.0), 1.0),
            min(max(v / self.max_speed, -1.0), 1.0),
            min(max(w / self.max_turn_rate, -1.0), 1.0),
        )


class GoalObservation(VectorObservation):
    """``obs_type="goal"``: ``Dict(observation=Box((n_beams + 4,)), achieved_goal, desired_goal)``
    with nothing derived from the goal in ``observation`` (the lidar, the cos and sin of the
    heading in the world frame, the forward speed and the turn rate, scaled as above), so that
    a relabelled transition stays consistent; ``achieved_goal`` and ``desired_goal`` are the
    robot's and the goal's ``x, y`` (float32) within the arena ``arena``."""

    def _space(self, arena: Sequence[float]) -> spaces.Space:
        n = self.n_beams
        x0, y0, x1, y1 = arena
        lo, hi = np.array([x0, y0], np.float32), np.array([x1, y1], np.float32)
        robot_low = np.concatenate([np.zeros(n), -np.ones(4)]).astype(np.float32)
        return spaces.Dict(
            {
                "observation": spaces.Box(robot_low, np.ones(n + 4, np.float32),
                                          dtype=np.float32),
                "achieved_goal": spaces.Box(lo, hi, dtype=np.float32),
                "desired_goal": spaces.Box(lo, hi, dtype=np.float32),
            }
        )

    def set_goal(self, goal: Sequence[float], tolerance: float, arena: Sequence[float]) -> None:
        super().set_goal(goal, tolerance, arena)
        self.goal32 = (float(np.float32(self.goal_x)), float(np.float32(self.goal_y)))

    def reached(self, x: float, y: float) -> bool:
        """The test :meth:`compute_reward` makes: float64 arithmetic on the float32 positions."""
        dx = float(np.float32(x)) - self.goal32[0]
        dy = float(np.float32(y)) - self.goal32[1]
        return dx * dx + dy * dy <= self.tol2

    def observe(self, ranges: np.ndarray, x: float, y: float, heading: float, v: float,
                w: float, distance: float):
        self._fill(ranges, x, y, heading, v, w, distance)
        buf, n = self._buf, self.n_beams
        robot = np.empty(n + 4, dtype=np.float32)
        robot[:n] = buf[:n]
        robot[n:] = (math.cos(heading), math.sin(heading), buf[n + 3], buf[n + 4])
        return {
            "observation": robot,
            "achieved_goal": np.array([x, y], dtype=np.float32),
            "desired_goal": np.array(self.goal32, dtype=np.float32),
        }

    def compute_reward(self, achieved_goal, desired_goal, info) -> float | np.ndarray:
        """0 where ``achieved_goal`` is within the goal tolerance of ``desired_goal``, else -1;
        ``(2,)`` arrays give a float, ``(k, 2)`` arrays a ``(k,)`` array; ``info`` is ignored."""
        a = np.asarray(achieved_goal, dtype=np.float32).astype(np.float64)
        d = np.asarray(desired_goal, dtype=np.float32).astype(np.float64)
        dx, dy = a[..., 0] - d[..., 0], a[..., 1] - d[..., 1]
        r = np.where(dx * dx + dy * dy <= self.tol2, 0.0, -1.0)
        return float(r) if r.ndim == 0 else r


#: the layout of each ``obs_type``
OBSERVATIONS = {"vector": VectorObservation, "goal": GoalObservation}
