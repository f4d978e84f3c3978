"""bench cold: the next fresh process starts only once no compile child writes the cache."""

import os
import subprocess
import sys

import pytest

from agents.bench import cold

pytestmark = pytest.mark.skipif(cold.fcntl is None, reason="no fcntl.flock")

HOLD = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
print("held", flush=True)
time.sleep(float(sys.argv[2]))
"""


def test_the_wait_lasts_while_a_child_holds_a_kernels_lock(tmp_path):
    sub = tmp_path / "fuzzy_0123"
    sub.mkdir()
    lock = sub / "fuzzy_gym-delaunay.lock"
    assert cold._wait_for_children(str(tmp_path)) < 0.5  # nothing held: no wait
    child = subprocess.Popen([sys.executable, "-c", HOLD, str(lock), "1.5"],
                             stdout=subprocess.PIPE)
    try:
        assert child.stdout.readline() == b"held\n"
        waited = cold._wait_for_children(str(tmp_path))
        assert 0.5 < waited < 30 and child.wait(timeout=30) == 0
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
    assert os.path.exists(lock)


def test_the_wait_gives_up_at_its_limit(tmp_path):
    lock = tmp_path / "fuzzy_gym-nearest_at.lock"
    child = subprocess.Popen([sys.executable, "-c", HOLD, str(lock), "60"],
                             stdout=subprocess.PIPE)
    try:
        assert child.stdout.readline() == b"held\n"
        assert 0.3 <= cold._wait_for_children(str(tmp_path), limit_s=0.3) < 10
        assert child.poll() is None  # still holding it: the wait did not end it
    finally:
        child.kill()
        child.wait()
        child.stdout.close()
