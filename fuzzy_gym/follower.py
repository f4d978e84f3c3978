"""The paper's planner driving one env: eq. 17 at the robot, kept in step with the map.

:class:`PlannerFollower` holds a :class:`~fuzzy_gym.fuzzy.FuzzyPlanner` for the env's map (or
what is known of it, :mod:`fuzzy_gym.knowledge`), adds the obstacles that appear
(:meth:`FuzzyPlanner.add_obstacle`), and turns the reference velocity into the env's action
(:func:`fuzzy_gym.control.velocity_to_action`), under the safety rules where asked
(:mod:`fuzzy_gym.safety`, :mod:`fuzzy_gym.shield`: the braking envelope against the surfaces it
knows). The scripted ``agents.FuzzyPolicy`` and the residual
:class:`fuzzy_gym.wrappers.FuzzyActionWrapper` both drive the env through it. The planner of a
map met before comes from the env's ``map_cache`` (:mod:`fuzzy_gym.mapcache`), shared: the
follower extends copies of it, and callers must not change ``follower.planner`` either.
"""

from __future__ import annotations

import copy
import operator
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from fuzzy_gym.control import HEADING_GAIN, TURN_IN_PLACE, unicycle_command, velocity_to_action
from fuzzy_gym.envs.nav_env import FuzzyNavEnv
from fuzzy_gym.fuzzy import FuzzyParams, FuzzyPlanner
from fuzzy_gym.fuzzy.point import PointTables, nearest_at, point_velocity
from fuzzy_gym.geometry import arena_segments, polygon_segments
from fuzzy_gym.knowledge import MapKnowledge
from fuzzy_gym.mapcache import added_key, planner_key
from fuzzy_gym.safety import SAFETY_VERSION, check_safety_version, residual_safety
from fuzzy_gym.safety_kernels import residual_command
from fuzzy_gym.shield import SHIELD_MARGIN, Dynamics, ShieldResult
from fuzzy_gym.shield_kernels import envelope_command

__all__ = ["PlannerFollower", "StepInputs", "follow_command", "follow_shielded", "follow_residual",
           "residual_step", "residual_into", "shielded_into", "compiled_entry", "planner_for_env",
           "planner_params", "same_task", "ADD_AT_MOST", "NEAREST"]

#: obstacles that appeared since the last step that :meth:`PlannerFollower.sync` adds one by one
#: (``FuzzyPlanner.add_obstacle``); more than this at once and it rebuilds the planner
ADD_AT_MOST = 2
#: the nearest surfaces the residual's safety rules read (the field's contact band acts on two)
NEAREST = 2
_FLOAT32 = np.dtype(np.float32)  # the commands' dtype
_empty = np.empty  # bound once: the one-call steps allocate their commands with it


def planner_params(env: Any, **params) -> FuzzyParams:
    """The planner's parameters for ``env``: ``v_att`` defaults to half the env's top speed, so
    the drift of eq. 18 (``2 v_att``) runs at top speed."""
    params.setdefault("v_att", 0.5 * env.unwrapped.max_speed)
    return FuzzyParams(**params)


def planner_for_env(env: Any, obstacles: list | None = None, **params) -> FuzzyPlanner:
    """A :class:`FuzzyPlanner` for the env's current map (scenario plus added obstacles), or for
    ``obstacles`` in its arena (parameters as :func:`planner_params`)."""
    u = env.unwrapped
    s = u.scenario
    obstacles = u.obstacles if obstacles is None else obstacles
    return FuzzyPlanner([np.asarray(o) for o in obstacles], s.arena, s.goal, s.robot_radius,
                        planner_params(env, **params))


def _known_parts(env: Any, obstacles: list) -> list | None:
    """Per obstacle of ``obstacles`` (arrays of the env's obstacle list), its convex parts as
    the FuzzyNav ``env`` (unwrapped) holds them; ``None`` where the env holds none for one of
    them."""
    held, parts = getattr(env, "_obstacles", None), getattr(env, "_obstacle_parts", None)
    if held is None or parts is None or len(parts) != len(held):
        return None
    if len(obstacles) == len(held) and all(map(operator.is_, obstacles, held)):
        return parts
    where = {id(v): k for k, v in enumerate(held)}
    out = []
    for v in obstacles:
        k = where.get(id(v))
        if k is None or held[k] is not v:
            return None
        out.append(parts[k])
    return out


