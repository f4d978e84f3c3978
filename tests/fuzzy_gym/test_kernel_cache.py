"""fuzzy_gym.kernels: the compile notice (once per process, only when a kernel compiles), the
fallback cache folder, a read-only install, the warm-up."""

import os
import pathlib
import shutil
import subprocess
import sys
import textwrap
import warnings

import numba
import pytest

from fuzzy_gym import kernels

# two small kernels of the package (each compiles in well under a second), then the user's own
CHILD = textwrap.dedent("""
    import numba
    from fuzzy_gym.fuzzy.fuzzy_graph import gr_at, t_norm_at

    print(gr_at(-0.25, 1.0), t_norm_at(0.5, 0.25, True))

    @numba.njit  # compiles in every process: no notice
    def users_own(x):
        return 2 * x

    print(users_own(3))
""")


def _child(cache_dir) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONWARNINGS": "default"}
    res = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                         timeout=300, env=env, cwd=str(cache_dir))
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split() == ["0.75", "0.125", "6"]  # Gr at -w/4 of w = 1; 0.5 * 0.25
    return res


def test_compile_notice_once_and_only_when_compiling(tmp_path):
    first = _child(tmp_path)  # an empty cache: both kernels compile, one notice
    assert first.stderr.count("CompileWarning") == 1, first.stderr
    assert "compiling the numba kernels" in first.stderr
    assert str(tmp_path) in first.stderr  # where they are cached
    second = _child(tmp_path)  # both load from the cache; the user's kernel compiles unnoticed
    assert "CompileWarning" not in second.stderr, second.stderr


def test_fallback_cache_dir_only_where_numba_has_none(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")  # restored after the test, whatever it set
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    monkeypatch.setattr(kernels, "fallback_cache_dir", lambda: str(tmp_path / "cache"))
    # the package's folders writable: numba caches there, nothing changes
    monkeypatch.setattr(kernels, "_writable", lambda folder: True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kernels._ensure_cache_dir()
    assert numba.config.CACHE_DIR == "" and "NUMBA_CACHE_DIR" not in os.environ
    # only numba's user-wide folder writable: numba falls back to it by itself
    user_wide = kernels._user_wide_dir()
    monkeypatch.setattr(kernels, "_writable", lambda folder: folder == user_wide)
    kernels._ensure_cache_dir()
    assert numba.config.CACHE_DIR == ""
    # neither: the fallback, said once
    monkeypatch.setattr(kernels, "_writable", lambda folder: False)
    with pytest.warns(kernels.CompileWarning, match="NUMBA_CACHE_DIR"):
        kernels._ensure_cache_dir()
    assert numba.config.CACHE_DIR == str(tmp_path / "cache")
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "cache")


def test_a_set_cache_dir_is_left_alone(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernels, "_writable", lambda folder: False)
    kernels._ensure_cache_dir()
    assert numba.config.CACHE_DIR == str(tmp_path)


def test_warm_up_runs_the_field_and_the_lidar():
    from fuzzy_gym.fuzzy.field import field_batch
    from fuzzy_gym.geometry import scan_segments

    assert kernels.warm_up() >= 0.0
    assert field_batch.signatures and scan_segments.signatures
    assert len(field_batch.signatures) == 1  # one and two points: one compiled version


def _read_only_copy(root):
    """The package copied under ``root`` as a read-only install: no ``__pycache__`` folder
    can be made beside its sources (a file holds each name, which stops the superuser too) and
    its files and folders lose their write bits."""
    src = os.path.dirname(os.path.abspath(kernels.__file__))
    dst = root / "site" / "fuzzy_gym"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]", "*.pyc"))
    for folder, _, files in os.walk(dst):
        if any(f.endswith(".py") for f in files):
            (pathlib.Path(folder) / "__pycache__").write_text("")
    for folder, _, files in os.walk(dst, topdown=False):
        for f in files:
            os.chmod(os.path.join(folder, f), 0o444)
        os.chmod(folder, 0o555)
    return dst.parent


@pytest.mark.parametrize("user_cache", [True, False], ids=["user-cache", "no-user-cache"])
def test_a_read_only_install_caches_elsewhere_and_loads_it(tmp_path, user_cache):
    """A read-only site-packages: numba's user-wide folder takes the cache where it is
    writable, else the package's fallback folder in the temporary folder (said once); either
    way the second process loads what the first compiled."""
    site = _read_only_copy(tmp_path)
    blocked = tmp_path / "blocked"  # a file: no folder can be made under it
    blocked.write_text("")
    user = tmp_path / "xdg" if user_cache else blocked
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(site), PYTHONWARNINGS="default", PYTHONDONTWRITEBYTECODE="1",
               XDG_CACHE_HOME=str(user), HOME=str(blocked), TMPDIR=str(temp))
    runs = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                             timeout=300, env=env, cwd=str(tmp_path))
        assert res.returncode == 0, res.stderr[-2000:]
        assert res.stdout.split() == ["0.75", "0.125", "6"]
        runs.append(res.stderr)
    cached = list((user if user_cache else temp).rglob("*.nbi"))
    assert cached and not list(site.rglob("*.nbi"))
    assert all(("fuzzy_gym-numba-" in str(p)) != user_cache for p in cached)
    for stderr in runs:
        assert stderr.count("neither the package's folder") == (0 if user_cache else 1), stderr
    assert runs[0].count("compiling the numba kernels") == 1, runs[0]
    assert "compiling the numba kernels" not in runs[1], runs[1]  # loaded from the cache


ONE_VERSION = textwrap.dedent("""
    import gc, warnings
    warnings.simplefilter("ignore")
    from numba.core.registry import CPUDispatcher
    from fuzzy_gym import kernels

    kernels.warm_up()
    for d in gc.get_objects():
        if isinstance(d, CPUDispatcher) and len(d.signatures) > 1:
            print(d.py_func.__module__, d.py_func.__name__, len(d.signatures))
""")


def test_the_warm_up_compiles_each_kernel_once():
    """Every kernel the warm-up runs has one compiled version: a call site passing a float32,
    an int literal or a read-only array where the others pass a float, an int64 or a writable
    array would compile the kernel, and all it calls, once more."""
    res = subprocess.run([sys.executable, "-c", ONE_VERSION], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout == "", res.stdout
