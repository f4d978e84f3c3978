"""The navigation environment: a pymunk unicycle robot with a lidar among polygon obstacles."""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces
from shapely.geometry import Point, Polygon

from fuzzy_gym.checks import is_integer, is_real
from fuzzy_gym.generate import generate_scenario
from fuzzy_gym.geometry import SegmentScene, convex_parts
from fuzzy_gym.render import Renderer
from fuzzy_gym.scenario import (
    Scenario,
    ScenarioError,
    check_polygon,
    connected,
    free_space,
    load_scenario,
)

__all__ = ["FuzzyNavEnv"]

_ROBOT, _OBSTACLE = 1, 2  # pymunk collision types


class FuzzyNavEnv(gym.Env):
    """
    ## Description

    A disc robot driven as a unicycle (forward speed and turn rate, no sideways
    slip) must reach a goal in a walled arena of polygon obstacles, concave
    ones included, seeing the world through a 360-degree lidar. The map is a
    scenario file (``fuzzy_gym/scenarios/*.yaml``), a dict, a
    :class:`~fuzzy_gym.Scenario`, or a fresh random map at every reset. It is
    the testbed of the global fuzzy path planner (``fuzzy_gym.fuzzy``): the
    planner is given the map (``env.scenario``, ``env.obstacles``) and steers
    the robot through :func:`fuzzy_gym.control.velocity_to_action`.

    Physics is pymunk: the robot is a dynamic, frictionless disc (1 kg) dragged
    by a kinematic control body through a ``PivotJoint`` (velocity matching
    only, force limited, so obstacles win) and a ``GearJoint``, as in pymunk's
    top-down ``tank.py`` example; when the disc is free, it is also given the
    step's velocity directly, since Chipmunk moves bodies before it solves
    joints and the first substep would otherwise lag. Obstacles are static
    ``pymunk.Poly`` pieces (concave polygons split by
    ``geometry.convex_parts``: ``Poly`` alone would take the hull); the arena
    border is four static segments; ``collision_slop`` is 0.1 mm. Contacts are
    seen by ``space.on_collision`` callbacks. The motor's force is ten times what
    the largest velocity change of one step needs (the speed swings by at most
    ``min(max_accel dt, 2 max_speed)``), so no acceleration or turn limit makes it
    outforce a contact, and after a physics step with a contact the disc is moved
    out of what it overlaps (beyond the slop) and loses its velocity into it: with a
    physics step travelling at most a quarter radius, the disc never goes more than
    that into a wall, its centre never into one. The lidar casts against exactly
    the boundary edges of those shapes (``geometry.SegmentScene``). Lengths
    are metres, angles radians, time seconds.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``:

    | Index | Action                | Scaled to                                   |
    |-------|-----------------------|---------------------------------------------|
    | 0     | forward speed command | ``a[0] * max_speed`` m/s (negative: reverse) |
    | 1     | turn rate command     | ``a[1] * max_turn_rate`` rad/s (CCW > 0)     |

    Values beyond ``[-1, 1]`` are clipped; anything but two finite real numbers (a third
    entry, strings, bools, a ``(1, 2)`` array, NaN) is a ``ValueError`` naming ``action``.

    The commands pass through acceleration limits (``max_accel``,
    ``max_angular_accel``): the speed and turn rate move toward them by at most
    ``max_accel * dt`` and ``max_angular_accel * dt`` per step, then hold for
    the step. In free space each step is the exact unicycle motion for that
    constant speed and turn rate (end pose on the arc; between substeps the disc
    runs along the arc's chord, which its round shape makes harmless).

    ## Observation Space

    ``obs_type="vector"`` (default): ``Box(low, high, (n_beams + 5,), float32)``

    | Index          | Observation                                           | Min | Max |
    |----------------|-------------------------------------------------------|-----|-----|
    | 0 .. n-1       | lidar range of beam i / ``lidar_range``; beam i points | 0   | 1   |
    |                | at ``2 pi i / n`` rad from the heading (CCW), from the |     |     |
    |                | robot centre                                           |     |     |
    | n              | distance to the goal / arena diagonal                 | 0   | 1   |
    | n+1            | cos of the goal bearing in the robot frame            | -1  | 1   |
    | n+2            | sin of the goal bearing in the robot frame            | -1  | 1   |
    | n+3            | forward speed / ``max_speed`` (after the acceleration | -1  | 1   |
    |                | limits; ``robot_velocity[0]``)                        |     |     |
    | n+4            | turn rate / ``max_turn_rate`` (``robot_velocity[1]``) | -1  | 1   |

    ``obs_type="goal"``: ``Dict(observation=Box((n_beams + 4,)), achieved_goal=Box(arena, (2,)),
    desired_goal=Box(arena, (2,)))`` with the robot's and the goal's ``x, y`` (float32), and a
    batched ``compute_reward(achieved_goal, desired_goal, info)`` for hindsight relabelling
    (SB3 ``HerReplayBuffer``); only goal instances have it, since SB3 takes its presence to mean
    a goal env. As in Gymnasium-Robotics, ``observation`` holds nothing derived from the goal
    (a relabelled transition stays consistent): the lidar (0 .. n-1 as above), then the cos and
    sin of the heading in the world frame (n, n+1; the policy relates ``achieved_goal`` and
    ``desired_goal`` through them), the forward speed and the turn rate (n+2, n+3, as above).

    ## Rewards

    ``reward_type="dense"`` (default), the sum of named terms (``info["rewards"]``):

    - ``progress``: ``PROGRESS_COEF * (previous distance - distance)`` to the goal (1 per metre);
    - ``success``: ``SUCCESS_BONUS`` (+10) on the step the goal is reached;
    - ``collision``: ``COLLISION_PENALTY`` (-10) on every step with contact;
    - ``time``: ``TIME_PENALTY`` (-0.01) every step.

    ``reward_type="sparse"``: one term ``sparse``, 0 on success and -1
    otherwise (no collision term, so that ``compute_reward`` of the goal
    achieved and desired reproduces it exactly). With sparse rewards and
    ``collision="terminate"`` a crash ends the -1 stream early; prefer
    ``collision="penalize"`` there, or watch ``info["cost"]``.

    ## Starting State

    The scenario's ``robot.start`` (``x, y, heading``) exactly, at rest. With
    ``random_map=True`` every reset draws a new map (start and goal included)
    with :func:`fuzzy_gym.generate_scenario` from ``self.np_random``.

    ## Episode End

    1. Termination: the robot centre is within ``goal_tolerance`` of the goal
       (``info["is_success"]``).
    2. Termination: the robot touched an obstacle or a wall during the step
       and ``collision="terminate"`` (``collision="penalize"`` goes on).
    3. Truncation: an event of the scenario would close every way from the robot to the
       goal when it fires (it is not applied; ``info["event_refused"]`` says which and why).
    4. Truncation: ``step_count`` reaches the scenario's ``max_steps``. The
       env truncates by itself, because the limit belongs to the scenario,
       which is a constructor argument; the registered ids therefore set no
       ``max_episode_steps`` (``gym.make(..., max_episode_steps=N)`` still adds
       a ``TimeLimit`` if you want a shorter one).

    ``info`` at reset and at every step: ``is_success`` (bool), ``collision``
    (bool, contact during this step), ``cost`` (1.0 on contact else 0.0),
    ``distance_to_goal`` (m, centre to goal), ``clearance`` (m, robot edge to
    the nearest obstacle or wall, clipped at 0), ``rewards`` (dict of floats),
    ``events`` (tuple of the indices of the scenario's events that fired on this step).

    ## Events

    A scenario's ``events`` add obstacles during the episode (``at_step: N``: once
    ``step_count >= N``, 0 at reset; ``when_near: D``: once the robot's centre is within D
    metres of the polygon). They are checked after the physics of each step (and at reset)
    and applied before the step's observation, so the lidar sees a new obstacle at once: the
    physics shapes, the lidar's segments and :attr:`obstacles` change; ``reset`` restores
    the scenario's initial map. The rule for an event that cannot fire as it is:

    - its polygon would come within the robot radius of the robot: it waits, step after step,
      until the robot is clear (``info["events_waiting"]`` lists it meanwhile);
    - it would come within the robot radius of the goal: refused when the scenario loads;
    - it would close every way from the robot (where it is when the event fires) to the goal:
      not applied, and the episode ends truncated (``info["event_refused"]``).

    ## Arguments

    ```python
    import gymnasium as gym
    import fuzzy_gym

    env = gym.make("FuzzyNav-v0", scenario="u_trap", n_beams=64, render_mode="rgb_array")
    ```

    | Parameter           | Type                         | Default       | Description             |
    |---------------------|------------------------------|---------------|-------------------------|
    | `scenario`          | path, name, dict, `Scenario` | `"default"`   | the map (a bare name    |
    |                     |                              |               | loads a bundled         |
    |                     |                              |               | scenario)               |
    | `n_beams`           | int                          | `32`          | lidar beams, evenly     |
    |                     |                              |               | spaced over 360 degrees |
    | `lidar_range`       | float                        | `5.0`         | lidar range (m)         |
    | `obs_type`          | `"vector"`, `"goal"`         | `"vector"`    | flat vector or          |
    |                     |                              |               | goal-conditioned Dict   |
    | `reward_type`       | `"dense"`, `"sparse"`        | `"dense"`     | see Rewards             |
    | `collision`         | `"terminate"`, `"penalize"`  | `"terminate"` | what contact does       |
    | `max_speed`         | float                        | `1.0`         | forward speed at        |
    |                     |                              |               | ``a[0] = 1`` (m/s)      |
    | `max_turn_rate`     | float                        | `2.0`         | turn rate at            |
    |                     |                              |               | ``a[1] = 1`` (rad/s)    |
    | `max_accel`         | float                        | `2.0`         | forward acceleration    |
    |                     |                              |               | limit (m/s^2)           |
    | `max_angular_accel` | float                        | `8.0`         | angular acceleration    |
    |                     |                              |               | limit (rad/s^2)         |
    | `dt`                | float                        | `0.1`         | seconds per env step    |
    | `substeps`          | int                          | `4`           | physics steps per env   |
    |                     |                              |               | step (a minimum: raised |
    |                     |                              |               | so the robot moves at   |
    |                     |                              |               | most a quarter radius   |
    |                     |                              |               | per physics step)       |
    | `random_map`        | bool                         | `False`       | draw a new map at every |
    |                     |                              |               | reset                   |
    | `map_kwargs`        | dict or None                 | `None`        | keyword arguments of    |
    |                     |                              |               | ``generate_scenario``   |
    | `render_mode`       | `"human"`, `"rgb_array"`,    | `None`        | pygame window or frames |
    |                     | None                         |               |                         |

    ``reset(options={"scenario": X})`` switches to scenario ``X`` (any form
    above) from that reset on (with ``random_map``, for that reset only).

    Public read-only state for planners: ``scenario``, ``obstacles``,
    ``robot_pose``, ``robot_velocity``, ``robot_radius``, ``goal``,
    ``max_speed``, ``max_turn_rate``, ``dt``, ``step_count``,
    ``lidar_ranges``, ``lidar_hits`` (which obstacle each beam hit), ``beam_angles``; and
    :meth:`add_obstacle`.

    ## Version History

    - v0: initial version (pymunk 7 physics, numpy lidar).
    - v0, 16 Dec 2026: ``obs_type="goal"``'s ``observation`` no longer holds the goal's distance and
      bearing (they made HER's relabelled transitions inconsistent); ``FuzzyNavGoal-v0`` episodes
      end at 500 steps; scenario events; ``lidar_hits``; ``info["events"]``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    PROGRESS_COEF = 1.0  # reward per metre of progress toward the goal
    SUCCESS_BONUS = 10.0  # reward on reaching the goal
    COLLISION_PENALTY = -10.0  # reward on every step with contact
    TIME_PENALTY = -0.01  # reward every step
    ROBOT_MASS = 1.0  # kg
    _MAX_STEP_TRAVEL = 0.25  # robot radii per physics step (anti-tunnelling bound)
    _MAX_SUBSTEPS = 1000  # physics steps per env step, beyond which a step would take seconds

    def __init__(
        self,
        scenario: str | os.PathLike | Mapping | Scenario | None = None,
        n_beams: int = 32,
        lidar_range: float = 5.0,
        obs_type: str = "vector",
        reward_type: str = "dense",
        collision: str = "terminate",
        max_speed: float = 1.0,
        max_turn_rate: float = 2.0,
        max_accel: float = 2.0,
        max_angular_accel: float = 8.0,
        dt: float = 0.1,
        substeps: int = 4,
        random_map: bool = False,
        map_kwargs: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
    ):
        """Check the arguments (class doc, "Arguments"), load the scenario and build its world."""
        self.n_beams = _positive_int("n_beams", n_beams)
        self.lidar_range = _positive_float("lidar_range", lidar_range)
        self.obs_type = _choice("obs_type", obs_type, ("vector", "goal"))
        self.reward_type = _choice("reward_type", reward_type, ("dense", "sparse"))
        self.collision = _choice("collision", collision, ("terminate", "penalize"))
        self._max_speed = _positive_float("max_speed", max_speed)
        self._max_turn_rate = _positive_float("max_turn_rate", max_turn_rate)
        self.max_accel = _positive_float("max_accel", max_accel)
        self.max_angular_accel = _positive_float("max_angular_accel", max_angular_accel)
        self._dt = _positive_float("dt", dt)
        self.substeps = _positive_int("substeps", substeps)
        if self.substeps > self._MAX_SUBSTEPS:
            raise ValueError(f"substeps: at most {self._MAX_SUBSTEPS}, got {self.substeps}")
        self.random_map = _bool("random_map", random_map)
        self.map_kwargs = _map_kwargs(map_kwargs, self.random_map)
        self.render_mode = _render_mode(render_mode, self.metadata["render_modes"])
        self.metadata = {**type(self).metadata, "render_fps": max(1, int(round(1.0 / self._dt)))}

        self._base_scenario = load_scenario(_scenario_source(scenario))
        self._scenario = self._base_scenario
        self._obs_arena = self._observation_arena()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = self._observation_space()
        if self.obs_type == "goal":
            # Only goal-conditioned instances have compute_reward: SB3 takes its presence
            # to mean a GoalEnv (Dict observations with achieved/desired goals).
            self.compute_reward = self._compute_reward

        n = self.n_beams
        self._beam_angles = 2.0 * np.pi * np.arange(n) / n
        self._beam_angles.flags.writeable = False
        self._obs_buf = np.zeros(n + 5, dtype=np.float32)
        self._ranges = np.full(n, self.lidar_range)  # the lidar writes each scan here (m)
        self._hits = np.full(n, -1, dtype=np.int64)  # and the segment each beam hit
        self._renderer = None
        self._trail: list[tuple[float, float]] = []
        self._space: pymunk.Space | None = None
        self._cache: tuple | None = None
        self._event_cache: tuple | None = None
        self._build_world(self._scenario)

    def _observation_arena(self) -> tuple[float, ...]:
        """The arena goal observations span: the scenario's, or ``generate_scenario``'s."""
        if self.random_map:
            arena = tuple(self.map_kwargs.get(
                "arena", inspect.signature(generate_scenario).parameters["arena"].default))
        else:
            arena = self._base_scenario.arena
        return tuple(float(a) for a in arena)

    def _observation_space(self) -> spaces.Space:
        """The observation space of ``obs_type`` (class doc, "Observation Space")."""
        n = self.n_beams
        low = np.concatenate([np.zeros(n + 1), [-1.0, -1.0, -1.0, -1.0]]).astype(np.float32)
        high = np.ones(n + 5, dtype=np.float32)
        vector_space = spaces.Box(low, high, dtype=np.float32)
        if self.obs_type == "vector":
            return vector_space
        x0, y0, x1, y1 = self._obs_arena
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

    # --- Gymnasium API ---------------------------------------------------------------------

    def step(self, action):
        a0, a1 = _action(action)
        a0, a1 = min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)
        # acceleration limits: the motor state (v, w) moves toward the command by at most a*dt
        v, w = self._v, self._w
        v += min(max(a0 * self._max_speed - v, -self._dv), self._dv)
        w += min(max(a1 * self._max_turn_rate - w, -self._dw), self._dw)
        self._v, self._w = v, w
        # Exact unicycle step for constant (v, w): the chord of the arc, along the mid-step
        # heading, of length v dt sinc(w dt / 2). The control body carries that velocity for
        # the whole step; the disc follows through the joints unless an obstacle stops it.
        half = 0.5 * w * self._dt
        speed = v * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
        mid = self._angle + half
        vel = (speed * math.cos(mid), speed * math.sin(mid))
        self._ctrl.velocity = vel
        self._ctrl.angular_velocity = w
        if not self._contact:
            # Chipmunk moves bodies with the velocity of the previous physics step before it
            # solves the joints: give the disc its new velocity now, so no substep lags behind.
            # (Not while touching: that would push it into the obstacle; the joints drive it.)
            self._body.velocity = vel
            self._body.angular_velocity = w
        self._contact = False
        step, h = self._space.step, self._h
        for _ in range(self._n_sub):
            step(h)
            if self._contact:
                self._push_out()
        self.step_count += 1
        self._sense()
        if self._pending:
            self._fire_events()
        elif self._fired or self._waiting:
            self._fired = self._waiting = ()
        prev = self._distance
        self._distance = math.hypot(self._goal_x - self._x, self._goal_y - self._y)
        success = self._is_success()
        contact = self._contact
        rewards = self._reward(prev, success, contact, arrived=success and not self._reached)
        self._reached = self._reached or success
        terminated = self._is_terminated(success, contact)
        truncated = self._is_truncated()
        if self.render_mode is not None:
            self._trail.append((self._x, self._y))
            if self.render_mode == "human":
                self.render()
        return (self._observe(), sum(rewards.values()), terminated, truncated,
                self._info(success, contact, rewards))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        scenario = None
        if options:
            unknown = sorted(set(options) - {"scenario"})
            if unknown:
                raise ValueError(f"options: unknown key {unknown[0]!r} (allowed: scenario)")
            if "scenario" in options:
                scenario = load_scenario(options["scenario"])
                if self.obs_type == "goal" and tuple(scenario.arena) != self._obs_arena:
                    raise ValueError(
                        f"options: scenario arena {list(scenario.arena)} differs from the "
                        f"observation space's {list(self._obs_arena)} (obs_type='goal')"
                    )
                if not self.random_map:
                    self._base_scenario = scenario
        if scenario is None:
            if self.random_map:
                scenario = generate_scenario(self.np_random, **self.map_kwargs)
            else:
                scenario = self._base_scenario
        self._build_world(scenario)
        if self.render_mode == "human":
            self.render()
        zero = dict.fromkeys(self._reward_keys, 0.0)
        return self._observe(), self._info(self._is_success(), False, zero)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                'e.g. gym.make("FuzzyNav-v0", render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:
            self._renderer = Renderer(self._scenario.arena, mode=self.render_mode,
                                      fps=self.metadata["render_fps"])
        return self._renderer.draw(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- goal-conditioned API ---------------------------------------------------------------

    def _compute_reward(self, achieved_goal, desired_goal, info) -> float | np.ndarray:
        """``compute_reward`` of goal envs: 0 where ``achieved_goal`` is within tolerance, else -1.

        Pure and batched: ``(2,)`` arrays give a float, ``(k, 2)`` arrays a
        ``(k,)`` float array; ``info`` (a dict or an array of dicts) is
        ignored. Equal to the step reward when ``reward_type="sparse"``
        (the same float64 test on the float32 coordinates).
        """
        a = np.asarray(achieved_goal, dtype=np.float32).astype(np.float64)
        d = np.asarray(desired_goal, dtype=np.float32).astype(np.float64)
        dx, dy = a[..., 0] - d[..., 0], a[..., 1] - d[..., 1]
        r = np.where(dx * dx + dy * dy <= self._tol2, 0.0, -1.0)
        return float(r) if r.ndim == 0 else r

    # --- public read-only state -------------------------------------------------------------

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode, as loaded or generated at the last reset."""
        return self._scenario

    @property
    def obstacles(self) -> list[np.ndarray]:
        """Every obstacle polygon ``(k, 2)`` (read-only arrays): the scenario's, then any added
        since reset."""
        return list(self._obstacles)

    @property
    def robot_pose(self) -> np.ndarray:
        """``(3,)`` float64: ``x, y`` (m) and heading (rad, wrapped to ``[-pi, pi)``)."""
        return np.array([self._x, self._y, self._heading])

    @property
    def robot_velocity(self) -> tuple[float, float]:
        """Forward speed (m/s) and turn rate (rad/s) after the acceleration limits.

        The robot moves at these unless an obstacle blocks it (then it slides
        along the obstacle or stops, while the motors keep this state).
        """
        return (self._v, self._w)

    @property
    def robot_radius(self) -> float:
        return self._scenario.robot_radius

    @property
    def goal(self) -> np.ndarray:
        """``(2,)`` goal position (m)."""
        return np.array([self._goal_x, self._goal_y])

    @property
    def max_speed(self) -> float:
        return self._max_speed

    @property
    def max_turn_rate(self) -> float:
        return self._max_turn_rate

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def lidar_ranges(self) -> np.ndarray:
        """``(n_beams,)`` last lidar ranges in metres (capped at ``lidar_range``), from the robot
        centre."""
        r = self._ranges.copy()
        return r

    @property
    def lidar_hits(self) -> np.ndarray:
        """``(n_beams,)`` int: the index in :attr:`obstacles` of the obstacle each beam of the last
        scan hit first (-1: an arena wall, or nothing within ``lidar_range``)."""
        hits = self._hits
        return np.where(hits >= 0, self._scene.owner[np.maximum(hits, 0)], -1)

    @property
    def beam_angles(self) -> np.ndarray:
        """``(n_beams,)`` beam directions in the robot frame (rad, CCW from the heading)."""
        return self._beam_angles

    def add_obstacle(self, vertices: Sequence[Sequence[float]]) -> None:
        """Add a polygon obstacle (concave allowed) to the running episode.

        Validated like a scenario polygon (:class:`~fuzzy_gym.ScenarioError`
        naming field ``obstacle``); like a scenario's obstacles it must stay a robot
        radius away from the robot (where it is now) and from the goal. The pymunk
        shapes and the lidar geometry are updated at once. It lasts until the next reset.
        """
        verts = np.asarray(check_polygon(vertices, "obstacle"), dtype=float)
        # as for a scenario's obstacles: clear of the robot (where it is now) and of the goal
        poly, r = Polygon(verts), self._scenario.robot_radius
        for what, xy in (("the robot", self.robot_pose[:2]), ("the goal", self._scenario.goal)):
            d = poly.distance(Point(*xy))
            if d < r:
                raise ScenarioError("obstacle",
                                    f"{'covers' if d == 0 else f'is {d:.3g} m from'} {what}, "
                                    f"closer than the robot radius ({r:g})")
        self._insert_obstacle(verts)

    # --- events -----------------------------------------------------------------------------

    def _insert_obstacle(self, verts: np.ndarray) -> None:
        """Put a validated polygon into the physics, the lidar and :attr:`obstacles`."""
        verts.flags.writeable = False
        parts = convex_parts(verts)
        self._add_shapes(parts)
        self._obstacles.append(verts)
        self._parts.extend(parts)
        self._part_owner.extend([len(self._obstacles) - 1] * len(parts))
        self._scene = SegmentScene(self._parts, self._scenario.arena, self._beam_angles,
                                   self.lidar_range, self._part_owner)
        self._sense()

    def _fire_events(self) -> None:
        """Apply the pending events whose trigger is met (class doc, "Events")."""
        x, y, r = self._x, self._y, self._radius
        fired, waiting = [], []
        for i in list(self._pending):
            event, poly = self._scenario.events[i], self._event_polygons()[i]
            if event.at_step is not None or i in self._waiting:  # a waiting event stays due
                if event.at_step is not None and self.step_count < event.at_step:
                    continue
            else:
                x0, y0, x1, y1 = poly.bounds  # the box first: most steps are far from every event
                if math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)) > event.when_near:
                    continue
            d = poly.distance(Point(x, y))
            if event.at_step is None and i not in self._waiting and d > event.when_near:
                continue
            if d < r:
                waiting.append(i)
                continue
            self._pending.remove(i)
            verts = np.asarray(event.add, dtype=float)
            # the robot's disc exactly (a gap narrower than it is closed); its centre within a
            # millimetre of the free space counts: a robot touching an obstacle sits a slop inside
            free = free_space(self._scenario.arena, [*self._obstacles, verts], r)
            if not connected(free, (x, y), self._scenario.goal, tol=1e-3):
                self._event_refused = (f"events[{i}]: would close every way from the robot at "
                                       f"({x:.3g}, {y:.3g}) to the goal; not applied")
                continue
            self._insert_obstacle(verts)
            fired.append(i)
        self._fired, self._waiting = tuple(fired), tuple(waiting)

    def _event_polygons(self) -> list[Polygon]:
        """The events' polygons of the current scenario (built once per scenario)."""
        cached = self._event_cache
        if cached is None or cached[0] is not self._scenario:
            cached = self._event_cache = (self._scenario,
                                          [Polygon(e.add) for e in self._scenario.events])
        return cached[1]

    # --- private hooks ----------------------------------------------------------------------

    def _reward(self, prev_distance: float, success: bool, contact: bool,
                arrived: bool) -> dict[str, float]:
        """Named reward terms of one step; ``arrived``: the goal is reached on this step (the
        bonus is paid once, also when the caller steps on after termination)."""
        if self.reward_type == "sparse":
            return {"sparse": 0.0 if success else -1.0}
        return {
            "progress": self.PROGRESS_COEF * (prev_distance - self._distance),
            "success": self.SUCCESS_BONUS if arrived else 0.0,
            "collision": self.COLLISION_PENALTY if contact else 0.0,
            "time": self.TIME_PENALTY,
        }

    def _is_success(self) -> bool:
        if self.obs_type == "goal":
            # the test compute_reward makes: float64 arithmetic on the float32 observation
            dx = float(np.float32(self._x)) - self._goal32[0]
            dy = float(np.float32(self._y)) - self._goal32[1]
        else:
            dx, dy = self._x - self._goal_x, self._y - self._goal_y
        return dx * dx + dy * dy <= self._tol2

    def _is_terminated(self, success: bool, contact: bool) -> bool:
        """Episode End 1 and 2: the goal reached, or a contact with ``collision="terminate"``."""
        return success or (contact and self.collision == "terminate")

    def _is_truncated(self) -> bool:
        """Episode End 3 and 4: an event that would close every way to the goal, or the
        scenario's ``max_steps`` reached."""
        return self.step_count >= self._scenario.max_steps or self._event_refused is not None

    def _info(self, success: bool, contact: bool, rewards: dict[str, float]) -> dict[str, Any]:
        return {
            "is_success": success,
            "collision": contact,
            "cost": 1.0 if contact else 0.0,
            "distance_to_goal": self._distance,
            "clearance": self._clearance,
            "rewards": rewards,
            "events": self._fired,
            **({"events_waiting": self._waiting} if self._waiting else {}),
            **({"event_refused": self._event_refused} if self._event_refused is not None else {}),
        }

    def _observe(self):
        buf = self._obs_buf
        n = self.n_beams
        np.divide(self._ranges, self.lidar_range, out=buf[:n], casting="same_kind")
        d = self._distance
        if d > 0.0:
            gx, gy = self._goal_x - self._x, self._goal_y - self._y
            c, s = math.cos(self._heading), math.sin(self._heading)
            cb, sb = (c * gx + s * gy) / d, (c * gy - s * gx) / d
        else:
            cb, sb = 1.0, 0.0
        buf[n:] = (
            min(d * self._inv_diag, 1.0),
            min(max(cb, -1.0), 1.0),
            min(max(sb, -1.0), 1.0),
            min(max(self._v / self._max_speed, -1.0), 1.0),
            min(max(self._w / self._max_turn_rate, -1.0), 1.0),
        )
        if self.obs_type == "vector":
            return buf.copy()
        # the goal env: nothing derived from the goal (lidar, heading, speed, turn rate)
        robot = np.empty(n + 4, dtype=np.float32)
        robot[:n] = buf[:n]
        robot[n:] = (math.cos(self._heading), math.sin(self._heading), buf[n + 3], buf[n + 4])
        return {
            "observation": robot,
            "achieved_goal": np.array([self._x, self._y], dtype=np.float32),
            "desired_goal": np.array(self._goal32, dtype=np.float32),
        }

    # --- world ------------------------------------------------------------------------------

    def _sense(self) -> None:
        """Read the robot pose from pymunk and scan the lidar (called after physics)."""
        body = self._body
        x, y = body.position
        angle = body.angle
        self._x, self._y, self._angle = x, y, angle
        self._heading = (angle + math.pi) % (2.0 * math.pi) - math.pi
        _, nearest = self._scene.scan(x, y, angle, out=self._ranges, hits=self._hits)
        self._clearance = max(nearest - self._radius, 0.0)

    def _build_world(self, scenario: Scenario) -> None:
        """A fresh pymunk space for ``scenario`` (rebuilt identically at each reset: determinism).

        The one builder of the per-map state: every attribute the env owns is introduced in
        ``__init__`` or here (or in the methods called here). It (re)builds the scenario
        (``_scenario``, ``_radius``) and the episode counters (``step_count``, ``_trail``); the
        motor state and its limits (``_n_sub``, ``_h``, ``_dv``, ``_dw``, ``_v``, ``_w``); the
        space with the arena walls and the obstacles' shapes (``_space``), and their lidar scene
        (``_obstacles``, ``_parts``, ``_part_owner``, ``_scene``); the events' state
        (``_pending``, ``_fired``, ``_waiting``, ``_event_refused``); the robot's bodies and
        joints (``_body``, ``_ctrl``, ``_disc``, ``_contact``); the goal and the reward's
        constants (``_goal_x``, ``_goal_y``, ``_goal32``, ``_tol2``, ``_inv_diag``,
        ``_reward_keys``); ``_distance`` (to the goal) and ``_reached``. :meth:`_sense`, called
        here, sets the pose and clearance attributes (``_x``, ``_y``, ``_angle``, ``_heading``,
        ``_clearance``); events due at reset then fire (:meth:`_fire_events`).
        """
        self._scenario = scenario
        self._radius = scenario.robot_radius
        self.step_count = 0
        self._trail = []
        self._n_sub = self._physics_substeps(scenario.robot_radius)
        self._h = self._dt / self._n_sub
        self._dv = self.max_accel * self._dt
        self._dw = self.max_angular_accel * self._dt
        self._v = self._w = 0.0

        self._space = _walled_space(scenario.arena)
        _, verts, parts, owners, self._scene = self._obstacle_geometry(scenario)
        self._obstacles = list(verts)
        self._parts = list(parts)
        self._part_owner = list(owners)
        self._add_shapes(parts)
        self._pending = list(range(len(scenario.events)))  # events not fired yet
        self._fired: tuple[int, ...] = ()  # fired on the last step
        self._waiting: tuple[int, ...] = ()
        self._event_refused: str | None = None

        self._body, self._ctrl, self._disc = self._add_robot(scenario)
        self._contact = False

        self._goal_x, self._goal_y = scenario.goal
        self._goal32 = (float(np.float32(self._goal_x)), float(np.float32(self._goal_y)))
        self._tol2 = scenario.goal_tolerance * scenario.goal_tolerance
        x0, y0, x1, y1 = scenario.arena
        self._inv_diag = 1.0 / math.hypot(x1 - x0, y1 - y0)
        self._reward_keys = (("sparse",) if self.reward_type == "sparse"
                             else ("progress", "success", "collision", "time"))
        self._sense()
        self._distance = math.hypot(self._goal_x - self._x, self._goal_y - self._y)
        self._reached = self._is_success()  # the success bonus is paid on arrival only
        if self._pending:
            self._fire_events()
        if self.render_mode is not None:
            self._trail.append((self._x, self._y))
            if self._renderer is not None:
                self._renderer.set_arena(scenario.arena)

    def _physics_substeps(self, r: float) -> int:
        """Physics steps per env step: ``substeps``, raised so one travels at most ``r / 4``."""
        n_sub = max(self.substeps,
                    math.ceil(self._max_speed * self._dt / (self._MAX_STEP_TRAVEL * r)))
        if n_sub > self._MAX_SUBSTEPS:
            raise ValueError(
                f"max_speed, dt: one step travels up to {self._max_speed * self._dt:.3g} m, "
                f"{n_sub} physics substeps for a {r} m robot "
                f"(at most {self._MAX_SUBSTEPS}); lower max_speed or dt")
        return n_sub

    def _obstacle_geometry(self, scenario: Scenario) -> tuple:
        """``(scenario, verts, parts, owners, scene)`` of the scenario's obstacles (cached)."""
        cache = self._cache
        if cache is None or cache[0] is not scenario:
            # the convex decomposition and the lidar geometry of a scenario do not change:
            # computed once per scenario, not at every reset
            verts = [np.asarray(poly, dtype=float) for poly in scenario.obstacles]
            for v in verts:
                v.flags.writeable = False
            split = [convex_parts(v) for v in verts]
            parts = [p for ps in split for p in ps]
            owners = [i for i, ps in enumerate(split) for _ in ps]
            scene = SegmentScene(parts, scenario.arena, self._beam_angles, self.lidar_range, owners)
            cache = self._cache = (scenario, verts, parts, owners, scene)
        return cache

    def _add_robot(self, scenario: Scenario) -> tuple[pymunk.Body, pymunk.Body, pymunk.Circle]:
        """The robot's disc and control body, joined (class doc), put in the space at the start."""
        space, r = self._space, scenario.robot_radius
        m = self.ROBOT_MASS
        body = pymunk.Body(m, pymunk.moment_for_circle(m, 0.0, r))
        sx, sy, sh = scenario.start
        body.position = (sx, sy)
        body.angle = sh
        disc = pymunk.Circle(body, r)
        disc.friction, disc.elasticity, disc.collision_type = 0.0, 0.0, _ROBOT
        ctrl = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        ctrl.position, ctrl.angle = (sx, sy), sh
        pivot = pymunk.PivotJoint(ctrl, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0  # velocity matching only, no position correction
        # motor force: ten times what the largest velocity change of one env step needs within
        # one physics step, and no more, so that contacts win over it at any setting: the speed
        # swings by min(max_accel dt, 2 max_speed) at most, its direction turns by the step's
        # heading change (a unit vector moves by 2 at most)
        dv = min(self.max_accel * self._dt, 2.0 * self._max_speed) + self._max_speed * min(
            self._max_turn_rate * self._dt, 2.0)
        pivot.max_force = 10.0 * m * dv / self._h
        gear = pymunk.GearJoint(ctrl, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.error_bias = 0.0
        gear.max_force = 10.0 * body.moment * min(self.max_angular_accel * self._dt,
                                                  2.0 * self._max_turn_rate) / self._h
        space.add(body, disc, ctrl, pivot, gear)
        space.on_collision(_ROBOT, _OBSTACLE, begin=self._on_contact, pre_solve=self._on_contact)
        return body, ctrl, disc

    def _add_shapes(self, parts: Sequence[np.ndarray]) -> None:
        shapes = []
        for p in parts:
            poly = pymunk.Poly(self._space.static_body, [tuple(v) for v in p.tolist()], radius=0.0)
            poly.friction, poly.elasticity, poly.collision_type = 0.0, 0.0, _OBSTACLE
            shapes.append(poly)
        self._space.add(*shapes)

    def _push_out(self) -> None:
        """Move the disc out of what it overlaps and drop its velocity into it (after a physics
        step with a contact). Chipmunk resolves overlap over several steps, and a motor at
        full force can hold the disc inside meanwhile; this bounds the overlap after every
        physics step by the collision slop, whatever the speed and acceleration limits.

        Depth and direction come from each obstacle's exact distance to the disc's centre
        (``point_query``; Chipmunk's contact normal is wrong for a centre on the line of an
        edge next to its corner), the deepest overlap first, re-measured after each move (a
        seam of two convex parts is not pushed twice)."""
        body, r, slop = self._body, self._radius, self._space.collision_slop
        for _ in range(4):
            deepest, away = 0.0, None
            for info in self._space.shape_query(self._disc):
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
        self._contact = True  # process_collision stays True: the contact is solved

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle; a new one opens on render()
        return state


# --- the arena ----------------------------------------------------------------------------------


def _walled_space(arena: Sequence[float]) -> pymunk.Space:
    """A gravity-free pymunk space (collision slop 0.1 mm) walled by the arena's four edges."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.iterations = 10
    # m of overlap tolerated (pymunk's default, 0.1, is pixel-sized)
    space.collision_slop = 1e-4
    walls = []
    x0, y0, x1, y1 = arena
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):
        seg = pymunk.Segment(space.static_body, a, b, 0.0)
        seg.friction, seg.elasticity, seg.collision_type = 0.0, 0.0, _OBSTACLE
        walls.append(seg)
    space.add(*walls)
    return space


# --- argument validation ------------------------------------------------------------------------


def _action(action: Any) -> tuple[float, float]:
    """The two entries of an action (speed, turn) as floats; anything but two finite real
    numbers is a ``ValueError`` naming ``action``."""
    # the usual case
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
        a0, a1 = action[0], action[1]
    else:
        try:
            a0, a1 = action
        except (TypeError, ValueError):
            raise ValueError(f"action: expected 2 numbers (speed, turn), "
                             f"got {action!r:.80}") from None
        for a in (a0, a1):
            if not is_real(a):
                raise ValueError(f"action: expected 2 numbers (speed, turn), got {action!r:.80}")
    a0, a1 = float(a0), float(a1)
    if not (math.isfinite(a0) and math.isfinite(a1)):  # NaN would poison the physics state
        raise ValueError(f"action: must be finite, got {[a0, a1]}")
    return a0, a1


def _positive_int(name: str, value: Any) -> int:
    if not is_integer(value):
        raise TypeError(f"{name}: must be a positive int, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name}: must be a positive int, got {value!r}")
    return int(value)


def _positive_float(name: str, value: Any) -> float:
    if not is_real(value):
        raise TypeError(f"{name}: must be a positive finite number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a positive finite number, got {value!r}")
    return float(value)


def _bool(name: str, value: Any) -> bool:
    """``value`` as a bool: a Python or numpy bool, nothing else (``TypeError``)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: must be a bool, got {value!r}")
    return bool(value)


def _map_kwargs(value: Any, random_map: bool) -> dict[str, Any]:
    """``map_kwargs`` as a dict: ``generate_scenario``'s arguments, only with ``random_map``."""
    if value is not None:
        if not isinstance(value, Mapping):
            raise TypeError(f"map_kwargs: must be a dict or None, got "
                            f"{type(value).__name__}")
        if not random_map:
            raise ValueError("map_kwargs: only used with random_map=True")
        try:
            inspect.signature(generate_scenario).bind(None, **value)
        except TypeError as exc:
            raise TypeError(f"map_kwargs: not arguments of generate_scenario ({exc})") from None
    return dict(value or {})


def _render_mode(value: Any, modes: list[str]) -> str | None:
    """``render_mode``: one of ``modes`` or None."""
    if value is not None and value not in modes:
        raise ValueError(f"render_mode: must be one of {modes} or None, got {value!r}")
    return value


def _scenario_source(value: Any) -> str | os.PathLike | Mapping | Scenario:
    """The ``scenario`` argument for ``load_scenario`` (None: ``"default"``)."""
    if value is None:
        return "default"
    if not isinstance(value, (str, os.PathLike, Mapping, Scenario)):
        raise TypeError(
            f"scenario: expected a path, a bundled name, a dict or a Scenario, "
            f"got {type(value).__name__}"
        )
    return value


def _choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ValueError(f"{name}: must be one of {', '.join(map(repr, options))}, got {value!r}")
    return value

