"""Artificial potential field baseline (Khatib 1986).

The robot descends ``U = U_att + sum_i U_rep,i``:

- attraction to the goal ``g`` at distance ``d = |q - g|``: a quadratic well
  ``0.5 zeta d^2`` within ``d_star`` and a cone ``zeta d_star d - 0.5 zeta
  d_star^2`` beyond (continuous gradient, bounded pull far away);
- repulsion from each obstacle ``i`` (and each arena wall) at clearance
  ``rho_i`` = distance from the robot centre to the obstacle inflated by the
  robot radius, i.e. distance to the polygon minus ``r``:
  ``0.5 eta (1/rho_i - 1/rho0)^2`` for ``rho_i <= rho0``, else 0.

The distance to a polygon is the minimum over its edges
(:func:`fuzzy_gym.geometry.point_segment_distance`), so a concave obstacle
counts once, as a whole, and the gradient points away from the single
nearest point. The negative gradient is the reference velocity, clipped to
the env's ``max_speed`` and tracked by :func:`fuzzy_gym.control.velocity_to_action`
(the same conversion as the fuzzy planner's, so only the field differs).

APF has local minima: in a U-shaped trap whose opening faces the start, the
attraction and the back wall's repulsion balance and the robot stalls
(the reason the global fuzzy planner exists). That is kept on purpose; the
optional ``escape="random_walk"`` (off by default) takes random headings for
``escape_steps`` steps after ``stall_steps`` steps of near-zero motion.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from agents.base import ScriptedPolicy
from fuzzy_gym.control import velocity_to_action
from fuzzy_gym.geometry import arena_segments, point_segment_distance, polygon_segments

__all__ = ["APFParams", "APFPolicy", "apf_velocity"]


@dataclass(frozen=True)
class APFParams:
    """Parameters of the potential field (SI units)."""

    zeta: float = 1.0  # 1/s, attractive gain: the pull is zeta * d (m/s) inside d_star
    d_star: float = 2.0  # m, radius of the quadratic well; beyond it the pull is zeta * d_star
    eta: float = 0.5  # m^3/s, repulsive gain
    rho0: float = 1.0  # m, influence distance of an obstacle (from the inflated boundary)
    rho_min: float = 1e-3  # m, clearance floor that keeps 1/rho finite on contact
    escape: str | None = (
        None  # None, or "random_walk" to leave stalls (off: APF's minima are the point)
    )
    stall_speed: float = 0.05  # m/s, |v_ref| below this counts as stalled (escape only)
    stall_steps: int = 20  # steps stalled before an escape starts
    escape_steps: int = 30  # steps of random heading per escape

    def __post_init__(self) -> None:
        for name in ("zeta", "d_star", "eta", "rho0", "rho_min"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        if self.escape not in (None, "random_walk"):
            raise ValueError(f"escape: expected None or 'random_walk', got {self.escape!r}")


def apf_velocity(
    q: np.ndarray,
    goal: np.ndarray,
    segments: np.ndarray,
    owner: np.ndarray,
    n_owners: int,
    radius: float,
    params: APFParams,
) -> np.ndarray:
    """Negative gradient of the potential at one point ``q`` (2,), m/s.

    ``segments`` ``(m, 4)`` are the edges of all obstacles and walls and
    ``owner`` ``(m,)`` the index of the obstacle each edge belongs to (walls
    count as one obstacle each): the repulsion of an obstacle uses its single
    nearest point.
    """
    q = np.asarray(q, dtype=float)[:2]
    e = q - np.asarray(goal, dtype=float)[:2]
    d = float(np.hypot(e[0], e[1]))
    p = params
    if d <= p.d_star:
        force = -p.zeta * e
    else:
        force = -p.zeta * p.d_star * e / d
    if len(segments):
        dist, nearest = point_segment_distance(q, segments)
        dist = dist[0]
        best = np.full(n_owners, np.inf)
        np.minimum.at(best, owner, dist)
        # the edge achieving each owner's minimum (first one on ties)
        hit = np.flatnonzero(dist == best[owner])
        _, first = np.unique(owner[hit], return_index=True)
        hit = hit[first]
        rho_c = dist[hit]  # distance from the centre to the polygon
        rho = np.maximum(rho_c - radius, p.rho_min)
        near = rho <= p.rho0
        if np.any(near):
            away = q - nearest[0, hit[near]]
            norm = np.maximum(rho_c[near], 1e-12)[:, None]
            grad_dir = away / norm  # unit vector from the nearest point to q
            r = rho[near][:, None]
            mag = p.eta * (1.0 / r - 1.0 / p.rho0) / (r * r)
            force = force + (mag * grad_dir).sum(axis=0)
    return force


class APFPolicy(ScriptedPolicy):
    """Potential-field agent; ``APFPolicy(env, eta=1.0, ...)`` overrides :class:`APFParams`."""

    name = "apf"
    uses_map = True  # reads the env's obstacles (evaluation reports its update time)

    def __init__(self, env: Any, seed: int | None = 0, knowledge: str = "full", **params: Any):
        super().__init__(env, knowledge)
        self.params = replace(APFParams(), **params)
        self.rng = np.random.default_rng(seed)
        self._n_obstacles = -1
        self._stalled = 0
        self._escape_left = 0
        self._escape_dir = np.zeros(2)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._n_obstacles = -1
        self._stalled = 0
        self._escape_left = 0
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def _build(self) -> None:
        u = self.unwrapped
        obstacles = [np.asarray(o, dtype=float) for o in self.known_obstacles()]
        segs = [polygon_segments([o]) for o in obstacles]
        owner = [np.full(len(s), i) for i, s in enumerate(segs)]
        walls = arena_segments(u.scenario.arena)
        n = len(obstacles)
        self._segments = np.concatenate([*segs, walls]) if segs else walls
        self._owner = np.concatenate([*owner, np.arange(n, n + 4)]).astype(int)
        self._n_owners = n + 4
        self._n_obstacles = len(obstacles)

    def velocity(self, q: np.ndarray) -> np.ndarray:
        """The field's reference velocity at ``q`` (2,), clipped to ``max_speed``, m/s."""
        u = self.unwrapped
        if self._n_obstacles != len(self.known_obstacles()):
            self._build()
        v = apf_velocity(
            q,
            u.goal,
            self._segments,
            self._owner,
            self._n_owners,
            float(u.robot_radius),
            self.params,
        )
        speed = float(np.hypot(v[0], v[1]))
        vmax = float(u.max_speed)
        return v * (vmax / speed) if speed > vmax else v

    def act(self, observation: np.ndarray | None) -> np.ndarray:
        u = self.unwrapped
        pose = np.asarray(u.robot_pose, dtype=float)
        v = self.velocity(pose[:2])
        p = self.params
        if p.escape == "random_walk":
            if self._escape_left > 0:
                self._escape_left -= 1
                v = self._escape_dir * float(u.max_speed)
            elif np.hypot(v[0], v[1]) < p.stall_speed:
                self._stalled += 1
                if self._stalled >= p.stall_steps:
                    a = self.rng.uniform(-np.pi, np.pi)
                    self._escape_dir = np.array([np.cos(a), np.sin(a)])
                    self._escape_left = p.escape_steps
                    self._stalled = 0
            else:
                self._stalled = 0
        return velocity_to_action(v, pose, float(u.max_speed), float(u.max_turn_rate))
