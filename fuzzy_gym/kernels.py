"""The package's compiled kernels: where numba caches them, the notice when they compile, and a
warm-up that compiles them before anything is timed.

Every hot loop is a numba ``@njit(cache=True)`` function (the field of
:mod:`fuzzy_gym.fuzzy.field`, the planner's tables, the lidar of :mod:`fuzzy_gym.geometry`).
``import fuzzy_gym`` compiles nothing. The first process on a machine compiles each kernel at
its first call and writes numba's on-disk cache; later processes load the cache instead
(docs/performance.md gives the seconds of both).

Where the cache goes: numba's own rules. ``NUMBA_CACHE_DIR`` when it is set; else the
``__pycache__`` folders beside the sources when they are writable (a checkout, an editable
install, a user's site-packages); else numba's user-wide folder (``~/.cache/numba`` on Linux,
under the full path of the sources). Where none of them is writable (a read-only
site-packages and no writable home, as in some containers) numba would refuse to define a
cached function at all; then, and only then, ``import fuzzy_gym`` sets numba's cache folder
to :func:`fallback_cache_dir` and says so once (:class:`CompileWarning`). Set
``NUMBA_CACHE_DIR`` to choose the folder yourself.

The notice: the first time in a process that one of the package's kernels compiles (numba
found no cached copy), a :class:`CompileWarning` says so, once, so a long first call is not
mistaken for a hang; a process that loads every kernel from the cache says nothing. Silence it
like any warning (``warnings.filterwarnings("ignore", category=CompileWarning)``).

:func:`warm_up` runs each of :data:`WARM_UP` once: the timed loops of ``fuzzy-gym demo``,
``evaluate`` and the benchmarks call it first, so their per-step figures leave compilation
out. A module that adds kernels adds a function that calls them to :data:`WARM_UP` (returning
at once where this process has called them: ``dispatcher.signatures`` is not empty).
"""

from __future__ import annotations

import getpass
import os
import sys
import tempfile
import time
import warnings

import numba
from numba.core import event

__all__ = ["CompileWarning", "WARM_UP", "warm_up", "fallback_cache_dir"]

_PACKAGE = os.path.dirname(os.path.abspath(__file__))
# the folders of the modules that define cached kernels (numba caches beside each source)
_KERNEL_DIRS = (_PACKAGE, os.path.join(_PACKAGE, "fuzzy"), os.path.join(_PACKAGE, "envs"))


class CompileWarning(UserWarning):
    """The package's numba kernels compile now (once per machine), or their cache had to move."""