def _planner_with_parts(env: Any, obstacles: list, **params) -> FuzzyPlanner:
    """:func:`planner_for_env` for ``obstacles`` of the env's, with the convex parts the env
    already holds (:func:`_known_parts`): the same planner, the obstacles not decomposed
    again."""
    parts = _known_parts(env.unwrapped, obstacles)
    if parts is None:
        return planner_for_env(env, obstacles, **params)
    s = env.unwrapped.scenario
    return FuzzyPlanner._with_parts(parts, [np.asarray(o) for o in obstacles], s.arena, s.goal,
                                    s.robot_radius, planner_params(env, **params))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def follow_command(pt: PointTables, x: float, y: float, heading: float, max_speed: float,
                   max_turn_rate: float, command: np.ndarray, r: np.ndarray,
                   alpha: np.ndarray) -> int:
    """Pose in, command out, in one compiled call: eq. 17 at ``(x, y)`` through the unicycle
    tracking (:func:`fuzzy_gym.control.unicycle_command`, the defaults of
    :func:`~fuzzy_gym.control.velocity_to_action`) into ``command`` ``(2,)`` float32, and the
    ``len(r)`` nearest surfaces there (``FuzzyPlanner.nearest_surfaces``) into ``r``,
    ``alpha``; returns how many of those were written. ``pt`` is the planner's
    ``point_tables``; nothing is checked (the point must be finite and in the arena)."""
    vx, vy = point_velocity(pt, x, y)
    command[0], command[1] = unicycle_command(vx, vy, heading, max_speed, max_turn_rate,
                                              HEADING_GAIN, TURN_IN_PLACE)
    if len(r) == 0:
        return 0
    return nearest_at(pt, x, y, r, alpha)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def follow_shielded(pt: PointTables, x: float, y: float, heading: float, v: float, w: float,
                    dyn, held_turn: float, segments: np.ndarray, margin: float,
                    command: np.ndarray) -> tuple[np.float32, np.float32, bool, bool]:
    """:func:`follow_command` (the planner's command into ``command``) and that command
    through the braking envelope (:func:`fuzzy_gym.shield_kernels.envelope_command` at the
    motor state ``v, w``, ``dyn`` as ``Dynamics.as_tuple``) in one compiled call: the command
    sent, ``bound`` and ``late`` (:class:`fuzzy_gym.shield.ShieldResult`). Nothing is checked
    (as :func:`follow_command`)."""
    vx, vy = point_velocity(pt, x, y)
    command[0], command[1] = unicycle_command(vx, vy, heading, dyn[0], dyn[1],
                                              HEADING_GAIN, TURN_IN_PLACE)
    return envelope_command(np.float64(command[0]), np.float64(command[1]), x, y, heading, v, w,
                            dyn, held_turn, segments, margin)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def residual_step(p0: float, p1: float, a0: float, a1: float, scale: float, x: float,
                  y: float, heading: float, v: float, w: float, dyn, held_turn: float,
                  segments: np.ndarray, r: np.ndarray, alpha: np.ndarray, n: int, band: float,
                  fraction: float, margin: float
                  ) -> tuple[np.float32, np.float32, bool, bool]:
    """The residual's step under the safety rules of version 2 in one compiled call: the
    combined command ``clip(p + scale * a, -1, 1)`` in float32 (as numpy computes it for the
    float32 planner's command ``p``, the agent's action ``a`` rounded to float32 and a Python
    float ``scale``), then :func:`fuzzy_gym.safety_kernels.residual_command` against the
    first ``n`` of the nearest surfaces ``r``, ``alpha``: the command sent, ``bound`` and
    ``late``. Nothing is checked."""
    s = np.float32(scale)
    c0 = np.float32(p0) + s * np.float32(a0)
    c1 = np.float32(p1) + s * np.float32(a1)
    c0 = min(max(c0, np.float32(-1.0)), np.float32(1.0))
    c1 = min(max(c1, np.float32(-1.0)), np.float32(1.0))
    return residual_command(p0, p1, np.float64(c0), np.float64(c1), x, y, heading, v, w, dyn,
                            held_turn, segments, r[:n], alpha[:n], band, fraction, margin)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def follow_residual(pt: PointTables, x: float, y: float, heading: float, a0: float, a1: float,
                    scale: float, v: float, w: float, dyn, held_turn: float,
                    segments: np.ndarray, band: float, fraction: float, margin: float,
                    command: np.ndarray, r: np.ndarray, alpha: np.ndarray
                    ) -> tuple[np.float32, np.float32, bool, bool, int]:
    """The residual's whole step in one compiled call: :func:`follow_command` (the planner's
    command into ``command``, its nearest surfaces into ``r``, ``alpha``, ``dyn[0]``,
    ``dyn[1]`` the speed and turn scales) and :func:`residual_step` on that command: the
    command sent, ``bound``, ``late`` and how many nearest surfaces were written. Nothing is
    checked."""
    n = follow_command(pt, x, y, heading, dyn[0], dyn[1], command, r, alpha)
    s0, s1, bound, late = residual_step(np.float64(command[0]), np.float64(command[1]), a0, a1,
                                        scale, x, y, heading, v, w, dyn, held_turn, segments,
                                        r, alpha, n, band, fraction, margin)
    return s0, s1, bound, late, n


