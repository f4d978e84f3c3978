"""Fixtures shared by the agents' tests: the small map of :mod:`tiny_setup` as a file."""

import pytest
import yaml
from tiny_setup import SMALL_300


@pytest.fixture
def small_file(tmp_path):
    """``small.yaml``: one box between start and goal, 300 steps."""
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(SMALL_300))
    return path
