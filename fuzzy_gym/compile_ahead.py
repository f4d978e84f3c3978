"""The field's kernels compiled ahead, in a second process, while the planner's build compiles.

A first planner in an empty numba cache compiles twice over: the build's kernels (the crisp
graph, the surfaces, the tables; about half of the cold start) while it is constructed, then
the field's (:data:`KERNELS`: the batch field, the one-point field and the nearest surfaces;
the other half) at its first ``velocity`` call. numba compiles in one thread, under one lock
per process, so the second half waits for the first. Here, where the field's kernels are not
in the cache when a :class:`~fuzzy_gym.FuzzyPlanner` is first built, the planner starts one
child process (:func:`main`) that compiles them by their signatures
(:func:`signatures`: the types of the planner's tables, known before any table exists) and
writes them to numba's cache, while this process compiles the build; the first field call
then loads them. On two cores the two halves overlap.

The child holds, for each kernel it compiles, an exclusive lock on a file beside the cache
(``<cache folder>/fuzzy_gym-<kernel>.lock``, ``fcntl.flock``) from before it starts until the
kernel is in the cache. A process about to compile one of :data:`KERNELS` first waits for
that lock (numba asks the cache first: :func:`install` wraps that question), then loads the
kernel. The lock is how every case stays right:

- a child that fails, is killed or finds the cache read-only leaves the lock free and the
  cache without the kernel: the waiting process compiles it itself, as it would without a
  child;
- any process on the same cache folder waits for the same lock: the workers of a
  ``multiprocessing`` pool (fork or spawn), SB3's ``SubprocVecEnv``, ``pytest-xdist``. Where
  several start a child at once, one child compiles each kernel and the others compile
  nothing; no kernel compiles twice;
- a process that exits before its first field call ends its child (terminated and reaped at
  exit); one that has called the field leaves it to finish (seconds), and a child whose parent
  is gone finishes its kernels and exits.

It does nothing on one core (the two would take turns), where the field's kernels are cached
already (a second process), where the build's are (:func:`_build_compiles`: nothing to
overlap with), where numba caches nothing (``NUMBA_DISABLE_JIT``, no writable cache folder),
without ``fcntl`` (Windows), where numba's private cache API is not the one read here (another
numba version: the planner compiles in-process), in the child itself, or with
``FUZZY_GYM_COMPILE_AHEAD=0`` in the environment. A child that does not say it holds its locks
within :data:`READY_LIMIT_S` is killed.
The child's output is discarded; the compile notice (:class:`~fuzzy_gym.kernels.CompileWarning`)
is this process's, once.

After the field's kernels the child compiles :data:`AHEAD`, the build's Delaunay triangulation
(:mod:`fuzzy_gym.fuzzy.delaunay`), for later builds: no process waits for it. A build uses it
where it runs without compiling (:func:`ready`: compiled in this process, or in the cache with
no child writing it), else GEOS's triangulation (the same triangles), so it adds nothing to
the cold start. Where only it is missing from the cache, the first build starts a child for it
alone (with no notice: nothing here waits). At exit a child whose process has had its first
field call is left to finish (seconds: the field's last kernels, then the triangulation) and
exits alone; one whose process never called the field is ended.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import select
import subprocess
import sys
import threading
import time
from typing import Any

import numba
from numba import types

try:
    import fcntl
except ImportError:  # Windows: no flock, no compiling ahead
    fcntl = None

__all__ = ["KERNELS", "AHEAD", "ENV_VAR", "signatures", "start", "install", "ready", "main"]

ENV_VAR = "FUZZY_GYM_COMPILE_AHEAD"
"""``0``: never start a child; ``child``: this is the child (set by :func:`start`)."""

KERNELS = ("surface_distance_at", "new_scratch", "pruned_and_sight", "field_batch", "field_at",
           "nearest_at")
"""What the child compiles, in this order: three kernels that the build calls too (the surface
distance of one candidate, the working arrays of one point, the pruned candidate lists and the
sight lists of :mod:`fuzzy_gym.fuzzy.tables`, the build's last large kernel), first, so that the
build loads them instead of compiling them (the child has compiled them long before the build
gets there), then the batch field (the first ``velocity``), the one-point field and the nearest
surfaces. The build's kernels and the child's path to the batch field take about as long to
compile (about 20 s of CPU each): the two halves are even."""

FIELD = ("field_batch", "field_at", "nearest_at")
"""The kernels of :data:`KERNELS` that only the field calls (the others, the build calls too):
once a process has asked for one, its child's work left is seconds (:meth:`_Child.may_finish`)."""

AHEAD = ("delaunay",)
"""What the child compiles after :data:`KERNELS`, for builds to come: the compiled Delaunay
triangulation of the crisp graph (about 3 s of CPU). No process waits for it (:func:`ready`)."""

READY_LIMIT_S = 120.0
"""The longest a process waits for its child to say that it holds its locks."""

WAIT_LIMIT_S = 900.0
"""The longest a process waits for another's kernel before it compiles it itself."""

_CHILD = "import sys; from fuzzy_gym.compile_ahead import main; sys.exit(main(sys.argv[1:]))"


def _kernels() -> dict[str, Any]:
    from fuzzy_gym.fuzzy import delaunay, field, point, surfaces, tables

    return {"surface_distance_at": surfaces.surface_distance_at, "new_scratch": field.new_scratch,
            "pruned_and_sight": tables.pruned_and_sight, "field_batch": field.field_batch,
            "field_at": point.field_at, "nearest_at": point.nearest_at,
            "delaunay": delaunay.triangulate}


def _array(dtype, ndim: int = 1):
    return types.Array(dtype, ndim, "C")


def _surface_arrays_type() -> types.Type:
    from fuzzy_gym.fuzzy.surfaces import SurfaceArraysType

    f8, i8 = _array(types.float64), _array(types.int64)
    return SurfaceArraysType([
        ("edge_start", i8), ("ax", f8), ("ay", f8), ("ex", f8), ("ey", f8), ("inv_len2", f8),
        ("is_polygon", _array(types.boolean)), ("centroid_x", f8), ("centroid_y", f8),
        ("extent", f8), ("owner", i8), ("radius", types.float64)])


def _branch_arrays_type() -> types.Type:
    from fuzzy_gym.fuzzy.tables import BranchArraysType

    f, i, f8, i8 = types.float64, types.int64, _array(types.float64), _array(types.int64)
    return BranchArraysType([
        ("x0", f), ("y0", f), ("cell", f), ("nx", i), ("ny", i), ("n_surfaces", i),
        ("keys", i8), ("cell_start", i8), ("key_start", i8), ("key_count", i8),
        ("segs", _array(types.int32)), ("ax", f8), ("ay", f8), ("ex", f8), ("ey", f8),
        ("len2", f8), ("seg_branch", i8), ("cost_a", f8), ("cost_b", f8), ("left", i8),
        ("right", i8), ("next_branch", i8), ("ends", _array(types.float64, 3)),
        ("reach_cell", f), ("reach_nx", i), ("reach_ny", i), ("reach", f8)])


def _named_tuple_type(cls, field_types) -> types.Type:
    return types.NamedUniTuple(field_types[0], len(field_types), cls) if len(
        set(field_types)) == 1 else types.NamedTuple(field_types, cls)


def _field_tables_fields() -> list[tuple[str, types.Type]]:
    from fuzzy_gym.fuzzy.tables import FieldParams, SurfaceGrid

    f, i, b = types.float64, types.int64, types.boolean
    grid = _named_tuple_type(SurfaceGrid, (f, f, f, i, i, _array(i), _array(i)))
    params = _named_tuple_type(FieldParams, tuple(
        b if name in ("product_tnorm", "exponential_reference", "gate_goal_region") else f
        for name in FieldParams._fields))
    return [("surfaces", _surface_arrays_type()), ("grid", grid), ("sight", grid),
            ("branches", _branch_arrays_type()), ("params", params), ("max_candidates", i),
            ("per_key", i), ("max_entries", i)]


def field_tables_type() -> types.Type:
    """numba's type of a planner's :class:`~fuzzy_gym.fuzzy.tables.FieldTables` (every map
    gives the same), built from numba's types alone."""
    from fuzzy_gym.fuzzy.tables import FieldTablesType

    return FieldTablesType(_field_tables_fields())


def point_tables_type(tables: types.Type) -> types.Type:
    """numba's type of a planner's :class:`~fuzzy_gym.fuzzy.point.PointTables` whose field
    tables have type ``tables``."""
    from fuzzy_gym.fuzzy.point import PointTablesType
    from fuzzy_gym.fuzzy.tables import SCRATCH_FIELDS, ScratchType

    flags = ("absorbed", "hidden", "keep")
    ints = ("cand_id", "top", "seen", "branch", "pair", "best", "next_of", "guide_surface",
            "guide_key", "guide_end", "guide_blocker", "stamp", "sight")
    scratch = ScratchType([(name, _array(types.boolean if name in flags else types.int64
                                         if name in ints else types.float64))
                           for name in SCRATCH_FIELDS])
    return PointTablesType([("tables", tables), ("scratch", scratch),
                            ("near_table", _array(types.int64, 2)),
                            ("near_counts", _array(types.int64))])


def signatures() -> dict[str, tuple]:
    """Per kernel of :data:`KERNELS`, the argument types the planner calls it with."""
    tables = field_tables_type()
    point = point_tables_type(tables)
    f, i, f8, f8_2 = types.float64, types.int64, _array(types.float64), _array(types.float64, 2)
    i8 = _array(types.int64)
    # the surfaces, the cell lists (start, items), the grid (x0, y0, cell, ny), the rank, the
    # reach, whether to prune, the cells to redo, the old lists, the first id and how many added
    pruned = (_surface_arrays_type(), i8, i8, f, f, f, i, i, f, types.boolean,
              _array(types.boolean), types.UniTuple(i8, 4), i, i)
    return {"surface_distance_at": (_surface_arrays_type(), i, f, f),
            "new_scratch": (tables,), "pruned_and_sight": pruned,
            "field_batch": (tables, f8_2, f8_2),
            "field_at": (point, f, f, f8), "nearest_at": (point, f, f, f8, f8_2),
            **_ahead_signatures()}


def _ahead_signatures() -> dict[str, tuple]:
    """Per kernel of :data:`AHEAD`, its argument types (the sites and the frame, their count)."""
    return {"delaunay": (_array(types.float64, 2), types.int64)}


def _cache_of(dispatcher):
    """numba's cache object of ``dispatcher`` where it caches to disk (else ``None``)."""
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not hasattr(cache, "_cache_file") or not getattr(cache, "_enabled",
                                                                         False):
        return None
    return cache


def _lock_path(name: str, dispatcher) -> str | None:
    """The lock file of kernel ``name`` beside its cache (``None`` where there is no cache or
    numba names no cache folder)."""
    folder = getattr(_cache_of(dispatcher), "cache_path", None)
    return os.path.join(folder, f"fuzzy_gym-{name}.lock") if isinstance(folder, str) else None


def _open_lock(path: str) -> int | None:
    """A descriptor of the lock file at ``path`` (made where missing), ``None`` where that
    cannot be (a read-only cache)."""
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        return None


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def _is_cached(name: str, dispatcher, sig: tuple) -> bool:
    """Whether numba's cache holds ``dispatcher`` for ``sig`` (its index, read as numba reads
    it when it loads a kernel; any doubt reads as not cached)."""
    cache = _cache_of(dispatcher)
    try:
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 (numba's private cache layout changed: say no)
        return False


def _build_compiles() -> bool:
    """Whether a planner's build will compile here: a kernel of one of its modules is not in
    numba's cache (that module's cache is empty or stale). Where the build loads its kernels it
    takes a fraction of a second, too little to hide a compile behind."""
    from fuzzy_gym.fuzzy import branch_index, crisp_graph, reach, shortest_paths, surfaces, tables

    for d in (surfaces._new_surface_arrays, crisp_graph.first_equal, shortest_paths.dijkstra,
              reach.local_pairs, branch_index._chains, tables.pruned_and_sight):
        cache = _cache_of(d)
        if cache is None:
            return False
        if d.overloads:  # compiled here (its signatures, without listing them)
            continue
        try:
            if not cache._cache_file._load_index():
                return True
        except Exception:  # noqa: BLE001 (numba's private cache layout changed: say no)
            return False
    return False


class _Child:
    """This process's compile child: its process and whether it said it holds its locks."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.pid = 0  # the process that started it (a fork's copy of this object is not it)
        self.ready = False
        self.said_ready = False  # its first line read: it holds its locks
        self.waited: tuple[str, ...] = ()  # the kernels of KERNELS it compiles
        self.asked: set[str] = set()  # the kernels of KERNELS this process has asked for

    def mine(self) -> bool:
        return self.proc is not None and self.pid == os.getpid()

    def wait_ready(self) -> None:
        """Block until the child holds the locks of what it compiles (or has exited), at most
        :data:`READY_LIMIT_S` (a child that says nothing by then is ended)."""
        if not self.mine() or self.ready:
            return
        self.ready = True
        with contextlib.suppress(OSError, ValueError):
            if select.select([self.proc.stdout], [], [], READY_LIMIT_S)[0]:
                self.said_ready = bool(self.proc.stdout.readline())
            elif self.proc.poll() is None:
                self.proc.kill()

    def may_finish(self) -> bool:
        """Whether the child may finish alone when this process exits: it compiles nothing this
        process waits for (:data:`AHEAD` alone), or this process has had its first field call
        (the child has said it holds its locks, and what it has left, the field's last kernels
        and :data:`AHEAD`, is seconds of work the next process would do again)."""
        return not self.waited or (self.said_ready and bool(self.asked & set(FIELD)))

    def end(self) -> None:
        """At exit: a child whose process never had its first field call is terminated and
        reaped (its whole compile was still ahead); another finishes alone (:meth:`may_finish`:
        seconds), then exits."""
        if not self.mine():
            return
        if self.proc.poll() is None:
            if self.may_finish():
                with contextlib.suppress(OSError):
                    self.proc.stdout.close()
                return
            self.proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired, OSError):
            self.proc.wait(timeout=10)
        with contextlib.suppress(OSError):
            self.proc.stdout.close()


def _cores() -> int:
    """The cores this process may run on (its affinity where the platform says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _enabled() -> bool:
    return (fcntl is not None and os.environ.get(ENV_VAR, "") not in ("0", "child")
            and bool(sys.executable) and not numba.config.DISABLE_JIT and _cores() >= 2)


def start() -> bool:
    """Start this process's compile child where the field's kernels are neither compiled in
    this process nor cached, nor being compiled by another process's child (module doc);
    returns whether it started one. :class:`~fuzzy_gym.FuzzyPlanner` calls it before it
    builds."""
    return _start(_THIS)


def _start(child: _Child) -> bool:
    """:func:`start` for ``child``; where numba's private cache API is not the one this module
    reads (another numba version), it starts nothing and the planner compiles in-process."""
    if not _enabled() or child.mine():
        return False
    try:
        return _start_child(child)
    except Exception:  # noqa: BLE001 (numba's private cache layout changed: compile here)
        return False


def _lock_free(name: str, dispatcher) -> bool | None:
    """Whether no child holds kernel ``name``'s lock (``None``: no lock can be made there, a
    read-only cache or none)."""
    fd = _open_lock(_lock_path(name, dispatcher) or "")
    if fd is None:
        return None
    free = _try_lock(fd)
    os.close(fd)
    return free


def _to_compile(kernels: dict[str, Any]) -> tuple[list[str], list[str]] | None:
    """``(waited, ahead)``: what a child of this process would compile of :data:`KERNELS` and
    of :data:`AHEAD`; ``None`` where none may start (a lock held or none to be made)."""
    # the cheap questions first, numba's cache index last: once this process holds the field's
    # kernels or the build's (every build after the first), nothing is read from the cache
    waited = [n for n in KERNELS if not kernels[n].overloads]
    ahead = [n for n in AHEAD if not kernels[n].overloads]
    if waited and not _build_compiles():
        waited = []  # the build loads its kernels: too short to hide the field's compile behind
    if not waited and not ahead:
        return None
    sigs = signatures() if waited else _ahead_signatures()
    waited = [n for n in waited if not _is_cached(n, kernels[n], sigs[n])]
    ahead = [n for n in ahead if not _is_cached(n, kernels[n], sigs[n])]
    for name in waited:  # a lock held: another child compiles it; a lock we cannot make: no cache
        if not _lock_free(name, kernels[name]):
            return None
    ahead = [n for n in ahead if _lock_free(n, kernels[n])]
    return (waited, ahead) if waited or ahead else None


def _start_child(child: _Child) -> bool:
    kernels = _kernels()
    todo = _to_compile(kernels)
    if todo is None:
        return False
    waited, ahead = todo
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, ENV_VAR: "child",
           "PYTHONPATH": os.pathsep.join([package, *filter(None, [os.environ.get("PYTHONPATH")])])}
    try:
        proc = subprocess.Popen([sys.executable, "-c", _CHILD, *waited, *ahead],
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, env=env, close_fds=True)
    except OSError:
        return False
    child.proc, child.pid, child.ready = proc, os.getpid(), False
    child.said_ready, child.waited = False, tuple(waited)
    threading.Thread(target=proc.wait, name="fuzzy_gym-compile-ahead-reaper",
                     daemon=True).start()  # reaped when it exits: no zombie
    if waited:  # what this process will wait for compiles; AHEAD alone keeps no one waiting
        from fuzzy_gym.kernels import NOTICE

        NOTICE.tell(_cache_of(kernels[waited[0]]).cache_path)
    return True


def _wait_for(name: str, dispatcher, child: _Child) -> None:
    """Return once no child holds ``name``'s lock (at most :data:`WAIT_LIMIT_S`)."""
    if os.environ.get(ENV_VAR) == "child" or fcntl is None:
        return
    child.asked.add(name)
    child.wait_ready()
    path = _lock_path(name, dispatcher)
    if path is None or not os.path.exists(path):
        return
    fd = _open_lock(path)
    if fd is None:
        return
    try:
        deadline = time.monotonic() + WAIT_LIMIT_S
        while not _try_lock(fd) and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        os.close(fd)  # the lock, where taken, goes with it


def install(child: _Child | None = None) -> None:
    """Make each of :data:`KERNELS` wait for ``child`` (and any other process's child) before
    numba looks it up in the cache: numba asks the cache only when it has no compiled version
    in this process, so a call costs nothing more."""
    child = _THIS if child is None else child
    for name, dispatcher in _kernels().items():
        if name in AHEAD:  # asked for only once cached (ready): nothing to wait for
            continue
        cache = _cache_of(dispatcher)
        load = getattr(cache, "load_overload", None)
        if not callable(load) or getattr(load, "_fuzzy_gym_waits", False):
            continue

        def waiting_load(*args, _load=load, _name=name, _d=dispatcher, **kwargs):
            with contextlib.suppress(Exception):  # a wait that fails: numba goes on alone
                _wait_for(_name, _d, child)
            return _load(*args, **kwargs)

        waiting_load._fuzzy_gym_waits = True
        with contextlib.suppress(AttributeError, TypeError):
            cache.load_overload = waiting_load


def ready(name: str) -> bool:
    """Whether kernel ``name`` of :data:`AHEAD` runs without compiling in this process: it is
    compiled here, or numba's cache holds it and no child is writing it (its lock is free, or
    cannot be made: a read-only cache, which no child writes either). Where numba caches
    nothing or its cache API is not the one read here: no."""
    dispatcher = _kernels()[name]
    if getattr(dispatcher, "overloads", None):  # compiled here
        return True
    try:
        return (_cache_of(dispatcher) is not None
                and _is_cached(name, dispatcher, _ahead_signatures()[name])
                and _lock_free(name, dispatcher) is not False)
    except Exception:  # noqa: BLE001 (numba's private cache layout changed: say no)
        return False


def main(names: list[str]) -> int:
    """The child: lock each kernel of ``names`` that no other child holds, say so on stdout,
    then compile each (numba writes the cache) and free its lock; returns the exit status."""
    import warnings

    warnings.simplefilter("ignore")
    kernels, sigs = _kernels(), signatures()
    held = {}
    for name in names:
        fd = _open_lock(_lock_path(name, kernels[name]) or "") if name in kernels else None
        if fd is not None and _try_lock(fd):
            held[name] = fd
        elif fd is not None:
            os.close(fd)
    print("ready", flush=True)
    status = 0
    for name, fd in held.items():
        try:
            kernels[name].compile(sigs[name])
        except Exception:  # noqa: BLE001 (the waiting process compiles it itself)
            status = 1
        finally:
            os.close(fd)
    return status


_THIS = _Child()
"""This process's compile child (none until :func:`start` starts one)."""
atexit.register(_THIS.end)
