"""fuzzy_gym.compile_ahead: the field's kernels compiled in a child process beside the build.

The fresh processes here start from a copy of this process's numba cache less the one field
kernel under test (``nearest_at``, the smallest of the three) and one small kernel of the build
(so that the build compiles, as in an empty cache): seconds, not the minute of an empty
cache."""

import os
import shutil
import subprocess
import sys
import textwrap
import threading
import time

import numba
import numpy as np
import pytest

from fuzzy_gym import FuzzyPlanner, compile_ahead
from fuzzy_gym.fuzzy import point
from fuzzy_gym.fuzzy.delaunay import delaunay_triangles
from fuzzy_gym.fuzzy.field import field_batch

pytestmark = pytest.mark.skipif(compile_ahead.fcntl is None, reason="no fcntl.flock")


@pytest.fixture(scope="module")
def planner():
    delaunay_triangles(np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]))  # compiled here
    p = FuzzyPlanner.from_scenario("default")
    p.velocity([3.0, 3.0])
    p.velocity(np.array([3.0, 3.0]))
    p.nearest_surfaces(np.array([3.0, 3.0]))
    return p


def test_the_signatures_are_those_the_planner_calls_with(planner):
    """The child compiles the versions this process calls: types from numba's types alone
    equal those of a built planner's tables."""
    sigs = compile_ahead.signatures()
    assert numba.typeof(planner._tables) == compile_ahead.field_tables_type()
    for name in ("field_batch", "field_at", "nearest_at", "pruned_and_sight"):  # from Python
        assert compile_ahead._kernels()[name].signatures == [sigs[name]], name
    for name, dispatcher in compile_ahead._kernels().items():  # and by compiled callers: the
        index = dispatcher._cache._cache_file._load_index()  # cache holds one version, ours
        assert compile_ahead._is_cached(name, dispatcher, sigs[name]) and len(index) == 1, name


def test_a_held_lock_makes_the_first_load_wait(tmp_path, monkeypatch):
    """A process about to load a kernel waits while a child holds its lock, then goes on."""
    lock = tmp_path / "fuzzy_gym-nearest_at.lock"
    monkeypatch.setattr(compile_ahead, "_lock_path", lambda name, dispatcher: str(lock))
    fd = compile_ahead._open_lock(str(lock))
    assert compile_ahead._try_lock(fd)  # the "child" holds it (another open file: flock)
    waiter = threading.Thread(target=compile_ahead._wait_for,
                              args=("nearest_at", point.nearest_at, compile_ahead._Child()))
    waiter.start()
    time.sleep(0.3)
    assert waiter.is_alive()  # it cannot have returned: the lock is held
    os.close(fd)
    waiter.join(timeout=30)
    assert not waiter.is_alive()


LEFT_OUT = ("point.nearest_at-", "surfaces._new_surface_arrays-")


def _cache_less(dest, left_out: tuple[str, ...] = LEFT_OUT) -> str:
    """A ``NUMBA_CACHE_DIR`` at ``dest`` holding what this process's cache holds for the
    planner's modules, less the files of the kernels ``left_out``."""
    from numba.core import caching  # numba's cache layout, as the module itself reads it

    from fuzzy_gym.geometry import scan_segments

    for d in (scan_segments, field_batch):  # the package's folder and the planner's
        src = d._cache.cache_path
        sub = os.path.join(str(dest), caching._CacheLocator.get_suitable_cache_subpath(
            d.py_func.__code__.co_filename))
        os.makedirs(sub, exist_ok=True)
        for f in os.listdir(src):
            if f.endswith((".nbi", ".nbc")) and not f.startswith(left_out):
                shutil.copy2(os.path.join(src, f), sub)
    return str(dest)


