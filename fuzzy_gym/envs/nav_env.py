"""The navigation environment: a pymunk unicycle robot with a lidar among polygon obstacles.

The task lives here; its rooms are beside it: :mod:`~fuzzy_gym.envs.physics` (the pymunk
world), :mod:`~fuzzy_gym.envs.lidar` (the lidar scene), :mod:`~fuzzy_gym.envs.events`
(scenario events), :mod:`~fuzzy_gym.envs.observations` (the observation layouts) and
:mod:`~fuzzy_gym.envs.arguments` (argument checks). ``docs/env.md`` explains the design.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from shapely.geometry import Point, Polygon

from fuzzy_gym.checks import boolean, choice, positive_float, positive_int
from fuzzy_gym.envs import TRAIN_SEED_START, TRAIN_SEED_STOP, arguments
from fuzzy_gym.envs.events import EventTable, FreeSpace, ScenarioEvents
from fuzzy_gym.envs.lidar import GrowingScene
from fuzzy_gym.envs.observations import OBSERVATIONS
from fuzzy_gym.envs.physics import MAX_STEP_TRAVEL, MAX_SUBSTEPS, Physics
from fuzzy_gym.envs.placement import (
    RANDOM_START_GOAL,
    Placements,
    check_goal,
    check_reachable,
    check_start,
)
from fuzzy_gym.generate import MapGenerator
from fuzzy_gym.geometry import convex_parts, convex_parts_of
from fuzzy_gym.mapcache import MapCache
from fuzzy_gym.render import Renderer
from fuzzy_gym.scenario import Scenario, ScenarioError, check_polygon, load_scenario

__all__ = ["FuzzyNavEnv", "make_env"]


class FuzzyNavEnv(gym.Env):
    """
    ## Description

    A disc robot driven as a unicycle (forward speed and turn rate, no sideways slip) must
    reach a goal in a walled arena of polygon obstacles, concave ones included, seeing the
    world through a 360-degree lidar. The map is a scenario (a bundled name, a YAML file, a
    dict, a :class:`~fuzzy_gym.Scenario`) or a fresh random map at every reset; its events
    add obstacles during the episode. It is the testbed of the global fuzzy path planner
    (``fuzzy_gym.fuzzy``), which is given the map (``env.scenario``, ``env.obstacles``).
    Physics is pymunk (``docs/env.md``: the robot, the motors, contacts); the lidar casts
    against the obstacles' exact edges. Lengths are metres, angles radians, time seconds.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``:

    | Index | Action                | Scaled to                                    |
    |-------|-----------------------|----------------------------------------------|
    | 0     | forward speed command | ``a[0] * max_speed`` m/s (negative: reverse) |
    | 1     | turn rate command     | ``a[1] * max_turn_rate`` rad/s (CCW > 0)     |

    Values beyond ``[-1, 1]`` are clipped; anything but two finite real numbers is a
    ``ValueError`` naming ``action``. The speed and turn rate move toward the command by at
    most ``max_accel * dt`` and ``max_angular_accel * dt`` per step, then hold for the step
    (in free space the exact unicycle arc).

    ## Observation Space

    ``obs_type="vector"`` (default): ``Box(low, high, (n_beams + 5,), float32)``

    | Index    | Observation                                                 | Min | Max |
    |----------|-------------------------------------------------------------|-----|-----|
    | 0 .. n-1 | lidar range of beam i / ``lidar_range`` (beam i at           | 0   | 1   |
    |          | ``2 pi i / n`` rad CCW from the heading, from the centre)   |     |     |
    | n        | distance to the goal / arena diagonal                       | 0   | 1   |
    | n+1      | cos of the goal bearing in the robot frame                  | -1  | 1   |
    | n+2      | sin of the goal bearing in the robot frame                  | -1  | 1   |
    | n+3      | forward speed / ``max_speed`` (``robot_velocity[0]``)        | -1  | 1   |
    | n+4      | turn rate / ``max_turn_rate`` (``robot_velocity[1]``)        | -1  | 1   |

    ``obs_type="goal"``: ``Dict(observation, achieved_goal, desired_goal)`` for HER:

    | Key           | Observation                                                 | Min  | Max  |
    |---------------|-------------------------------------------------------------|------|------|
    | observation   | lidar (0 .. n-1 as above), cos and sin of the heading in    | -1   | 1    |
    |               | the world frame (n, n+1), speed and turn rate (n+2, n+3)    |      |      |
    | achieved_goal | the robot's ``x, y`` (float32)                              | arena| arena|
    | desired_goal  | the goal's ``x, y`` (float32)                               | arena| arena|

    Nothing in ``observation`` is derived from the goal, so a relabelled transition stays
    consistent; only goal instances have the batched ``compute_reward(achieved_goal,
    desired_goal, info)`` (SB3 takes its presence to mean a goal env).

    ## Rewards

    ``reward_type="dense"`` (default), the sum of named terms (``info["rewards"]``):
    ``progress`` ``PROGRESS_COEF * (previous distance - distance)`` to the goal (1 per metre;
    potential-based shaping); ``success`` ``SUCCESS_BONUS`` (+10) on the step the goal is
    reached; ``collision`` :attr:`collision_penalty` on every step with contact that does not
    reach the goal: ``COLLISION_PENALTY`` (-10) beyond the worst a timeout costs,
    ``- |TIME_PENALTY| * max_steps - PROGRESS_COEF * arena diagonal`` (-68.28 for 3000 steps
    in a 20 m arena), so that success > timeout > collision for every episode length where a
    contact ends the episode (``collision="terminate"``);
    ``time`` ``TIME_PENALTY`` (-0.01) every step. ``reward_type="sparse"``: ``sparse``, 0 on
    success and -1 otherwise, and ``collision``, ``-max_steps`` on a contact that ends the
    episode without success (``collision="terminate"``; 0 with ``"penalize"``), so a crash
    never beats a timeout; ``compute_reward`` reproduces both (``docs/env.md``, "Rewards").

    ## Starting State

    The scenario's ``robot.start`` (``x, y, heading``) exactly, at rest, and its ``goal``;
    ``reset(options={"start": [x, y, heading], "goal": [x, y]})`` sets either for that reset
    (checked by the scenario's rules, the goal reachable: a ``ValueError`` naming
    ``options.start`` or ``options.goal``), and ``random_start_goal`` draws the start, the
    goal or both at every reset from ``self.np_random`` (the free space with twice the
    robot's clearance, one component, a tenth of the arena diagonal apart, or with
    ``goal_distance=(lo, hi)`` ``lo`` to ``hi`` m apart in a straight line: a curriculum of
    near goals, uniform over the free points of that annulus). With
    ``random_map=True`` every reset draws a map ``generate_scenario(seed, **map_kwargs)`` for
    a seed drawn from ``self.np_random``: from ``TRAIN_SEED_START`` up (training maps, no
    evaluation suite's), or with ``num_maps=N`` among ``start_seed .. start_seed + N - 1``
    (``start_seed`` default ``TRAIN_SEED_START``; :attr:`map_seed`; Procgen's ``num_levels``
    and ``start_level``), built once and then taken from :attr:`map_cache`. Events due at step
    0 fire at reset.

    ## Episode End

    1. Termination: the robot centre is within ``goal_tolerance`` of the goal
       (``info["is_success"]``).
    2. Termination: the robot touched an obstacle or a wall during the step and
       ``collision="terminate"`` (``collision="penalize"`` goes on).
    3. Truncation: ``step_count`` reaches :attr:`max_steps` (the ``max_steps`` argument, else
       the scenario's); the registered ids' ``TimeLimit`` has the same limit
       (``env.spec.max_episode_steps``). Nothing else truncates an episode.

    An event that would close every way from the robot to the goal when it fires is refused:
    not applied, skipped for the rest of the episode, which goes on
    (``info["events_refused"]``, ``info["event_refused"]``).

    ``info`` at reset and at every step: ``is_success``, ``collision`` (contact during this
    step), ``cost`` (1.0 on contact else 0.0), ``distance_to_goal`` (m, centre to goal),
    ``clearance`` (m, robot edge to the nearest obstacle or wall, clipped at 0), ``rewards``,
    ``events`` (the indices of the events that fired on this step); ``events_waiting`` while
    an event waits for the robot to clear its polygon; after a refusal, ``events_refused`` (the
    indices of the events refused so far) and ``event_refused`` (the last one's reason).

    ## Arguments

    ```python
    import gymnasium as gym
    import fuzzy_gym

    env = gym.make("FuzzyNav-v0", scenario="u_trap", n_beams=64, render_mode="rgb_array")
    ```

    | Parameter           | Type                        | Default       | Description             |
    |---------------------|-----------------------------|---------------|-------------------------|
    | `scenario`          | path, name, dict, Scenario  | `"default"`   | the map                 |
    | `n_beams`           | int                         | `32`          | lidar beams over 360 deg|
    | `lidar_range`       | float                       | `5.0`         | lidar range (m)         |
    | `obs_type`          | `"vector"`, `"goal"`        | `"vector"`    | see Observation Space   |
    | `reward_type`       | `"dense"`, `"sparse"`       | `"dense"`     | see Rewards             |
    | `collision`         | `"terminate"`, `"penalize"` | `"terminate"` | what contact does       |
    | `max_speed`         | float                       | `1.0`         | m/s at ``a[0] = 1``     |
    | `max_turn_rate`     | float                       | `2.0`         | rad/s at ``a[1] = 1``   |
    | `max_accel`         | float                       | `2.0`         | m/s^2                   |
    | `max_angular_accel` | float                       | `8.0`         | rad/s^2                 |
    | `dt`                | float                       | `0.1`         | seconds per env step    |
    | `substeps`          | int                         | `4`           | least physics steps per |
    |                     |                             |               | env step (more so one   |
    |                     |                             |               | moves <= radius / 4)    |
    | `random_map`        | bool                        | `False`       | a new map at each reset |
    | `map_kwargs`        | dict or None                | `None`        | ``generate_scenario``'s |
    |                     |                             |               | arguments (random_map)  |
    | `render_mode`       | `"human"`, `"rgb_array"`,   | `None`        | pygame window or frames |
    |                     | None                        |               |                         |
    | `num_maps`          | int >= 1 or None            | `None`        | draw among N seeded maps|
    |                     |                             |               | (random_map; None: a new|
    |                     |                             |               | map at every reset)     |
    | `start_seed`        | int >= 0 or None            | `None`        | the first of the N seeds|
    |                     |                             | (1,000,000)   | (``TRAIN_SEED_START``)  |
    | `map_cache`         | MapCache or None            | `None` (own)  | where built maps are    |
    |                     |                             |               | kept (share it between  |
    |                     |                             |               | envs of one process;    |
    |                     |                             |               | own: room for 8 entries |
    |                     |                             |               | a map, 128 to 1024)     |
    | `max_steps`         | int >= 1 or None            | `None`        | the time limit (None:   |
    |                     |                             |               | the scenario's)         |
    | `random_start_goal` | `"none"`, `"start"`,        | `"none"`      | what each reset draws   |
    |                     | `"goal"`, `"both"`          |               | (Starting State)        |
    | `goal_distance`     | `(lo, hi)` m or None        | `None`        | a drawn start and goal  |
    |                     |                             |               | lie lo to hi m apart    |
    |                     |                             |               | (Starting State)        |

    ``reset(options={"scenario": X})`` switches to scenario ``X`` from that reset on (with
    ``random_map``, for that reset only; its ``max_steps`` must be the env's limit unless the
    env was made with ``max_steps``); ``options`` ``start`` and ``goal``: Starting State.
    Read-only state for planners: ``scenario``, ``obstacles``, ``robot_pose``,
    ``robot_velocity``, ``robot_radius``, ``goal``, ``max_speed``, ``max_turn_rate``, ``dt``,
    ``step_count``, ``lidar_ranges``, ``lidar_hits``, ``beam_angles``, ``map_seed``,
    ``map_cache``, ``max_steps``, ``collision_penalty``; :meth:`add_obstacle` adds an obstacle
    to the running episode. The registered ids are made by :func:`make_env`: this env in a
    ``TimeLimit`` of its ``max_steps``.

    ## Version History

    - v0: pymunk physics and an exact-edge lidar; scenario events (``info["events"]``,
      ``events_waiting``, ``event_refused``) and ``lidar_hits``. ``obs_type="goal"``'s
      ``observation`` holds nothing derived from the goal (an earlier v0 held its distance and
      bearing, which made HER's relabelled transitions inconsistent). In 0.2.0 (the ids keep
      v0, nothing having been released): every id's ``spec.max_episode_steps`` is its limit
      (a ``TimeLimit`` of the scenario's ``max_steps``); a collision costs more than any
      timeout; the random ids draw training maps from ``TRAIN_SEED_START`` up; the goal ids
      draw a new start and goal at every reset, with ``collision="penalize"``;
      ``FuzzyNavGoal-Random-v0``; ``start``/``goal`` reset options, ``random_start_goal``,
      ``goal_distance`` and ``max_steps``; a refused event is skipped and the episode goes on
      (it was truncated there), ``info["events_refused"]``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    PROGRESS_COEF = 1.0  # reward per metre of progress toward the goal
    SUCCESS_BONUS = 10.0  # reward on reaching the goal
    COLLISION_PENALTY = -10.0  # reward on every step with contact
    TIME_PENALTY = -0.01  # reward every step
    ROBOT_MASS = 1.0  # kg
    _MAX_STEP_TRAVEL = MAX_STEP_TRAVEL  # robot radii per physics step (anti-tunnelling bound)
    _MAX_SUBSTEPS = MAX_SUBSTEPS  # physics steps per env step, beyond which a step takes seconds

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
        num_maps: int | None = None,
        start_seed: int | None = None,
        map_cache: MapCache | None = None,
        max_steps: int | None = None,
        random_start_goal: str = "none",
        goal_distance: tuple[float, float] | None = None,
    ):
        """Check the arguments (class doc, "Arguments"), load the scenario and build its world."""
        self.n_beams = positive_int("n_beams", n_beams)
        self.lidar_range = positive_float("lidar_range", lidar_range)
        self.obs_type = choice("obs_type", obs_type, ("vector", "goal"))
        self.reward_type = choice("reward_type", reward_type, ("dense", "sparse"))
        self.collision = choice("collision", collision, ("terminate", "penalize"))
        self._max_speed = positive_float("max_speed", max_speed)
        self._max_turn_rate = positive_float("max_turn_rate", max_turn_rate)
        self.max_accel = positive_float("max_accel", max_accel)
        self.max_angular_accel = positive_float("max_angular_accel", max_angular_accel)
        self._dt = positive_float("dt", dt)
        self.substeps = positive_int("substeps", substeps)
        if self.substeps > self._MAX_SUBSTEPS:
            raise ValueError(f"substeps: at most {self._MAX_SUBSTEPS}, got {self.substeps}")
        self._set_map_source(random_map, map_kwargs, num_maps, start_seed, map_cache)
        self.render_mode = arguments.render_mode(render_mode, self.metadata["render_modes"])
        self._max_steps_arg = arguments.max_steps(max_steps)
        self.random_start_goal = choice("random_start_goal", random_start_goal,
                                        RANDOM_START_GOAL)
        self.goal_distance = arguments.goal_distance(goal_distance, self.random_start_goal)
        self._placements: tuple | None = None  # (scenario, Placements) of the last map
        self.metadata = {**type(self).metadata, "render_fps": max(1, int(round(1.0 / self._dt)))}

        self._base_scenario = load_scenario(arguments.scenario_source(scenario))
        self._scenario = self._base_scenario
        # the time limit: max_steps, else the scenario's (random_map: the generator's)
        self._max_steps = self._max_steps_arg or (
            arguments.generated_max_steps(self.map_kwargs) if self.random_map
            else self._base_scenario.max_steps)
        # the arena goal observations span: the scenario's, or generate_scenario's
        self._obs_arena = (arguments.generated_arena(self.map_kwargs) if self.random_map
                           else tuple(float(a) for a in self._base_scenario.arena))
        self._layout = OBSERVATIONS[self.obs_type](self.n_beams, self.lidar_range,
                                                   self._max_speed, self._max_turn_rate,
                                                   self._obs_arena)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = self._layout.space
        if self.obs_type == "goal":
            # Only goal-conditioned instances have compute_reward: SB3 takes its presence
            # to mean a GoalEnv (Dict observations with achieved/desired goals).
            self.compute_reward = self._compute_reward

        n = self.n_beams
        self._beam_angles = 2.0 * np.pi * np.arange(n) / n
        self._beam_angles.flags.writeable = False
        self._ranges = np.full(n, self.lidar_range)  # the lidar writes each scan here (m)
        self._hits = np.full(n, -1, dtype=np.int64)  # and the segment each beam hit
        self._renderer = None
        self._trail: list[tuple[float, float]] = []
        # (scenario, obstacles, parts, owners, lidar scene, parts per obstacle)
        self._cache: tuple | None = None
        self._event_cache: EventTable | None = None
        self._build_world(self._scenario)

    def _set_map_source(self, random_map, map_kwargs, num_maps, start_seed, map_cache) -> None:
        """The random-map arguments, checked (class doc, "Arguments"), and the state of the
        maps drawn from them."""
        self.random_map = boolean("random_map", random_map)
        self.map_kwargs = arguments.map_kwargs(map_kwargs, self.random_map)
        self.num_maps = arguments.num_maps(num_maps, self.random_map)
        self.start_seed = arguments.start_seed(start_seed, self.num_maps)
        self._map_cache = arguments.map_cache(map_cache, self.num_maps)
        self._map_kwargs_key = repr(sorted(self.map_kwargs.items()))
        self._map_key: tuple | None = None  # the cache key of the current map (None: not kept)
        self._map_seed: int | None = None
        # (repr of the map_kwargs it was made for, MapGenerator): made at the first draw
        self._generator: tuple[str, MapGenerator] | None = None

    # --- Gymnasium API ---------------------------------------------------------------------

    def step(self, action):
        a0, a1 = arguments.action(action)
        contact = self._physics.drive(min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0))
        self.step_count += 1
        self._sense()
        events = self._events
        if events.pending:
            self._fire_events()
        elif events.fired or events.waiting:
            events.fired = events.waiting = ()
        prev = self._distance
        self._distance = math.hypot(self._goal_x - self._x, self._goal_y - self._y)
        success = self._is_success()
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
        options = dict(options or {})
        unknown = sorted(set(options) - {"scenario", "start", "goal"})
        if unknown:
            raise ValueError(f"options: unknown key {unknown[0]!r} (allowed: scenario, start, "
                             f"goal)")
        if "scenario" in options:
            scenario = load_scenario(options["scenario"])
            if self.obs_type == "goal" and tuple(scenario.arena) != self._obs_arena:
                raise ValueError(
                    f"options: scenario arena {list(scenario.arena)} differs from the "
                    f"observation space's {list(self._obs_arena)} (obs_type='goal')"
                )
            if self._max_steps_arg is None and scenario.max_steps != self._max_steps:
                raise ValueError(
                    f"options: scenario max_steps {scenario.max_steps} differs from the env's "
                    f"time limit ({self._max_steps} steps, spec.max_episode_steps); make the "
                    f"env with max_steps= to run scenarios of any max_steps under one limit"
                )
            if not self.random_map:
                self._base_scenario = scenario
        self._map_key = self._map_seed = None
        if scenario is None:
            if self.random_map:
                scenario = self._draw_map()
            else:
                scenario = self._base_scenario
        self._build_world(self._place(scenario, options.get("start"), options.get("goal")))
        if self.render_mode == "human":
            self.render()
        zero = dict.fromkeys(self._reward_keys, 0.0)
        return self._observe(), self._info(self._is_success(), False, zero)

    def _place(self, scenario: Scenario, start: Any, goal: Any) -> Scenario:
        """The episode's scenario: ``scenario`` itself, or a copy with the start and goal that
        ``random_start_goal`` draws and the ``start``/``goal`` reset options set (checked by
        the scenario rules, the goal reachable from the start)."""
        which = self.random_start_goal
        if start is None and goal is None and which == "none":
            return scenario
        if start is not None:
            start = check_start(start, scenario)
            which = {"start": "none", "both": "goal"}.get(which, which)
        if goal is not None:
            goal = check_goal(goal, scenario)
            which = {"goal": "none", "both": "start"}.get(which, which)
        given = start is not None or goal is not None
        placements = self._placements_of(scenario)
        start, goal = placements.draw(self.np_random, which, start or scenario.start,
                                      goal or scenario.goal, self.goal_distance)
        placed = dataclasses.replace(scenario, start=start, goal=goal)
        if given:  # a drawn point lies in the component of the one kept: reachable
            check_reachable(placed, placements.free)
        return placed

    def _placements_of(self, scenario: Scenario) -> Placements:
        """The free space of the map of ``scenario`` (built once per map; a map of
        ``num_maps`` keeps it in :attr:`map_cache`)."""
        if self._map_key is not None:
            return self._map_cache.get(("placements", self._map_key),
                                       lambda: Placements(scenario))
        held = self._placements
        if held is None or not _same_map(held[0], scenario):
            held = self._placements = (scenario, Placements(scenario))
        return held[1]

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

    def _compute_reward(self, achieved_goal, desired_goal, info) -> float | np.ndarray:
        """``compute_reward`` of goal envs: 0 where ``achieved_goal`` is within tolerance, else -1
        (and the sparse collision term where ``info["collision"]`` says a crash ended it).

        Batched as HER calls it: ``(2,)`` arrays and an info dict give a float, ``(k, 2)``
        arrays and ``k`` info dicts (a list or an object array) a ``(k,)`` float array. Equal
        to the step reward when ``reward_type="sparse"`` (the same float64 test on the float32
        coordinates). With ``collision="penalize"`` (the goal ids) ``info`` is not read.
        """
        reward = self._layout.compute_reward(achieved_goal, desired_goal, info)
        penalty = self._sparse_collision
        if penalty == 0.0 or info is None:
            return reward
        if isinstance(info, Mapping):
            crash = bool(info.get("collision", False)) and reward != 0.0
            return float(reward + penalty) if crash else reward
        flags = np.array([bool(i.get("collision", False)) if isinstance(i, Mapping) else False
                          for i in np.asarray(info, dtype=object).ravel()])
        flags = flags.reshape(np.shape(reward))
        return np.where(flags & (reward != 0.0), reward + penalty, reward)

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
    def map_seed(self) -> int | None:
        """The seed of the current map (``generate_scenario(map_seed, **map_kwargs)``), drawn at
        the last reset (None without ``random_map``, or for a scenario passed to reset)."""
        return self._map_seed

    @property
    def max_steps(self) -> int:
        """The time limit in steps: ``max_steps`` if given, else the scenario's (``random_map``:
        ``map_kwargs``' or the generator's); the registered ids' ``TimeLimit`` is this one."""
        return self._max_steps

    @property
    def collision_penalty(self) -> float:
        """The collision term of the current episode (class doc, "Rewards")."""
        return (self._collision_penalty if self.reward_type == "dense"
                else self._sparse_collision)

    @property
    def map_cache(self) -> MapCache | None:
        """The cache of built maps (:mod:`fuzzy_gym.mapcache`: the scenarios of ``num_maps``,
        their geometry, the follower's planners), or None where no map comes back
        (``random_map`` without ``num_maps``: every reset draws a new one)."""
        if self.random_map and self.num_maps is None:
            return None
        return self._map_cache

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
        return (self._physics.v, self._physics.w)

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
        self._events.free.added(verts)  # unchecked: the events' free space is recomputed
        self._sense()

    # --- private hooks ----------------------------------------------------------------------

    def _reward(self, prev_distance: float, success: bool, contact: bool,
                arrived: bool) -> dict[str, float]:
        """Named reward terms of one step (class doc, "Rewards"); ``arrived``: the goal is
        reached on this step (the bonus is paid once, also when the caller steps on after
        termination). A step that reaches the goal pays no collision term."""
        crash = contact and not success
        if self.reward_type == "sparse":
            return {"sparse": 0.0 if success else -1.0,
                    "collision": self._sparse_collision if crash else 0.0}
        return {
            "progress": self.PROGRESS_COEF * (prev_distance - self._distance),
            "success": self.SUCCESS_BONUS if arrived else 0.0,
            "collision": self._collision_penalty if crash else 0.0,
            "time": self.TIME_PENALTY,
        }

    def _worst_collision(self, diagonal: float) -> float:
        """The dense collision term in an arena of ``diagonal`` metres: ``COLLISION_PENALTY``
        beyond the worst a timeout can cost (every step's ``TIME_PENALTY`` over the time
        limit, and the progress term's worst, ``PROGRESS_COEF`` times the diagonal)."""
        return (self.COLLISION_PENALTY - abs(self.TIME_PENALTY) * self._max_steps
                - self.PROGRESS_COEF * diagonal)

    @property
    def _sparse_collision(self) -> float:
        """The sparse collision term: with ``collision="terminate"``, -1 for every step of the
        time limit (a crash ends below any timeout); 0 with ``"penalize"`` (nothing ends)."""
        return -float(self._max_steps) if self.collision == "terminate" else 0.0

    def _is_success(self) -> bool:
        return self._layout.reached(self._x, self._y)

    def _is_terminated(self, success: bool, contact: bool) -> bool:
        """Episode End 1 and 2: the goal reached, or a contact with ``collision="terminate"``."""
        return success or (contact and self.collision == "terminate")

    def _is_truncated(self) -> bool:
        """Episode End 3: the time limit, ``max_steps``, reached (the only truncation)."""
        return self.step_count >= self._max_steps

    def _info(self, success: bool, contact: bool, rewards: dict[str, float]) -> dict[str, Any]:
        events = self._events
        info = {
            "is_success": success,
            "collision": contact,
            "cost": 1.0 if contact else 0.0,
            "distance_to_goal": self._distance,
            "clearance": self._clearance,
            "rewards": rewards,
            "events": events.fired,
        }
        if events.waiting:
            info["events_waiting"] = events.waiting
        if events.refused:
            info["events_refused"], info["event_refused"] = events.refused, events.refusal
        return info

    def _observe(self):
        v, w = self._physics.v, self._physics.w
        return self._layout.observe(self._ranges, self._x, self._y, self._heading, v, w,
                                    self._distance)

    # --- the world --------------------------------------------------------------------------

    def _build_world(self, scenario: Scenario) -> None:
        """The world of ``scenario``, rebuilt identically at each reset (determinism): the
        physics (``_physics``), the lidar scene and :attr:`obstacles` (``_scene``,
        ``_obstacles``), the events (``_events``), the goal (in ``_layout``) and the episode's
        counters; then the first scan, and the events due at reset."""
        self._scenario = scenario
        self._radius = scenario.robot_radius
        self.step_count = 0
        self._trail = []
        _, verts, parts, owners, self._scene, split = self._obstacle_geometry(scenario)
        self._scene_shared = True  # the cached scene: copied before the episode adds to it
        self._physics = Physics(scenario.arena, scenario.start, scenario.robot_radius, parts,
                                max_speed=self._max_speed, max_turn_rate=self._max_turn_rate,
                                max_accel=self.max_accel,
                                max_angular_accel=self.max_angular_accel, dt=self._dt,
                                substeps=self.substeps, mass=self.ROBOT_MASS)
        self._obstacles = list(verts)
        # per obstacle of ``_obstacles``, its convex parts (the planner's follower reads them)
        self._obstacle_parts = list(split)
        table = self._event_table(scenario)
        self._events = ScenarioEvents(table, FreeSpace(table, goal=scenario.goal))
        self._goal_x, self._goal_y = scenario.goal
        self._layout.set_goal(scenario.goal, scenario.goal_tolerance, scenario.arena)
        self._reward_keys = (("sparse", "collision") if self.reward_type == "sparse"
                             else ("progress", "success", "collision", "time"))
        x0, y0, x1, y1 = scenario.arena
        self._collision_penalty = self._worst_collision(math.hypot(x1 - x0, y1 - y0))
        self._sense()
        self._distance = math.hypot(self._goal_x - self._x, self._goal_y - self._y)
        self._reached = self._is_success()  # the success bonus is paid on arrival only
        if self._events.pending:
            self._fire_events()
        if self.render_mode is not None:
            self._trail.append((self._x, self._y))
            if self._renderer is not None:
                self._renderer.set_arena(scenario.arena)

    def _sense(self) -> None:
        """Read the robot pose from pymunk and scan the lidar (called after physics)."""
        body = self._physics.body
        x, y = body.position
        angle = body.angle
        self._x, self._y = x, y
        self._heading = (angle + math.pi) % (2.0 * math.pi) - math.pi
        _, nearest = self._scene.scan(x, y, angle, out=self._ranges, hits=self._hits)
        self._clearance = max(nearest - self._radius, 0.0)

    def _fire_events(self) -> None:
        """Apply the pending events whose trigger is met (class doc, "Episode End"; the rules
        in :mod:`~fuzzy_gym.envs.events`), then scan the lidar again if any fired."""
        if self._events.fire(self._x, self._y, self.step_count, self._insert_obstacle):
            self._sense()

    def _insert_obstacle(self, verts: np.ndarray) -> None:
        """Put a validated polygon into the physics, the lidar and :attr:`obstacles`."""
        verts.flags.writeable = False
        parts = convex_parts(verts)
        self._physics.add_parts(parts)
        self._obstacles.append(verts)
        self._obstacle_parts.append(parts)
        if self._scene_shared:
            self._scene, self._scene_shared = self._scene.copy(), False
        self._scene.add(parts, len(self._obstacles) - 1)

    def _draw_map(self) -> Scenario:
        """The map of a reset with ``random_map``: a new one, or with ``num_maps`` the one of a
        seed drawn among them (:attr:`map_cache` holds those built)."""
        if self.num_maps is None:
            # a training map: a seed no evaluation suite uses (fuzzy_gym.envs.TRAIN_SEED_START)
            seed = int(self.np_random.integers(TRAIN_SEED_START, TRAIN_SEED_STOP))
            self._map_seed = seed
            return self._generated(seed)
        seed = self.start_seed + int(self.np_random.integers(self.num_maps))
        self._map_seed = seed
        self._map_key = ("scenario", seed, self._map_kwargs_key)
        return self._map_cache.get(self._map_key, lambda: self._generated(seed))

    def _generated(self, seed: int) -> Scenario:
        """``generate_scenario(seed, **map_kwargs)``, by a :class:`~fuzzy_gym.generate.
        MapGenerator` of the env's ``map_kwargs`` (their errors at the first draw), made again
        where they have changed since."""
        key = repr(sorted(self.map_kwargs.items()))
        if self._generator is None or self._generator[0] != key:
            self._generator = (key, MapGenerator(**self.map_kwargs))
        return self._generator[1].draw(seed)

    def _obstacle_geometry(self, scenario: Scenario) -> tuple:
        """``(scenario, verts, parts, owners, scene, split)`` of the scenario's obstacles
        (cached: the last scenario's, and a drawn map's in :attr:`map_cache`)."""
        if self._map_key is not None:
            key = ("geometry", self._map_key, self.n_beams, self.lidar_range)
            return self._map_cache.get(key, lambda: self._new_geometry(scenario))
        cache = self._cache
        if cache is None or not _same_map(cache[0], scenario):
            # the convex decomposition and the lidar geometry of a scenario do not change:
            # computed once per scenario, not at every reset
            cache = self._cache = self._new_geometry(scenario)
        return cache

    def _new_geometry(self, scenario: Scenario) -> tuple:
        """``(scenario, verts, parts, owners, scene, split)``: the obstacles as read-only arrays,
        their convex parts, the lidar scene (shared: copied before an episode adds to it) and
        the parts per obstacle."""
        verts = [np.asarray(poly, dtype=float) for poly in scenario.obstacles]
        for v in verts:
            v.flags.writeable = False
        split = convex_parts_of(verts)
        parts = [p for ps in split for p in ps]
        owners = [i for i, ps in enumerate(split) for _ in ps]
        scene = GrowingScene(parts, scenario.arena, self._beam_angles, self.lidar_range, owners)
        return (scenario, verts, parts, owners, scene, split)

    def _event_table(self, scenario: Scenario) -> EventTable:
        """The events' polygons and triggers of ``scenario`` (built once per scenario)."""
        if self._map_key is not None:
            return self._map_cache.get(("events", self._map_key), lambda: EventTable(scenario))
        cached = self._event_cache
        if cached is None or not _same_map(cached.scenario, scenario):
            self._event_cache = EventTable(scenario)
        return self._event_cache

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle; a new one opens on render()
        return state


def _same_map(a: Scenario, b: Scenario) -> bool:
    """Whether two scenarios have the same map for the env's per-map caches: the same
    obstacles and events (the same objects: a drawn start or goal keeps them), arena and robot
    radius. Start and goal may differ."""
    return (a.obstacles is b.obstacles and a.events is b.events
            and tuple(a.arena) == tuple(b.arena) and a.robot_radius == b.robot_radius)


def make_env(**kwargs: Any) -> gym.Env:
    """The registered ids' entry point: a :class:`FuzzyNavEnv` of ``kwargs`` in a Gymnasium
    ``TimeLimit`` of its :attr:`~FuzzyNavEnv.max_steps`, read from the scenario it is made
    with, so that ``env.spec.max_episode_steps`` is the limit its episodes truncate at."""
    env = FuzzyNavEnv(**kwargs)
    # looked up at each call, as gym.make does: a library that replaces Gymnasium's TimeLimit
    # (rl-zoo3 does) gets its own here too, and the env pickles by the class it holds
    return gym.wrappers.TimeLimit(env, env.max_steps)


make_env.metadata = FuzzyNavEnv.metadata  # gym.make reads the render modes from the creator