def fallback_cache_dir() -> str:
    """The cache folder used where numba has none: ``fuzzy_gym-numba-<user>`` in the system's
    temporary folder (kept until the system clears it)."""
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no name for the uid (a container's bare user)
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return os.path.join(tempfile.gettempdir(), f"fuzzy_gym-numba-{user}")


def _writable(folder: str) -> bool:
    """Whether numba can cache in ``folder``: it exists or can be made, and takes a file (numba's
    own test)."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _user_wide_dir() -> str:
    """numba's user-wide cache folder (``numba.misc.appdirs``, as its cache locator reads it)."""
    from numba.misc.appdirs import AppDirs

    return AppDirs(appname="numba", appauthor=False).user_cache_dir


def _ensure_cache_dir() -> None:
    """Point numba at :func:`fallback_cache_dir` where it has no writable cache folder for the
    package's sources (module doc); a set ``NUMBA_CACHE_DIR`` is left alone. Runs before any
    kernel is defined: numba picks a function's cache folder when it decorates it."""
    if numba.config.CACHE_DIR or os.environ.get("NUMBA_CACHE_DIR"):
        return
    if all(_writable(os.path.join(d, "__pycache__")) for d in _KERNEL_DIRS):
        return
    if _writable(_user_wide_dir()):
        return  # numba falls back to it by itself
    folder = fallback_cache_dir()
    os.environ["NUMBA_CACHE_DIR"] = folder  # numba rereads its config from the environment
    numba.config.CACHE_DIR = folder
    warnings.warn(f"fuzzy_gym: neither the package's folder nor numba's user cache folder is "
                  f"writable; numba caches the compiled kernels in {folder} (set "
                  f"NUMBA_CACHE_DIR to choose another)", CompileWarning, stacklevel=_caller_level())


def _caller_level() -> int:
    """The ``stacklevel`` that makes a warning name the innermost caller outside numba, this
    package and ``contextlib`` (the user's line that led to it), for the function that calls
    ``warnings.warn``. Frames of the import machinery are not counted, as ``warnings`` skips
    them."""
    level, frame = 1, sys._getframe(2)
    while frame is not None:
        name = frame.f_code.co_filename
        if not ("importlib" in name and "_bootstrap" in name):  # warnings' internal frames
            level += 1
            if frame.f_globals.get("__name__", "").partition(".")[0] not in (
                    "numba", "fuzzy_gym", "contextlib"):
                return level
        frame = frame.f_back
    return level


def _is_kernel(dispatcher) -> bool:
    module = getattr(getattr(dispatcher, "py_func", None), "__module__", None) or ""
    return module.split(".")[0] == "fuzzy_gym"


class _CompileNotice(event.Listener):
    """Warns at the first compilation of one of the package's kernels in this process (numba
    sends ``numba:compile`` only when it compiles, not when it loads a cached copy)."""

    def __init__(self) -> None:
        self.told = False

    def on_start(self, ev) -> None:
        dispatcher = ev.data["dispatcher"]
        if not _is_kernel(dispatcher):
            return
        self.tell(getattr(getattr(dispatcher, "_cache", None), "cache_path", None))

    def tell(self, cache: str | None) -> None:
        """The notice, where this process has not given it (``cache``: where numba caches)."""
        if self.told:
            return
        self.told = True
        where = f"; they are cached in {cache}" if cache else ""
        warnings.warn("fuzzy_gym: compiling the numba kernels for this machine (once; the first "
                      f"calls take seconds{where})", CompileWarning, stacklevel=_caller_level())

    def on_end(self, ev) -> None:
        pass


def _planner_kernels() -> None:
    """A planner's construction, its field at one point and at several, and its nearest
    surfaces (nothing where this process has called the field kernel)."""
    import numpy as np

    from fuzzy_gym.fuzzy.field import field_batch
    from fuzzy_gym.fuzzy.planner import FuzzyPlanner

    if field_batch.signatures:
        return
    planner = FuzzyPlanner.from_scenario("default")
    planner.velocity([3.0, 3.0])
    planner.velocity(np.array([[3.0, 3.0], [4.0, 3.0]]))
    planner.nearest_surfaces([3.0, 3.0])
    planner.velocity(np.array([3.0, 3.0]))  # the one-point path
    planner.nearest_surfaces(np.array([3.0, 3.0]))


def _follower_kernels() -> None:
    """A step of the planner's follower: the one-point command, the braking envelope and the
    residual's safety rules of both versions (nothing where this process has run them)."""

    from fuzzy_gym.envs.nav_env import FuzzyNavEnv
    from fuzzy_gym.follower import (
        PlannerFollower,
        follow_command,
        follow_residual,
        follow_shielded,
        residual_step,
    )
    from fuzzy_gym.safety_kernels import residual_command, residual_command_v1
    from fuzzy_gym.shield_kernels import envelope_command

    if all(k.signatures for k in (follow_command, envelope_command, residual_command,
                                  residual_command_v1, follow_shielded, residual_step,
                                  follow_residual)):
        return
    env = FuzzyNavEnv(scenario="default")
    try:
        env.reset(seed=0)
        follower = PlannerFollower(env)
        action = follower.shielded_act()
        planner_action = follower.observe(nearest=True)
        for version in (1, 2):
            follower.residual_safe(planner_action, action, version)
        follower._residual_v2(planner_action, float(action[0]), float(action[1]), 1.0)
        follower._residual_at(float(action[0]), float(action[1]), 1.0)
    finally:
        env.close()


def _env_kernels() -> None:
    """An env's reset and step and a generated map with events (nothing where this process has
    run the lidar)."""
    import numpy as np

    from fuzzy_gym.envs.nav_env import FuzzyNavEnv
    from fuzzy_gym.generate import generate_scenario
    from fuzzy_gym.geometry import scan_segments

    if scan_segments.signatures:
        return

    env = FuzzyNavEnv(scenario="default")
    try:
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
    finally:
        env.close()
    generate_scenario(0, n_events=1)  # the generator's route search (events)


def _vector_env_kernels() -> None:
    """The native vector env's step (nothing where this process has run it)."""
    import numpy as np

    from fuzzy_gym.envs.vector_env import FuzzyNavVectorEnv
    from fuzzy_gym.envs.vector_kernels import vector_step

    if vector_step.signatures:
        return
    venv = FuzzyNavVectorEnv(1)
    try:
        venv.reset(seed=0)
        venv.step(np.zeros((1, 2), dtype=np.float32))
    finally:
        venv.close()


def _batched_kernels() -> None:
    """The batched follower's steps (:mod:`fuzzy_gym.batched_follower`: the residual with its
    safety rules and without, the braking envelope), on one env (nothing where this process
    has run them)."""
    import numpy as np

    from fuzzy_gym.batched_follower import (
        BatchedFollower,
        mix_batch,
        residual_batch,
        shielded_batch,
    )
    from fuzzy_gym.envs.nav_env import FuzzyNavEnv

    if all(k.signatures for k in (residual_batch, shielded_batch, mix_batch)):
        return
    env = FuzzyNavEnv(scenario="default")
    try:
        env.reset(seed=0)
        batch = BatchedFollower([env])
        batch.residual(np.zeros((1, 2)), 1.0, commit=False)
        batch.residual(np.zeros((1, 2)), 1.0, safety=False)
        batch.shielded()
    finally:
        env.close()


def _triangulation_kernel() -> None:
    """The crisp graph's compiled Delaunay triangulation, which a build uses once it runs
    without compiling (:func:`fuzzy_gym.compile_ahead.ready`): loaded, or compiled here where
    no compile-ahead child has cached it by now (last: a child started by the first build has
    then mostly done it)."""
    import numpy as np

    from fuzzy_gym.fuzzy.delaunay import delaunay_triangles, triangulate

    if getattr(triangulate, "signatures", True):  # compiled here, or numba compiles nothing
        return
    delaunay_triangles(np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]))


WARM_UP = (_planner_kernels, _env_kernels, _vector_env_kernels, _follower_kernels,
           _batched_kernels, _triangulation_kernel)
"""What :func:`warm_up` runs, in order: each calls a part of the package's kernels once."""


def warm_up() -> float:
    """Compile the package's kernels, or load them from numba's cache, by calling each of
    :data:`WARM_UP` once; returns the seconds it took (about a second when the cache has
    them; nothing is run again where this process has called them)."""
    t0 = time.perf_counter()
    for step in WARM_UP:
        step()
    return time.perf_counter() - t0


_ensure_cache_dir()
NOTICE = _CompileNotice()
"""This process's compile notice (:mod:`fuzzy_gym.compile_ahead` gives it where a child process
compiles for this one)."""
event.register("numba:compile", NOTICE)