NEAREST = textwrap.dedent("""
    import json, sys, warnings
    import numpy as np
    warnings.simplefilter("default")
    from fuzzy_gym import FuzzyPlanner, compile_ahead
    from fuzzy_gym.fuzzy import point
    if len(sys.argv) > 1:
        sys.executable = sys.argv[1]  # a child that cannot start its compile
    planner = FuzzyPlanner.from_scenario("default")
    started = compile_ahead._THIS.proc is not None
    r, alpha = planner.nearest_surfaces(np.array([3.0, 3.0]))
    s = point.nearest_at.stats
    reaped = None
    if started:  # the child exits once done; its reaper thread waits for it: no zombie
        import os, time
        proc = compile_ahead._THIS.proc
        for _ in range(600):
            if proc.returncode is not None:
                break
            time.sleep(0.1)
        try:
            os.kill(proc.pid, 0)  # a zombie still takes a signal 0
            reaped = False
        except ProcessLookupError:
            reaped = True
    print(json.dumps({"started": started, "r": r.tolist(), "alpha": alpha.tolist(),
                      "hits": sum(s.cache_hits.values()), "misses": sum(s.cache_misses.values()),
                      "reaped": reaped}))
""")


def _nearest(cache_dir, *args) -> tuple[dict, str]:
    import json

    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir, "PYTHONWARNINGS": "default"}
    env.pop(compile_ahead.ENV_VAR, None)
    res = subprocess.run([sys.executable, "-c", NEAREST, *args], capture_output=True,
                         text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1]), res.stderr


def test_the_child_compiles_and_this_process_loads(planner, tmp_path):
    """An empty cache for the kernel: the planner starts the child, says once that it
    compiles, and its first call loads what the child cached (no compile here): the numbers
    of this process. A second process starts no child and says nothing."""
    r, alpha = planner.nearest_surfaces(np.array([3.0, 3.0]))
    cache = _cache_less(tmp_path)
    first, stderr = _nearest(cache)
    assert first["started"] and first["hits"] == 1 and first["misses"] == 0, first
    assert first["reaped"], first
    assert stderr.count("CompileWarning") == 1, stderr
    assert first["r"] == r.tolist() and first["alpha"] == alpha.tolist()
    second, stderr = _nearest(cache)
    assert not second["started"] and second["hits"] == 1 and second["misses"] == 0, second
    assert "CompileWarning" not in stderr, stderr
    assert second["r"] == r.tolist()


def test_a_child_that_fails_leaves_the_kernel_to_this_process(planner, tmp_path):
    """A child that exits at once (here: not Python at all) frees no lock it never took: the
    first call compiles the kernel here, with the same numbers."""
    r, _ = planner.nearest_surfaces(np.array([3.0, 3.0]))
    fails = shutil.which("false") or pytest.skip("no false(1)")
    out, stderr = _nearest(_cache_less(tmp_path), fails)
    assert out["started"] and out["hits"] == 0 and out["misses"] == 1, out
    assert stderr.count("CompileWarning") == 1, stderr
    assert out["r"] == r.tolist()


POOL = textwrap.dedent("""
    import json, sys
    import multiprocessing as mp
    import numpy as np

    def work(_):
        from fuzzy_gym import FuzzyPlanner
        from fuzzy_gym.fuzzy import point
        r, _ = FuzzyPlanner.from_scenario("default").nearest_surfaces(np.array([3.0, 3.0]))
        return sum(point.nearest_at.stats.cache_misses.values()), r.tolist()

    if __name__ == "__main__":
        from fuzzy_gym import FuzzyPlanner, compile_ahead
        planner = FuzzyPlanner.from_scenario("default")  # starts the child
        started = compile_ahead._THIS.proc is not None
        running = started and compile_ahead._THIS.proc.poll() is None
        with mp.get_context(sys.argv[1]).Pool(2) as pool:  # before the child is done
            workers = pool.map(work, range(2))
        print(json.dumps({"started": started, "running": running, "workers": workers,
                          "here": work(0)}))
""")