@njit(cache=True)
def residual_into(pt: PointTables, x: float, y: float, heading: float, a0: float, a1: float,
                  scale: float, v: float, w: float, held_turn: float, segments: np.ndarray,
                  k: np.ndarray, command: np.ndarray, sent: np.ndarray, r: np.ndarray,
                  alpha: np.ndarray) -> tuple[bool, bool, float, int]:
    """:func:`follow_residual` with the command sent written into ``sent`` ``(2,)`` float32
    (the planner's into ``command``) and the constants in one float64 array ``k`` (the six of
    ``dyn``, then the rules' contact band, progress kept and envelope margin): ``bound``,
    ``late``, the turn sent (a float, the one the next step's braking holds) and how many
    nearest surfaces were written. Nothing is checked."""
    dyn = (k[0], k[1], k[2], k[3], k[4], k[5])
    s0, s1, bound, late, n = follow_residual(pt, x, y, heading, a0, a1, scale, v, w, dyn,
                                             held_turn, segments, k[6], k[7], k[8], command,
                                             r, alpha)
    sent[0], sent[1] = s0, s1
    return bound, late, float(s1), n


@njit(cache=True)
def shielded_into(pt: PointTables, x: float, y: float, heading: float, v: float, w: float,
                  held_turn: float, segments: np.ndarray, k: np.ndarray, command: np.ndarray,
                  sent: np.ndarray) -> tuple[bool, bool, float]:
    """:func:`follow_shielded` with the command sent written into ``sent`` ``(2,)`` float32
    (the planner's into ``command``), the constants ``k`` as :func:`residual_into`'s (its
    last the envelope's margin): ``bound``, ``late`` and the turn sent (a float). Nothing is
    checked."""
    dyn = (k[0], k[1], k[2], k[3], k[4], k[5])
    s0, s1, bound, late = follow_shielded(pt, x, y, heading, v, w, dyn, held_turn, segments,
                                          k[8], command)
    sent[0], sent[1] = s0, s1
    return bound, late, float(s1)


def compiled_entry(kernel, args: tuple):
    """The compiled function that the numba dispatcher ``kernel`` runs for ``args`` (called
    with them before), or ``kernel`` itself where it ran another: called with arguments of
    exactly these types, the entry skips the dispatcher's type resolution (about a
    microsecond for a structref such as :class:`PointTables`), so a caller keeps it only
    while its arguments keep their types."""
    signature = tuple(kernel.typeof_pyval(a) for a in args)
    try:
        return kernel.get_overload(signature)
    except KeyError:
        return kernel


class StepInputs(NamedTuple):
    """What the safety rules read at the robot's state, gathered once per step
    (:meth:`PlannerFollower.inputs`)."""

    pose: np.ndarray  # (3,) x, y, heading
    velocity: tuple[float, float]  # the motor state (v, w)
    segments: np.ndarray  # (m, 4) the edges the braking envelope keeps clear of
    r: np.ndarray  # (n,) the distance to the planner's NEAREST nearest surfaces (eq. 2)
    alpha: np.ndarray  # (n, 2) their outward normals
    band: float  # m, the contact band (0.25 sigma)
    fraction: float  # the planner's progress a residual keeps (guide_floor)


def same_task(a: Any, b: Any) -> bool:
    """Whether scenarios ``a`` and ``b`` give the same planner: the same obstacles and events
    (the same objects, as a reset that draws only a start keeps them), arena, goal and robot
    radius; their starts may differ."""
    return (a is not None and a.obstacles is b.obstacles and a.events is b.events
            and tuple(a.arena) == tuple(b.arena) and tuple(a.goal) == tuple(b.goal)
            and a.robot_radius == b.robot_radius)


def _own_copy(planner: FuzzyPlanner) -> FuzzyPlanner:
    """A copy of ``planner`` that ``add_obstacle`` may extend, leaving ``planner`` as it is: its
    own obstacle list, the rest shared (``add_obstacle`` appends to the list and binds new
    surfaces, graph and tables, the state its refusal restores from the same kind of copy)."""
    twin = copy.copy(planner)
    twin.obstacles = list(planner.obstacles)
    return twin


