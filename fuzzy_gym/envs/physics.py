"""The env's physics: a pymunk unicycle robot among static polygon obstacles.

The robot is a dynamic, frictionless disc dragged by a kinematic control body through a
``PivotJoint`` (velocity matching only, force limited, so obstacles win) and a ``GearJoint``,
as in pymunk's top-down ``tank.py`` example. Obstacles are static ``pymunk.Poly`` pieces
(the convex parts of each polygon: ``Poly`` alone would take a concave list's hull), the
arena border four static segments. ``docs/env.md`` gives the reasons for each choice.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pymunk

__all__ = ["Physics", "walled_space", "substeps_for"]

_ROBOT, _OBSTACLE = 1, 2  # pymunk collision types
# the setters of pymunk's body properties, called straight: a body's ``__setattr__`` (pymunk's
# typing mixin) goes through ``super().__setattr__`` first, which triples the cost of a step's
# four velocity settings; the setters themselves are the same
_SET_VELOCITY = pymunk.Body.velocity.fset
_SET_ANGULAR_VELOCITY = pymunk.Body.angular_velocity.fset
# and the properties a new world sets (a shape's collision type on every obstacle part of a new
# map, the space's, the robot's bodies' and joints'): the same setters, once each
_SET_COLLISION_TYPE = pymunk.Shape.collision_type.fset
_SET_COLLISION_SLOP = pymunk.Space.collision_slop.fset
_SET_POSITION = pymunk.Body.position.fset
_SET_ANGLE = pymunk.Body.angle.fset
_SET_MAX_BIAS = pymunk.Constraint.max_bias.fset
_SET_MAX_FORCE = pymunk.Constraint.max_force.fset
_SET_ERROR_BIAS = pymunk.Constraint.error_bias.fset
# the transform pymunk.Poly applies to its vertices when given none (an immutable tuple)
_IDENTITY = pymunk.Transform.identity()
#: robot radii one physics step may travel at most (the anti-tunnelling bound)
MAX_STEP_TRAVEL = 0.25
#: physics steps per env step, beyond which one step would take seconds
MAX_SUBSTEPS = 1000


def substeps_for(substeps: int, max_speed: float, dt: float, radius: float) -> int:
    """Physics steps per env step: ``substeps``, raised so that one travels at most
    ``MAX_STEP_TRAVEL`` radii at ``max_speed``; more than ``MAX_SUBSTEPS`` is a ``ValueError``
    naming ``max_speed, dt``."""
    n_sub = max(substeps, math.ceil(max_speed * dt / (MAX_STEP_TRAVEL * radius)))
    if n_sub > MAX_SUBSTEPS:
        raise ValueError(
            f"max_speed, dt: one step travels up to {max_speed * dt:.3g} m, "
            f"{n_sub} physics substeps for a {radius} m robot "
            f"(at most {MAX_SUBSTEPS}); lower max_speed or dt")
    return n_sub


def walled_space(arena: Sequence[float]) -> pymunk.Space:
    """A gravity-free pymunk space (collision slop 0.1 mm) walled by the arena's four edges.

    A new pymunk space has no gravity and 10 solver iterations, a new shape no friction and no
    elasticity: those are the values wanted, and are not set again."""
    space = pymunk.Space()
    # m of overlap tolerated (pymunk's default, 0.1, is pixel-sized)
    _SET_COLLISION_SLOP(space, 1e-4)
    x0, y0, x1, y1 = arena
    body = space.static_body
    walls = []
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):
        seg = pymunk.Segment(body, a, b, 0.0)
        _SET_COLLISION_TYPE(seg, _OBSTACLE)
        walls.append(seg)
    space.add(*walls)
    return space


class Physics:
    """The pymunk world of one episode: the walled space, the obstacles' shapes, the robot and
    its motors.

    Parameters
    ----------
    arena, start, radius : the scenario's arena, robot start ``(x, y, heading)`` and radius (m).
    parts : the convex parts of the obstacles present at the start (CCW ``(k, 2)`` arrays).
    max_speed, max_turn_rate, max_accel, max_angular_accel : the motor limits (m/s, rad/s,
        m/s^2, rad/s^2).
    dt : seconds per env step; ``substeps`` the least physics steps per env step.
    mass : the robot's mass (kg).

    The motor state ``v`` (m/s) and ``w`` (rad/s) moves toward each command by at most
    ``max_accel dt`` and ``max_angular_accel dt`` per env step; ``contact`` says whether the
    last :meth:`drive` touched an obstacle or a wall.
    """

    def __init__(self, arena: Sequence[float], start: Sequence[float], radius: float,
                 parts: Sequence[np.ndarray], *, max_speed: float, max_turn_rate: float,
                 max_accel: float, max_angular_accel: float, dt: float, substeps: int,
                 mass: float):
        self.radius = radius
        self.max_speed, self.max_turn_rate, self.dt = max_speed, max_turn_rate, dt
        self.n_sub = substeps_for(substeps, max_speed, dt, radius)
        self.h = dt / self.n_sub  # s per physics step
        self.dv = max_accel * dt
        self.dw = max_angular_accel * dt
        self.v = self.w = 0.0
        self.space = walled_space(arena)
        self.add_parts(parts)
        self.body, self.ctrl, self.disc = self._add_robot(start, mass, max_accel,
                                                          max_angular_accel)
        self.contact = False

    def drive(self, a0: float, a1: float) -> bool:
        """One env step of the clipped command ``a0`` (speed), ``a1`` (turn) in ``[-1, 1]``:
        the acceleration limits, then the exact unicycle motion over ``n_sub`` physics steps;
        whether the robot touched anything."""
        v, w = self.v, self.w
        v += min(max(a0 * self.max_speed - v, -self.dv), self.dv)
        w += min(max(a1 * self.max_turn_rate - w, -self.dw), self.dw)
        self.v, self.w = v, w
        # Exact unicycle step for constant (v, w): the chord of the arc, along the mid-step
        # heading, of length v dt sinc(w dt / 2). The control body carries that velocity for
        # the whole step; the disc follows through the joints unless an obstacle stops it.
        half = 0.5 * w * self.dt
        speed = v * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
        mid = self.body.angle + half
        vel = (speed * math.cos(mid), speed * math.sin(mid))
        _SET_VELOCITY(self.ctrl, vel)
        _SET_ANGULAR_VELOCITY(self.ctrl, w)
        if not self.contact:
            # Chipmunk moves bodies with the velocity of the previous physics step before it
            # solves the joints: give the disc its new velocity now, so no substep lags behind.
            # (Not while touching: that would push it into the obstacle; the joints drive it.)
            _SET_VELOCITY(self.body, vel)
            _SET_ANGULAR_VELOCITY(self.body, w)
        self.contact = False
        step, h = self.space.step, self.h
        for _ in range(self.n_sub):
            step(h)
            if self.contact:
                self._push_out()
        return self.contact

    def add_parts(self, parts: Sequence[np.ndarray]) -> None:
        """Static frictionless shapes for convex CCW parts (pymunk's shapes have no friction
        and no elasticity unless set)."""
        shapes = []
        body = self.space.static_body
        for p in parts:
            poly = pymunk.Poly(body, p.tolist(), _IDENTITY, 0.0)
            _SET_COLLISION_TYPE(poly, _OBSTACLE)
            shapes.append(poly)
        self.space.add(*shapes)

    def _add_robot(self, start: Sequence[float], m: float, max_accel: float,
                   max_angular_accel: float) -> tuple[pymunk.Body, pymunk.Body, pymunk.Circle]:
        """The robot's disc and control body, joined, put in the space at ``start``."""
        space, r = self.space, self.radius
        body = pymunk.Body(m, pymunk.moment_for_circle(m, 0.0, r))
        sx, sy, sh = start
        _SET_POSITION(body, (sx, sy))
        _SET_ANGLE(body, sh)
        disc = pymunk.Circle(body, r)  # no friction, no elasticity (a new shape's)
        _SET_COLLISION_TYPE(disc, _ROBOT)
        ctrl = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        _SET_POSITION(ctrl, (sx, sy))
        _SET_ANGLE(ctrl, sh)
        pivot = pymunk.PivotJoint(ctrl, body, (0.0, 0.0), (0.0, 0.0))
        _SET_MAX_BIAS(pivot, 0.0)  # velocity matching only, no position correction
        # motor force: ten times what the largest velocity change of one env step needs within
        # one physics step, and no more, so that contacts win over it at any setting: the speed
        # swings by min(max_accel dt, 2 max_speed) at most, its direction turns by the step's
        # heading change (a unit vector moves by 2 at most)
        dv = min(max_accel * self.dt, 2.0 * self.max_speed) + self.max_speed * min(
            self.max_turn_rate * self.dt, 2.0)
        _SET_MAX_FORCE(pivot, 10.0 * m * dv / self.h)
        gear = pymunk.GearJoint(ctrl, body, 0.0, 1.0)
        _SET_MAX_BIAS(gear, 0.0)
        _SET_ERROR_BIAS(gear, 0.0)
        _SET_MAX_FORCE(gear, 10.0 * body.moment * min(max_angular_accel * self.dt,
                                                      2.0 * self.max_turn_rate) / self.h)
        space.add(body, disc, ctrl, pivot, gear)
        space.on_collision(_ROBOT, _OBSTACLE, begin=self._on_contact, pre_solve=self._on_contact)
        return body, ctrl, disc

    def _push_out(self) -> None:
        """Move the disc out of what it overlaps and drop its velocity into it (after a physics
        step with a contact), so that the overlap after every physics step stays within the
        collision slop, whatever the speed and acceleration limits.

        Depth and direction come from each obstacle's exact distance to the disc's centre
        (``point_query``; Chipmunk's contact normal is wrong for a centre on the line of an
        edge next to its corner), the deepest overlap first, re-measured after each move (a
        seam of two convex parts is not pushed twice)."""
        body, r, slop = self.body, self.radius, self.space.collision_slop
        for _ in range(4):
            deepest, away = 0.0, None
            for info in self.space.shape_query(self.disc):
                shape = info.shape
                if shape is None or shape.sensor or shape.collision_type != _OBSTACLE:
                    continue
                near = shape.point_query(body.position)
                depth = r - near.distance - slop
                if depth > deepest:
                    deepest, away = depth, near.gradient  # unit, out of the obstacle
            if away is None:
                return
            px, py = body.position
            body.position = (px + away.x * deepest, py + away.y * deepest)
            vx, vy = body.velocity
            into = -(vx * away.x + vy * away.y)
            if into > 0.0:
                body.velocity = (vx + into * away.x, vy + into * away.y)

    def _on_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        self.contact = True  # process_collision stays True: the contact is solved