@pytest.mark.parametrize("method", ["spawn", "fork"])
def test_pool_workers_wait_for_the_child_instead_of_compiling(tmp_path, planner, method):
    """Workers of a multiprocessing pool started while the child compiles (spawned: fresh
    interpreters; forked: copies of the process that started it) compile nothing: each waits
    for the child's lock, then loads the kernel."""
    if method not in __import__("multiprocessing").get_all_start_methods():
        pytest.skip(f"no {method} here")
    import json

    r, _ = planner.nearest_surfaces(np.array([3.0, 3.0]))
    script = tmp_path / "pool.py"
    script.write_text(POOL)
    for attempt in range(3):  # a child that compiles one kernel can be done before the pool
        env = {**os.environ, "NUMBA_CACHE_DIR": _cache_less(tmp_path / f"cache{attempt}")}
        env.pop(compile_ahead.ENV_VAR, None)
        res = subprocess.run([sys.executable, str(script), method], capture_output=True,
                             text=True, timeout=600, env=env)
        assert res.returncode == 0, res.stderr[-2000:]
        out = json.loads(res.stdout.strip().splitlines()[-1])
        assert out["started"], out
        if out["running"]:  # the workers came while it compiled: the case under test
            break
    assert out["running"], f"the child was done before the pool in 3 runs: {out}"
    assert [w[0] for w in out["workers"]] == [0, 0] and out["here"][0] == 0, out
    assert all(w[1] == r.tolist() for w in out["workers"])


class _NoPathCache:
    """A numba cache object of another layout: on disk and enabled, but no ``cache_path`` and
    no ``load_overload``."""

    _cache_file = object()
    _enabled = True


class _Dispatcher:
    signatures: list = []
    _cache = _NoPathCache()


def test_another_numba_cache_layout_compiles_in_process(monkeypatch):
    """Where numba's private cache API is not the one read (no cache folder, no load hook,
    signatures that cannot be built): no lock, no wait, no hook, no child; nothing raises."""
    d = _Dispatcher()
    assert compile_ahead._lock_path("nearest_at", d) is None
    compile_ahead._wait_for("nearest_at", d, compile_ahead._Child())  # returns at once
    monkeypatch.setattr(compile_ahead, "_kernels", lambda: {"nearest_at": d})
    compile_ahead.install(compile_ahead._Child())
    assert not hasattr(d._cache, "load_overload")

    def no_signatures():
        raise AttributeError("module 'numba.types' has no attribute 'NamedUniTuple'")

    monkeypatch.setattr(compile_ahead, "signatures", no_signatures)
    monkeypatch.setattr(compile_ahead, "_enabled", lambda: True)
    child = compile_ahead._Child()
    assert compile_ahead._start(child) is False and child.proc is None


def test_a_silent_child_is_ended_after_the_ready_limit(monkeypatch):
    """A child that never says it holds its locks (stopped, stuck) does not block the field's
    first call: after READY_LIMIT_S it is killed and the caller goes on."""
    monkeypatch.setattr(compile_ahead, "READY_LIMIT_S", 0.5)
    child = compile_ahead._Child()
    child.proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"],
                                  stdout=subprocess.PIPE, stdin=subprocess.DEVNULL)
    child.pid = os.getpid()
    child.wait_ready()
    assert child.proc.wait(timeout=10) == -9  # killed, and reaped here
    child.proc.stdout.close()


AHEAD_ONLY = textwrap.dedent("""
    import json, time
    import numpy as np
    from fuzzy_gym import FuzzyPlanner, compile_ahead
    from fuzzy_gym.fuzzy import delaunay
    before = compile_ahead.ready("delaunay")
    first = FuzzyPlanner.from_scenario("default")  # GEOS's triangles; the child compiles
    child = compile_ahead._THIS
    started, waited = child.proc is not None, list(child.waited)
    for _ in range(1200):
        if not started or child.proc.returncode is not None:
            break
        time.sleep(0.1)
    after = compile_ahead.ready("delaunay")
    second = FuzzyPlanner.from_scenario("default")  # the kernel, loaded from the cache
    same = first.crisp.voronoi[0].tobytes() == second.crisp.voronoi[0].tobytes() and all(
        np.array_equal(getattr(first.crisp, f), getattr(second.crisp, f))
        for f in ("nodes", "pieces", "piece_branch", "cost_to_go"))
    print(json.dumps({"before": before, "started": started, "waited": waited, "after": after,
                      "loaded": bool(delaunay.triangulate.signatures), "same": same,
                      "code": child.proc.returncode if started else None}))
""")


