"""SegmentScene's shared diagonals: an edge is dropped only where another runs the other way
between the same two ends, and an end with a NaN coordinate is the same as no other end (as
the rounded ends compare as numbers)."""

from __future__ import annotations

import numpy as np

from fuzzy_gym.envs.lidar import GrowingScene
from fuzzy_gym.geometry import SegmentScene

ARENA = (0.0, 0.0, 5.0, 5.0)
BEAMS = np.linspace(0.0, 1.0, 3)
# two triangles whose edges (1, 0)-(nan, 1) and (nan, 1)-(1, 0) look like one diagonal
A = np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0]])
B = np.array([[np.nan, 1.0], [1.0, 0.0], [2.0, 1.0]])


def test_an_edge_with_a_nan_end_pairs_with_no_other():
    scene = SegmentScene([A, B], ARENA, BEAMS, 5.0, [0, 1])
    # every one of the six part edges, then the four walls: NaN equals nothing
    assert scene.owner.tolist() == [0, 0, 0, 1, 1, 1, -1, -1, -1, -1]
    assert len(scene.segments) == 10


def test_a_growing_scene_equals_the_scene_of_all_its_parts_with_a_nan_end():
    full = SegmentScene([A, B], ARENA, BEAMS, 5.0, [0, 1])
    grown = GrowingScene([A], ARENA, BEAMS, 5.0, [0])
    grown.add([B], 1)
    np.testing.assert_array_equal(grown.owner, full.owner)
    np.testing.assert_array_equal(grown.segments, full.segments)