class PlannerFollower:
    """Drive a FuzzyNav ``env`` by the fuzzy planner (``knowledge``: a :class:`MapKnowledge` or
    its name; other keywords: :class:`FuzzyParams`).

    A step costs one compiled call (:func:`follow_command`: the field at the robot, the
    unicycle tracking and, for the residual's rules, the nearest surfaces; with the braking
    envelope :func:`follow_shielded`, with the residual's rules of version 2
    :func:`follow_residual`) and a look at the obstacles known now (no Python loop over them
    where nothing changed)."""

    def __init__(self, env: Any, knowledge: MapKnowledge | str = "full", **params):
        if not all(hasattr(env.unwrapped, a)
                   for a in ("scenario", "obstacles", "robot_pose", "max_speed")):
            raise TypeError(f"env: the fuzzy planner needs a FuzzyNav env (scenario, obstacles, "
                            f"robot_pose), got {env}")
        planner_params(env, **params)  # bad parameters fail here, by name
        self.env = env
        self._bare = env.unwrapped  # a wrapper's bare env does not change
        self.map = knowledge if isinstance(knowledge, MapKnowledge) else MapKnowledge(knowledge)
        self.params = params
        self.planner: FuzzyPlanner | None = None
        self._key: tuple | None = None  # the planner's key in the env's map cache (None: own)
        self._scenario = None
        self._built_from: list = []  # the obstacle arrays the planner holds, in order
        self._changes = 0  # counts the planner's rebuilds and additions
        self._segments: tuple | None = None  # (changes, their segments)
        self._constants: tuple | None = None  # (planner, :meth:`_rule_constants`)
        # the last look with the nearest surfaces (:meth:`_look`): (the planner's point tables,
        # [x, y, heading], surfaces written); the command and the surfaces it wrote
        self._looked: tuple | None = None
        self._command = np.zeros(2, dtype=np.float32)
        self._r, self._alpha = np.empty(NEAREST), np.empty((NEAREST, 2))
        self._no_r, self._no_alpha = self._r[:0], self._alpha[:0]
        self._held_turn = 0.0  # the turn command last sent under the envelope
        # the env's motor limits and the robot's radius (``Dynamics.as_tuple``), read at a
        # reset and on a new map
        self._dyn = Dynamics.of(self._bare).as_tuple()
        # the envelope's verdict on the last command sent under it: a ShieldResult, or its
        # fields as a plain tuple until :attr:`last_shield` is read (None before one)
        self._last: tuple | None = None
        # the one-call steps read a FuzzyNavEnv's state as numbers (its pose, motor state and
        # obstacle list, as its public properties give them) where those properties are its own
        u = self._bare
        self._direct = isinstance(u, FuzzyNavEnv) and all(
            getattr(type(u), a) is getattr(FuzzyNavEnv, a)
            for a in ("obstacles", "robot_pose", "robot_velocity", "scenario"))
        # the planner's state for the one-call steps while the map known now is the one it
        # was taken at (:meth:`_ready`), and the compiled entries they call (:func:`compiled_entry`)
        self._hot: tuple | None = None
        self._residual_call = residual_into
        self._shielded_call = shielded_into

    def __getstate__(self) -> dict:
        """What a copy or a pickle keeps: everything but the last look's compiled point tables
        (numba objects; the planner pickles its own), which a copy finds again at its first
        look."""
        state = self.__dict__.copy()
        state["_looked"] = state["_hot"] = None
        state["_residual_call"], state["_shielded_call"] = residual_into, shielded_into
        return state

    @property
    def last_shield(self) -> ShieldResult | None:
        """The envelope's verdict on the last command sent under it (None before one)."""
        last = self._last
        if last is not None and type(last) is not ShieldResult:
            last = self._last = ShieldResult(*last)
        return last

    @last_shield.setter
    def last_shield(self, result: ShieldResult | None) -> None:
        self._last = result

    def reset(self) -> None:
        """A new episode: the planner is rebuilt where the map may differ (a new scenario; seen
        mode, which starts from the walls again), and kept where only the start moved (a
        planner depends on the map, the goal, the robot's radius, the knowledge and the
        parameters, never on the start: :func:`same_task`); the envelope starts at rest."""
        scenario = self._bare.scenario
        if self.map.knowledge == "seen":
            self.planner = None
        elif scenario is not self._scenario:
            if self.planner is not None and same_task(self._scenario, scenario):
                self._scenario = scenario  # refresh() still checks the obstacles known now
            else:
                self.planner = None
        self._dyn = Dynamics.of(self._bare).as_tuple()
        self._held_turn = 0.0
        self._last = self._hot = None

    def in_step(self) -> bool:
        """Whether the planner holds exactly the obstacles known now (the same arrays, so a reset
        that brings new ones, or the same number of other ones, is noticed)."""
        now, had = self.map.obstacles(self._bare), self._built_from
        return (self.planner is not None and self._bare.scenario is self._scenario
                and len(now) == len(had) and all(map(operator.is_, now, had)))

    def sync(self) -> FuzzyPlanner:
        """The planner for the map known now: rebuilt on a new map, else extended by the
        obstacles that appeared (``add_obstacle``; rebuilt when more than
        :data:`ADD_AT_MOST` appeared at once, as a seen-mode's first scan can: a rebuild costs
        about two additions, ``fuzzy-gym bench planner``, and gives the same planner)."""
        self.refresh()
        return self.planner

    def refresh(self) -> bool:
        """:meth:`sync`, and whether the planner changed (it was not :meth:`in_step`)."""
        u = self._bare
        now, had = self.map.obstacles(u), self._built_from
        n = len(had)
        same_map = self.planner is not None and u.scenario is self._scenario
        # map() stops at the shorter list: the planner's obstacles lead the ones known now
        if same_map and len(now) == n and all(map(operator.is_, now, had)):
            return False
        self._changes += 1
        self._hot = None
        if same_map and n <= len(now) <= n + ADD_AT_MOST and all(map(operator.is_, now, had)):
            for verts in now[n:]:
                self.planner, self._key = self._extended(verts)
        else:
            self.planner, self._key = self._planner_for(now)
            self._scenario = u.scenario
            self._dyn = Dynamics.of(u).as_tuple()
        self._built_from = list(now)
        return True

    def _planner_for(self, obstacles: list) -> tuple[FuzzyPlanner, tuple | None]:
        """A planner for ``obstacles`` in the env's map and its key: the one the env's
        ``map_cache`` holds for the same map and parameters (built there the first time), or a
        new one of the follower's own (key None) where the env keeps none."""
        cache = getattr(self.env.unwrapped, "map_cache", None)
        if cache is None:
            return _planner_with_parts(self.env, obstacles, **self.params), None
        s = self.env.unwrapped.scenario
        key = planner_key(obstacles, s.arena, s.goal, s.robot_radius,
                          planner_params(self.env, **self.params), self.map.knowledge)
        return cache.get(key, lambda: _planner_with_parts(self.env, obstacles,
                                                          **self.params)), key

    def _extended(self, verts: np.ndarray) -> tuple[FuzzyPlanner, tuple | None]:
        """The planner with ``verts`` added and its key: extended in place where it is the
        follower's own; else a copy extended, held by the map cache (a cached planner is
        never changed)."""
        planner, key = self.planner, self._key
        known = _known_parts(self._bare, [verts])
        parts = None if known is None else known[0]
        if key is None:
            planner._add_obstacle(verts, parts=parts)
            return planner, None

        def extend() -> FuzzyPlanner:
            twin = _own_copy(planner)
            twin._add_obstacle(verts, parts=parts)
            return twin

        new_key = added_key(key, verts)
        return self.env.unwrapped.map_cache.get(new_key, extend), new_key

    def reference_velocity(self) -> np.ndarray:
        """Eq. 17 at the robot's position (m/s, world frame)."""
        return self.sync().velocity(self._bare.robot_pose[:2])

    def act(self) -> np.ndarray:
        """The env's normalised action ``(2,)`` that follows the reference velocity."""
        self.refresh()
        return self._look(False).copy()

    def observe(self, nearest: bool = False) -> np.ndarray:
        """:meth:`act`; with ``nearest``, the planner's :data:`NEAREST` nearest surfaces at the
        robot are found in the same compiled call, for :meth:`inputs` at the same state."""
        self.refresh()
        return self._look(nearest).copy()

    def _look(self, nearest: bool) -> np.ndarray:
        """The planner's command at the robot's pose into ``self._command`` (and, with
        ``nearest``, its nearest surfaces there into ``self._r``, ``self._alpha``, remembered
        with the pose); the planner is in step (:meth:`refresh`)."""
        u, planner = self._bare, self.planner
        xyh = u.robot_pose.tolist()
        x, y, heading = xyh
        xmin, ymin, xmax, ymax = planner.arena
        self._looked = None
        if not (xmin <= x <= xmax and ymin <= y <= ymax):  # NaN too: the public checks say why
            pose = u.robot_pose
            self._command[:] = velocity_to_action(planner.velocity(pose[:2]), pose,
                                                  u.max_speed, u.max_turn_rate)
            return self._command
        pt = planner.point_tables
        r, alpha = (self._r, self._alpha) if nearest else (self._no_r, self._no_alpha)
        n = follow_command(pt, x, y, heading, self._dyn[0], self._dyn[1], self._command, r,
                           alpha)
        if nearest:
            self._looked = (pt, xyh, n)
        return self._command

    def inputs(self, nearest: bool = True) -> StepInputs:
        """What the safety rules read at the robot's state now (the planner in step): the pose,
        the motor state, the known :meth:`segments`, the planner's :data:`NEAREST` nearest
        surfaces (from the last :meth:`observe` where neither the robot nor the planner
        changed since; none without ``nearest``), the contact band and the progress kept."""
        u, planner = self._bare, self.planner
        pose = u.robot_pose
        looked = self._looked
        if not nearest:
            r, alpha = self._no_r, self._no_alpha
        # the planner's point tables are new after any change to it (add_obstacle)
        elif looked is None or looked[0] is not planner.point_tables or looked[1] != pose.tolist():
            r, alpha = planner.nearest_surfaces(pose[:2])
        else:
            r, alpha = self._r[: looked[2]].copy(), self._alpha[: looked[2]].copy()
        return StepInputs(pose, u.robot_velocity, self._known_segments(), r, alpha,
                          0.25 * planner.sigma, planner.params.guide_floor)

    def segments(self) -> np.ndarray:
        """``(m, 4)``: the edges of the obstacles the planner knows now and the arena's walls
        (what the braking envelope keeps clear of)."""
        self.refresh()
        return self._known_segments()

    def _known_segments(self) -> np.ndarray:
        """:meth:`segments` for the planner as it is (in step)."""
        cached = self._segments
        if cached is None or cached[0] != self._changes:
            arena = tuple(self._bare.scenario.arena)
            segs = np.concatenate([polygon_segments(self._built_from), arena_segments(arena)])
            cached = self._segments = (self._changes, segs)
        return cached[1]

    def envelope(self, action: np.ndarray) -> ShieldResult:
        """The braking envelope (as :func:`fuzzy_gym.shield.shield`) for ``action`` at the
        robot's state, against :meth:`segments`; nothing is remembered (:meth:`commit` does)."""
        self.refresh()
        return self._envelope(action, self.inputs(nearest=False))

    def _envelope(self, action: np.ndarray, s: StepInputs) -> ShieldResult:
        """:meth:`envelope` at the state ``s`` (the robot's now, the planner in step): one
        compiled call (:func:`fuzzy_gym.shield_kernels.envelope_command`)."""
        a = np.asarray(action, dtype=np.float32).reshape(2)
        x, y, heading = s.pose.tolist()
        v, w = (float(c) for c in s.velocity)
        c0, c1, bound, late = envelope_command(
            float(a[0]), float(a[1]), x, y, heading, v, w, self._dyn,
            self._held_turn, s.segments, SHIELD_MARGIN)
        return ShieldResult(np.array([c0, c1], dtype=np.float32), bound, late)

    def commit(self, result: ShieldResult) -> None:
        """Record that ``result``'s command is sent: its turn is the one the next step's
        braking holds (module :mod:`fuzzy_gym.shield`, the guarantee)."""
        self._held_turn = float(result.action[1])
        self.last_shield = result

    def shielded_act(self) -> np.ndarray:
        """:meth:`act` under the braking envelope (the command is sent: :meth:`commit`)."""
        at = self._hot_pose()
        if at is not None:  # the field and the envelope in one call
            hot, x, y, heading = at
            self._looked = None
            physics = self._bare._physics
            sent = _empty(2, _FLOAT32)
            call = self._shielded_call
            if call is shielded_into:  # the first call on this map: numba chooses the types
                args = (hot[2], x, y, heading, physics.v, physics.w, self._held_turn,
                        hot[3], hot[4], self._command, sent)
                bound, late, self._held_turn = call(*args)
                self._shielded_call = compiled_entry(shielded_into, args)
            else:
                bound, late, self._held_turn = call(
                    hot[2], x, y, heading, physics.v, physics.w, self._held_turn,
                    hot[3], hot[4], self._command, sent)
            self._last = (sent, bound, late)
            return sent
        self.refresh()
        u, planner = self._bare, self.planner
        x, y, heading = u.robot_pose.tolist()
        xmin, ymin, xmax, ymax = planner.arena
        if xmin <= x <= xmax and ymin <= y <= ymax:  # the field and the envelope in one call
            self._looked = None
            v, w = u.robot_velocity
            c0, c1, bound, late = follow_shielded(
                planner.point_tables, x, y, heading, float(v), float(w), self._dyn,
                self._held_turn, self._known_segments(), SHIELD_MARGIN, self._command)
            result = ShieldResult(np.array([c0, c1], dtype=np.float32), bound, late)
            self._held_turn = float(c1)
            self.last_shield = result
            return result.action
        command = self._look(False).copy()
        result = self._envelope(command, self.inputs(nearest=False))
        self.commit(result)
        return result.action

    def residual_safe(self, planner_action: np.ndarray, action: np.ndarray,
                      version: int = SAFETY_VERSION) -> ShieldResult:
        """``action`` under the residual's safety rules of ``version``
        (:mod:`fuzzy_gym.safety`) at the robot's pose against the planner's two nearest
        surfaces there (and, from version 2, the braking envelope against every surface it
        knows): the command to send, ``bound`` where the rules changed it, ``late`` as
        :class:`~fuzzy_gym.shield.ShieldResult`. Nothing is remembered (:meth:`commit`).
        Version 1 returns an action equal to the planner's as it is; version 2 sends it through
        the envelope, as :meth:`shielded_act`: a zero residual reproduces ``FuzzyPolicy``
        exactly under either."""
        version = check_safety_version(version, "version")
        self.refresh()
        s = self.inputs()
        heading = float(s.pose[2])
        if version == 2:  # the rules and the envelope in one compiled call
            p = np.asarray(planner_action, dtype=np.float32).reshape(2)
            a = np.asarray(action, dtype=np.float32).reshape(2)
            x, y, _ = s.pose.tolist()
            v, w = (float(c) for c in s.velocity)
            c0, c1, bound, late = residual_command(
                float(p[0]), float(p[1]), float(a[0]), float(a[1]), x, y, heading, v, w,
                self._dyn, self._held_turn, s.segments, s.r, s.alpha,
                float(s.band), float(s.fraction), SHIELD_MARGIN)
            return ShieldResult(np.array([c0, c1], dtype=np.float32), bound, late)
        u = self._bare
        out = residual_safety(planner_action, action, heading, s.r, s.alpha, s.band,
                              s.fraction, u.max_speed, u.max_turn_rate, u.max_accel, u.dt,
                              float(s.velocity[1]), u.max_angular_accel)
        return ShieldResult(out, not np.array_equal(out, action), False)

    def _residual_v2(self, planner_action: np.ndarray, a0: float, a1: float,
                     scale: float) -> ShieldResult:
        """:meth:`residual_safe` of version 2 for the combined command
        ``clip(planner_action + scale * a, -1, 1)`` (float32, as the residual wrapper adds
        them) of the agent's action ``a = (a0, a1)`` (finite floats) on ``planner_action``,
        the planner's command at the robot now (:meth:`observe` with its nearest surfaces, the
        planner in step): one compiled call (:func:`residual_step`)."""
        u, planner, looked = self._bare, self.planner, self._looked
        x, y, heading = xyh = u.robot_pose.tolist()
        if looked is None or looked[0] is not planner.point_tables or looked[1] != xyh:
            r, alpha = planner.nearest_surfaces(np.array([x, y]))
            n = len(r)
        else:
            r, alpha, n = self._r, self._alpha, looked[2]
        v, w = u.robot_velocity
        p0, p1 = planner_action.tolist()
        band, fraction = self._rule_constants()
        c0, c1, bound, late = residual_step(
            p0, p1, a0, a1, scale, x, y, heading, float(v), float(w), self._dyn,
            self._held_turn, self._known_segments(), r, alpha, n, band, fraction, SHIELD_MARGIN)
        return ShieldResult(np.array([c0, c1], dtype=np.float32), bound, late)

    def _residual_at(self, a0: float, a1: float,
                     scale: float) -> tuple[ShieldResult, np.ndarray]:
        """:meth:`_residual_step` without :meth:`commit`, as ``(ShieldResult, the planner's
        command)``."""
        sent, command, bound, late = self._residual_step(a0, a1, scale, False)
        return ShieldResult(sent, bound, late), command

    def _residual_at_checked(self, a0: float, a1: float,
                             scale: float) -> tuple[ShieldResult, np.ndarray]:
        """:meth:`observe` with the nearest surfaces and then :meth:`_residual_v2` for the
        agent's action ``(a0, a1)``, the map known now (:meth:`refresh` first), in one
        compiled call (:func:`follow_residual`): the verdict and the planner's command."""
        self.refresh()
        u, planner = self._bare, self.planner
        x, y, heading = xyh = u.robot_pose.tolist()
        xmin, ymin, xmax, ymax = planner.arena
        if not (xmin <= x <= xmax and ymin <= y <= ymax):  # the public checks say why
            command = self._look(True).copy()
            return self._residual_v2(command, a0, a1, scale), command
        v, w = u.robot_velocity
        band, fraction = self._rule_constants()
        pt = planner.point_tables
        c0, c1, bound, late, n = follow_residual(
            pt, x, y, heading, a0, a1, scale, float(v), float(w), self._dyn, self._held_turn,
            self._known_segments(), band, fraction, SHIELD_MARGIN, self._command, self._r,
            self._alpha)
        self._looked = (pt, xyh, n)
        return (ShieldResult(np.array([c0, c1], dtype=np.float32), bound, late),
                self._command.copy())

    def _ready(self) -> tuple | None:
        """The planner in step (:meth:`refresh`) and what the one-call steps read of it while
        the env's obstacle list stays the one it is now (the same list, as long: a reset binds a
        new one, an added obstacle lengthens it): ``(the list, its length, the point tables, the
        known segments, the constants ``k`` of :func:`residual_into`, the arena)``; None
        where each step must look (seen mode, an env that is not a FuzzyNavEnv's own, which
        the callers' own paths refresh)."""
        if not self._direct or self.map.knowledge != "full":
            return None
        self.refresh()
        planner, obstacles = self.planner, self._bare._obstacles
        band, fraction = self._rule_constants()
        self._residual_call, self._shielded_call = residual_into, shielded_into
        self._hot = (obstacles, len(obstacles), planner.point_tables, self._known_segments(),
                     np.array([*self._dyn, band, fraction, SHIELD_MARGIN]),
                     tuple(float(c) for c in planner.arena))
        return self._hot

    def _hot_pose(self) -> tuple | None:
        """``(tables, x, y, heading)`` for a one-call step: the map's kept tables (:meth:`_ready`,
        taken again where the env's obstacle list is another or longer) and the robot's pose, or
        None where the one-call step does not apply (no kept tables, or the robot outside the
        arena)."""
        u, hot = self._bare, self._hot
        if hot is None or u._obstacles is not hot[0] or len(hot[0]) != hot[1]:
            hot = self._ready()
            if hot is None:
                return None
        x, y = u._x, u._y
        xmin, ymin, xmax, ymax = hot[5]
        if xmin <= x <= xmax and ymin <= y <= ymax:
            return hot, x, y, u._heading
        return None

    def _residual_step(self, a0: float, a1: float, scale: float, commit: bool
                       ) -> tuple[np.ndarray, np.ndarray, bool, bool]:
        """The residual's step of version 2 for the agent's action ``(a0, a1)`` (finite
        floats) at ``scale``, the map known now, in one compiled call (:func:`residual_into`):
        the command to send (a new array), the planner's command (another), ``bound`` and
        ``late``; with ``commit``, remembered as sent (:meth:`commit`)."""
        at = self._hot_pose()
        if at is not None:
            hot, x, y, heading = at
            physics = self._bare._physics
            sent, command = _empty(2, _FLOAT32), _empty(2, _FLOAT32)
            call = self._residual_call
            if call is residual_into:  # the first call on this map: numba chooses the types
                args = (hot[2], x, y, heading, a0, a1, scale, physics.v, physics.w,
                        self._held_turn, hot[3], hot[4], command, sent, self._r, self._alpha)
                bound, late, turn, n = call(*args)
                self._residual_call = compiled_entry(residual_into, args)
            else:
                bound, late, turn, n = call(
                    hot[2], x, y, heading, a0, a1, scale, physics.v, physics.w,
                    self._held_turn, hot[3], hot[4], command, sent, self._r, self._alpha)
            self._looked = (hot[2], [x, y, heading], n)
            if commit:
                self._held_turn = turn
                self._last = (sent, bound, late)
            return sent, command, bound, late
        result, command = self._residual_at_checked(a0, a1, scale)
        if commit:
            self.commit(result)
        return result.action, command, result.bound, result.late

    def _rule_constants(self) -> tuple[float, float]:
        """The contact band (``0.25 sigma``) and the progress a residual keeps
        (``guide_floor``) of the planner as it is, as floats."""
        cached = self._constants
        if cached is None or cached[0] is not self.planner:
            planner = self.planner
            cached = self._constants = (planner, float(0.25 * planner.sigma),
                                        float(planner.params.guide_floor))
        return cached[1], cached[2]

    def safe(self, planner_action: np.ndarray, action: np.ndarray,
             version: int = SAFETY_VERSION) -> np.ndarray:
        """The command to send for ``action`` under the residual's safety rules of
        ``version`` (:meth:`residual_safe`), remembered as sent (:meth:`commit`)."""
        result = self.residual_safe(planner_action, action, version)
        if version == 2:
            self.commit(result)
        return result.action