def test_a_triangulation_missing_from_the_cache_is_compiled_by_a_child_alone(planner, tmp_path):
    """A cache holding everything but the compiled Delaunay triangulation: the first build uses
    GEOS's (the kernel is not ready), starts a child for the triangulation alone and says
    nothing (no process waits for it); once the child is done the next build loads the kernel
    and gives the same crisp graph."""
    import json

    env = {**os.environ, "PYTHONWARNINGS": "default",
           "NUMBA_CACHE_DIR": _cache_less(tmp_path, ("delaunay.triangulate-",))}
    env.pop(compile_ahead.ENV_VAR, None)
    res = subprocess.run([sys.executable, "-c", AHEAD_ONLY], capture_output=True, text=True,
                         timeout=600, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out == {"before": False, "started": True, "waited": [], "after": True,
                   "loaded": True, "same": True, "code": 0}, out
    assert "CompileWarning" not in res.stderr, res.stderr


def _talking_child() -> compile_ahead._Child:
    """A child that says it holds its locks, then sleeps."""
    child = compile_ahead._Child()
    child.proc = subprocess.Popen(
        [sys.executable, "-c", "import time; print('ready', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, stdin=subprocess.DEVNULL)
    child.pid = os.getpid()
    assert child.proc.stdout.readline() == b"ready\n"
    child.said_ready = True
    return child


def test_at_exit_a_child_is_ended_unless_the_field_was_asked_for():
    """At exit a child compiling the field's kernels for a process that never asked for one
    (it only built a planner: the whole compile is still ahead) is terminated; one whose
    process has asked for a field kernel (seconds of work left), or one compiling only the
    triangulation, is left to finish."""
    busy = _talking_child()
    busy.waited = compile_ahead.KERNELS
    busy.asked = {"surface_distance_at", "new_scratch"}  # the build's own loads
    busy.end()
    assert busy.proc.returncode == -15  # terminated, and reaped
    for waited, asked in ((compile_ahead.KERNELS, {"field_at"}), ((), set())):
        left = _talking_child()
        left.waited, left.asked = waited, asked
        left.end()
        try:
            assert left.proc.poll() is None  # still running: it finishes alone
        finally:
            left.proc.kill()
            left.proc.wait(timeout=10)


@pytest.mark.parametrize(("cached", "lock_free", "expected"), [
    (False, True, False),  # not in the cache: GEOS's triangulation
    (True, True, True),  # cached, no child writing it
    (True, False, False),  # a child still writes it
    (True, None, True),  # a read-only cache holding it: no lock, no child
])
def test_the_triangulation_is_ready_where_cached_and_no_child_writes_it(
        monkeypatch, cached, lock_free, expected):
    """:func:`compile_ahead.ready` of a kernel not compiled in this process: numba's cache and
    the kernel's lock decide."""
    d = _Dispatcher()
    monkeypatch.setattr(compile_ahead, "_kernels", lambda: {"delaunay": d})
    monkeypatch.setattr(compile_ahead, "_cache_of", lambda dispatcher: dispatcher._cache)
    monkeypatch.setattr(compile_ahead, "_is_cached", lambda name, dispatcher, sig: cached)
    monkeypatch.setattr(compile_ahead, "_lock_free", lambda name, dispatcher: lock_free)
    assert compile_ahead.ready("delaunay") is expected
