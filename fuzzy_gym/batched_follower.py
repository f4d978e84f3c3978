"""The paper's planner driving N envs at once: N planner commands in one compiled call.

:class:`BatchedFollower` holds one :class:`~fuzzy_gym.follower.PlannerFollower` per sub-env (one
planner per sub-env's map, from the env's ``map_cache`` as the single follower takes it) and
steps all of them in one compiled call: :func:`residual_batch` (the residual's step under the
safety rules of version 2: the planner's command, its nearest surfaces, the sum with the
agent's action and the rules with the braking envelope) or :func:`shielded_batch` (the planner's
command through the braking envelope, as ``agents.FuzzyPolicy`` sends it). Each row is the
single follower's one-call step (:func:`fuzzy_gym.follower.follow_residual`,
:func:`~fuzzy_gym.follower.follow_shielded`) on that row's numbers, the same compiled functions
in the same order, so every command is the single follower's bit for bit.

The rows' planners are the numba typed ``List`` of their :class:`~fuzzy_gym.fuzzy.point.PointTables`
(one type whatever the map), their known surfaces one ``(M, 4)`` array with row offsets. A row
is taken again only where its sub-env's map changed (a reset to another map, an obstacle added,
in seen mode an obstacle the lidar hit); the other rows cost an identity check a step.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba import njit
from numba.typed import List

from fuzzy_gym.follower import (
    PlannerFollower,
    compiled_entry,
    follow_command,
    follow_residual,
    follow_shielded,
)
from fuzzy_gym.shield import SHIELD_MARGIN

__all__ = ["BatchedFollower", "residual_batch", "shielded_batch", "mix_batch"]

_FLOAT32 = np.dtype(np.float32)
_OBSTACLES = operator.attrgetter("_obstacles")  # a FuzzyNavEnv's own obstacle list


@njit(cache=True)
def residual_batch(tables, segments: np.ndarray, offsets: np.ndarray, poses: np.ndarray,
                   motor: np.ndarray, actions: np.ndarray, scale: float, dyn: np.ndarray,
                   held: np.ndarray, rules: np.ndarray, live: np.ndarray, commit: bool,
                   command: np.ndarray, sent: np.ndarray, r: np.ndarray, alpha: np.ndarray,
                   bound: np.ndarray, late: np.ndarray, nearest: np.ndarray) -> None:
    """The residual's step of version 2 for every row ``i`` with ``live[i]``, as
    :func:`fuzzy_gym.follower.residual_into` computes it for one env: the planner of
    ``tables[i]`` at the pose ``poses[i]`` ``(x, y, heading)`` and the motor state ``motor[i]``
    ``(v, w)``, the agent's action ``actions[i]`` (float64) times ``scale``, the rows' motor
    limits ``dyn[i]`` (``Dynamics.as_tuple``), the turn last sent ``held[i]``, the known
    surfaces ``segments[offsets[i]:offsets[i + 1]]`` and the rules' constants ``rules[i]``
    (band, progress kept, margin). Writes the planner's command into ``command[i]``, the
    command sent into ``sent[i]`` (both float32), the nearest surfaces into ``r[i]``,
    ``alpha[i]`` (how many into ``nearest[i]``), ``bound[i]``, ``late[i]``; with ``commit`` the
    turn sent into ``held[i]``. Nothing is checked (every live pose finite and in its arena)."""
    for i in range(len(tables)):
        if not live[i]:
            continue
        d = dyn[i]
        dyn_i = (d[0], d[1], d[2], d[3], d[4], d[5])
        s0, s1, b, lt, n = follow_residual(
            tables[i], poses[i, 0], poses[i, 1], poses[i, 2], actions[i, 0], actions[i, 1],
            scale, motor[i, 0], motor[i, 1], dyn_i, held[i], segments[offsets[i]:offsets[i + 1]],
            rules[i, 0], rules[i, 1], rules[i, 2], command[i], r[i], alpha[i])
        sent[i, 0], sent[i, 1] = s0, s1
        bound[i], late[i], nearest[i] = b, lt, n
        if commit:
            held[i] = float(s1)


@njit(cache=True)
def shielded_batch(tables, segments: np.ndarray, offsets: np.ndarray, poses: np.ndarray,
                   motor: np.ndarray, dyn: np.ndarray, held: np.ndarray, rules: np.ndarray,
                   live: np.ndarray, command: np.ndarray, sent: np.ndarray, bound: np.ndarray,
                   late: np.ndarray) -> None:
    """The planner's command through the braking envelope for every live row, as
    :func:`fuzzy_gym.follower.shielded_into` computes it for one env (arguments as
    :func:`residual_batch`; the margin is ``rules[i, 2]``); the turn sent goes into
    ``held[i]`` (the command is sent)."""
    for i in range(len(tables)):
        if not live[i]:
            continue
        d = dyn[i]
        dyn_i = (d[0], d[1], d[2], d[3], d[4], d[5])
        s0, s1, b, lt = follow_shielded(
            tables[i], poses[i, 0], poses[i, 1], poses[i, 2], motor[i, 0], motor[i, 1], dyn_i,
            held[i], segments[offsets[i]:offsets[i + 1]], rules[i, 2], command[i])
        sent[i, 0], sent[i, 1] = s0, s1
        bound[i], late[i] = b, lt
        held[i] = float(s1)


@njit(cache=True)
def mix_batch(tables, poses: np.ndarray, dyn: np.ndarray, actions: np.ndarray, scale: float,
              live: np.ndarray, command: np.ndarray, sent: np.ndarray) -> None:
    """The residual without the safety rules for every live row: the planner's command
    (:func:`fuzzy_gym.follower.follow_command`'s, into ``command[i]``) plus ``scale`` times
    the agent's action, clipped to ``[-1, 1]`` in float32 (as the residual wrapper adds them
    with numpy), into ``sent[i]``."""
    r = np.empty(0)
    alpha = np.empty((0, 2))
    s = np.float32(scale)
    for i in range(len(tables)):
        if not live[i]:
            continue
        follow_command(tables[i], poses[i, 0], poses[i, 1], poses[i, 2], dyn[i, 0], dyn[i, 1],
                       command[i], r, alpha)
        for k in range(2):
            c = command[i, k] + s * np.float32(actions[i, k])
            sent[i, k] = min(max(c, np.float32(-1.0)), np.float32(1.0))


class BatchedFollower:
    """Drive the FuzzyNav envs ``envs`` (one per row; each read as
    :class:`~fuzzy_gym.follower.PlannerFollower` reads its env) by the fuzzy planner, all rows
    in one compiled call a step (``knowledge``: ``"full"`` or ``"seen"``, per row; other
    keywords: :class:`~fuzzy_gym.fuzzy.FuzzyParams`). Where the envs are the sub-envs of a
    vector env that holds their state in arrays (the native vector env), ``state()`` gives the
    poses ``(N, 3)`` and motor states ``(N, 2)`` and ``sync(i)`` brings sub-env ``i``'s own
    state up to date before a Python path reads it (seen mode, a robot outside its arena).

    :meth:`residual` is :class:`fuzzy_gym.wrappers.FuzzyActionWrapper`'s step (safety version 2,
    or none) for N agents' actions; :meth:`shielded` is ``agents.FuzzyPolicy``'s command under
    the braking envelope. A row's planner, known surfaces and constants are taken again only
    where its map changed since its last step; :meth:`reset` starts the rows of new episodes.
    """

    def __init__(self, envs: Sequence[Any], knowledge: str = "full",
                 state: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None,
                 sync: Callable[[int], Any] | None = None, **params):
        if len(envs) == 0:
            raise ValueError("envs: expected at least one env, got none")
        self.followers = [PlannerFollower(e, knowledge, **params) for e in envs]
        self.knowledge = self.followers[0].map.knowledge
        n = self.num_envs = len(envs)
        # per row: what its planner was taken at (the env's obstacle list and its length where
        # a look at them tells a change, else True); None: to be taken
        self._rows: list[Any] = [None] * n
        self._segs: list[np.ndarray | None] = [None] * n
        self.tables: List | None = None  # the rows' PointTables
        self.segments = np.empty((0, 4))
        self.offsets = np.zeros(n + 1, dtype=np.int64)
        self.dyn = np.zeros((n, 6))  # Dynamics.as_tuple per row
        self.arena = np.zeros((n, 4))
        self.rules = np.zeros((n, 3))  # band, progress kept, the envelope's margin
        self.held = np.zeros(n)  # the turn last sent under the envelope
        self.poses, self.motor = np.zeros((n, 3)), np.zeros((n, 2))
        self.command = np.zeros((n, 2), dtype=np.float32)  # the planner's command
        self.r, self.alpha = np.zeros((n, 2)), np.zeros((n, 2, 2))
        self.nearest = np.zeros(n, dtype=np.int64)
        self._direct = all(f._direct for f in self.followers)
        self._bares = [f._bare for f in self.followers]
        # full knowledge of FuzzyNavEnvs' own: a step looks at every row at once (_unchanged)
        self._fast = self._direct and self.knowledge == "full"
        self._taken: tuple | None = None  # the rows' obstacle lists and lengths when taken
        self._state, self._sync = state, sync
        self._residual_call = residual_batch
        self._shielded_call = shielded_batch

    def __getstate__(self) -> dict:
        """A copy or a pickle takes every row again at its first step (numba objects stay)."""
        state = self.__dict__.copy()
        state["tables"], state["_rows"] = None, [None] * self.num_envs
        state["_taken"] = None
        state["_residual_call"], state["_shielded_call"] = residual_batch, shielded_batch
        return state

    def reset(self, rows: np.ndarray | None = None) -> None:
        """New episodes in ``rows`` (a bool mask; None: every row), after their envs reset: the
        follower forgets what it saw (seen mode), the envelope starts at rest, the row is taken
        again at its next step."""
        idx = range(self.num_envs) if rows is None else np.flatnonzero(rows).tolist()
        for i in idx:
            f = self.followers[i]
            f.map.forget()
            f.reset()
            self.held[i] = 0.0
            self._rows[i] = None
        self._taken = None

    # --- the rows' planners ----------------------------------------------------------------
    def refresh(self, live: np.ndarray | None = None) -> bool:
        """Every live row's planner in step with the map its env knows now (the single
        follower's :meth:`~fuzzy_gym.follower.PlannerFollower.refresh`), taken again where it
        changed: whether any row was."""
        if self._fast and self._unchanged():
            return False
        changed = False
        full = self.knowledge == "full"
        rows, followers = self._rows, self.followers
        idx = range(self.num_envs) if live is None else np.flatnonzero(live).tolist()
        for i in idx:
            row, f = rows[i], followers[i]
            if full and f._direct:
                obstacles = f._bare._obstacles
                if row is not None and row[0] is obstacles and len(obstacles) == row[1]:
                    continue
                f.refresh()
            else:
                self._bring(i)
                if not f.refresh() and row is not None:
                    continue
            self._take(i)
            changed = True
        if changed:
            self._pack()
        if self._fast:
            taken = [r[0] if r is not None else None for r in rows]
            self._taken = (taken, [-1 if t is None else len(t) for t in taken])
        return changed

    def _unchanged(self) -> bool:
        """Full knowledge of FuzzyNavEnvs' own: whether every row was taken at its env's
        obstacle list as it is now (the same list, as long: a reset binds a new one, an added
        obstacle lengthens it), looked at without a Python loop over the rows."""
        now = list(map(_OBSTACLES, self._bares))
        taken = self._taken
        return (taken is not None and all(map(operator.is_, now, taken[0]))
                and list(map(len, now)) == taken[1])

    def _bring(self, i: int) -> None:
        """Sub-env ``i``'s own state up to date (``sync``) before a Python path reads it."""
        if self._sync is not None:
            self._sync(i)

    def _take(self, i: int) -> None:
        """Row ``i`` from its follower (in step): its point tables, known surfaces, motor
        limits, arena and the rules' constants."""
        f = self.followers[i]
        planner = f.planner
        if self.tables is None:
            self.tables = List([planner.point_tables] * self.num_envs)
        else:
            self.tables[i] = planner.point_tables
        self._segs[i] = f._known_segments()
        band, fraction = f._rule_constants()
        self.rules[i] = (band, fraction, SHIELD_MARGIN)
        self.dyn[i] = f._dyn
        self.arena[i] = planner.arena
        obstacles = f._bare._obstacles if f._direct else None
        self._rows[i] = (obstacles, len(obstacles)) if obstacles is not None else True

    def _pack(self) -> None:
        """The rows' known surfaces into one array with offsets (a row not taken yet: none)."""
        segs = [np.empty((0, 4)) if s is None else s for s in self._segs]
        self.offsets[1:] = np.cumsum([len(s) for s in segs])
        self.segments = np.ascontiguousarray(np.concatenate(segs), dtype=np.float64)

    def gather(self, live: np.ndarray | None = None) -> None:
        """The envs' poses and motor states into :attr:`poses`, :attr:`motor` (a FuzzyNavEnv's
        own state read as numbers, as the single follower's one-call steps read it)."""
        if self._state is not None:
            self.poses[:], self.motor[:] = self._state()
            return
        if self._direct:
            bares = self._bares
            self.poses[:] = [(u._x, u._y, u._heading) for u in bares]
            self.motor[:] = [(p.v, p.w) for p in [u._physics for u in bares]]
            return
        for i, f in enumerate(self.followers):
            u = f._bare
            self.poses[i] = u.robot_pose
            self.motor[i] = [float(c) for c in u.robot_velocity]

    def _inside(self, live: np.ndarray) -> np.ndarray:
        """The live rows whose robot is in its arena (NaN is not): the others take the single
        follower's checked path."""
        p, a = self.poses, self.arena
        with np.errstate(invalid="ignore"):
            inside = ((a[:, 0] <= p[:, 0]) & (p[:, 0] <= a[:, 2])
                      & (a[:, 1] <= p[:, 1]) & (p[:, 1] <= a[:, 3]))
        return live & inside

    def _prepare(self, live: np.ndarray | None, poses, motor) -> tuple[np.ndarray, np.ndarray]:
        """Rows in step, their state read: (the live mask, the rows the compiled call takes)."""
        live = np.ones(self.num_envs, dtype=bool) if live is None else np.asarray(live, bool)
        self.refresh(live)
        if poses is None:
            self.gather(live)
        else:
            self.poses[:] = poses
            self.motor[:] = motor
        return live, self._inside(live)

    # --- the steps ---------------------------------------------------------------------------
    def residual(self, actions: np.ndarray, scale: float, safety: bool = True,
                 commit: bool = True, live: np.ndarray | None = None,
                 poses: np.ndarray | None = None, motor: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The residual's step for the agents' ``actions`` ``(N, 2)`` (finite, checked by the
        caller) at ``scale``: the commands to send ``(N, 2)`` float32, the planner's commands
        (another array), ``bound`` and ``late`` ``(N,)`` (False without ``safety``). With
        ``safety`` the rules of version 2 (:func:`residual_batch`), without it the sum alone
        (:func:`mix_batch`); ``commit``: the commands are sent (the next step's braking holds
        their turn). Rows outside ``live`` are skipped (zeros). ``poses`` ``(N, 3)`` and
        ``motor`` ``(N, 2)``: the envs' state where the caller has it as arrays."""
        live, hot = self._prepare(live, poses, motor)
        n = self.num_envs
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(n, 2)
        sent = np.zeros((n, 2), dtype=_FLOAT32)
        command = self.command
        command[~live] = 0.0
        bound, late = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        scale = float(scale)
        if not safety:
            mix_batch(self.tables, self.poses, self.dyn, a, scale, hot, command, sent)
        else:
            call = self._residual_call
            args = (self.tables, self.segments, self.offsets, self.poses, self.motor, a, scale,
                    self.dyn, self.held, self.rules, hot, bool(commit), command, sent, self.r,
                    self.alpha, bound, late, self.nearest)
            call(*args)
            if call is residual_batch:  # the first call: numba chose the types
                self._residual_call = compiled_entry(residual_batch, args)
        for i in np.flatnonzero(live & ~hot).tolist():  # outside the arena: the checked path
            self._residual_one(i, a[i], scale, safety, commit, sent, bound, late)
        return sent, command.copy(), bound, late

    def _residual_one(self, i: int, a: np.ndarray, scale: float, safety: bool, commit: bool,
                      sent, bound, late) -> None:
        """Row ``i`` through the single follower's checked path (its errors are its own)."""
        self._bring(i)
        f = self.followers[i]
        f._held_turn = float(self.held[i])
        if safety:
            s, c, b, lt = f._residual_step(float(a[0]), float(a[1]), scale, commit)
            bound[i], late[i] = b, lt
        else:
            c = f.observe(False)
            s = np.clip(c + scale * a.astype(np.float32), -1.0, 1.0)
        sent[i], self.command[i] = s, c
        self.held[i] = f._held_turn

    def shielded(self, live: np.ndarray | None = None, poses: np.ndarray | None = None,
                 motor: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``agents.FuzzyPolicy``'s commands (the planner's under the braking envelope, sent)
        for every live row: ``(N, 2)`` float32, ``bound``, ``late``."""
        live, hot = self._prepare(live, poses, motor)
        n = self.num_envs
        sent = np.zeros((n, 2), dtype=_FLOAT32)
        bound, late = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        call = self._shielded_call
        args = (self.tables, self.segments, self.offsets, self.poses, self.motor, self.dyn,
                self.held, self.rules, hot, self.command, sent, bound, late)
        call(*args)
        if call is shielded_batch:
            self._shielded_call = compiled_entry(shielded_batch, args)
        for i in np.flatnonzero(live & ~hot).tolist():
            self._bring(i)
            f = self.followers[i]
            f._held_turn = float(self.held[i])
            sent[i] = f.shielded_act()
            result = f.last_shield
            bound[i], late[i] = result.bound, result.late
            self.held[i] = f._held_turn
        return sent, bound, late

    def act(self, live: np.ndarray | None = None) -> np.ndarray:
        """The planner's own commands ``(N, 2)`` float32 (no safety rule), one compiled call."""
        live, hot = self._prepare(live, None, None)
        n = self.num_envs
        mix_batch(self.tables, self.poses, self.dyn, np.zeros((n, 2)), 0.0, hot, self.command,
                  np.zeros((n, 2), dtype=_FLOAT32))
        out = self.command.copy()
        out[~live] = 0.0
        for i in np.flatnonzero(live & ~hot).tolist():
            self._bring(i)
            out[i] = self.followers[i].act()
        return out
