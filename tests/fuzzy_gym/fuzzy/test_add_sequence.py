"""Sequences of added obstacles: what ``add_obstacle`` takes over from the map before (the
simplified lines and the piece clearances of unchanged branch paths, the size bounds summed for
the new obstacle only) gives the planner that measures everything again, bit for bit."""

import dataclasses
import pickle

import numpy as np
import pytest

import fuzzy_gym
from fuzzy_gym import FuzzyPlanner, ScenarioError
from fuzzy_gym.fuzzy import branch_index, limits
from fuzzy_gym.fuzzy.limits import grid_pairs_bound
from fuzzy_gym.fuzzy.reach import piece_clearance

CRISP = ("pieces", "piece_left", "piece_right", "piece_branch", "left", "right", "cost_to_go",
         "piece_cost_to_go")
INDEX = ("a", "b", "branch", "cost_a", "cost_b", "keys", "starts", "counts", "segs")


def _adds(s) -> list:
    """Obstacles of every kind for ``generate_scenario(5, n_obstacles=15)``: a square, a U and
    an L (concave), a 12-gon (more edges than any convex part before: the surfaces' padding
    grows), one of the map's own obstacles again, one inside it, a 2 cm square and a bar
    on the bottom wall."""
    t = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    own = np.asarray(s.obstacles[3], float)
    c = own.mean(axis=0)
    return [
        [[16.0, 3.0], [16.6, 3.0], [16.6, 3.6], [16.0, 3.6]],
        [[3.0, 15.0], [5.0, 15.0], [5.0, 17.0], [4.6, 17.0], [4.6, 15.4], [3.4, 15.4],
         [3.4, 17.0], [3.0, 17.0]],
        [[10.0, 17.0], [12.0, 17.0], [12.0, 17.4], [10.4, 17.4], [10.4, 19.0], [10.0, 19.0]],
        np.c_[8.0 + 0.5 * np.cos(t), 3.0 + 0.5 * np.sin(t)].tolist(),
        own.tolist(),
        (c + 0.5 * (own - c)).tolist(),
        [[14.0, 9.0], [14.02, 9.0], [14.02, 9.02], [14.0, 9.02]],
        [[6.0, 0.0], [7.0, 0.0], [7.0, 0.5], [6.0, 0.5]],
    ]


def _same_planner(got: FuzzyPlanner, want: FuzzyPlanner, pts: np.ndarray) -> None:
    for name in CRISP:
        a, b = getattr(got.crisp, name), getattr(want.crisp, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert got._clearance.tobytes() == want._clearance.tobytes()
    for name in INDEX:
        a, b = getattr(got._branches, name), getattr(want._branches, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert got.velocity(pts).tobytes() == want.velocity(pts).tobytes()


@pytest.fixture(scope="module")
def scenario():
    return fuzzy_gym.generate_scenario(5, n_obstacles=15)


def test_a_sequence_of_adds_is_the_one_measured_anew(scenario):
    """Each add reuses most branch paths' lines and clearances (``path_match``); a pickled
    planner keeps none of that (the next add measures everything): after every add the two
    have the same graph, clearances, branch index and field, and the size bounds summed add
    by add are the ones of the whole map."""
    s = scenario
    pts = np.random.default_rng(0).uniform(0.0, 20.0, (2000, 2))
    one = FuzzyPlanner.from_scenario(s)
    anew = pickle.loads(pickle.dumps(one))
    reused, same_reach = [], 0
    for verts in _adds(s):
        before, reach = one._branches, one._grid_pairs[0]
        one.add_obstacle(verts)
        anew = pickle.loads(pickle.dumps(anew))  # no lines kept: all simplified and measured
        assert getattr(anew._branches, "_lines", None) is None
        anew.add_obstacle(verts)
        _same_planner(one, anew, pts)
        _, same, pieces = branch_index.path_match(one.crisp, None, before,
                                                  0.05 * one.spacing)
        reused.append((np.mean(same >= 0), np.mean(pieces >= 0)))
        assert one._clearance.tobytes() == piece_clearance(one.surfaces, one.crisp).tobytes()
        same_reach += one._grid_pairs[0] == reach
        assert one._grid_pairs[1] == grid_pairs_bound(one.surfaces.seg_a, one.surfaces.seg_b,
                                                      one.arena, one._grid_pairs[0])
        assert one._samples_share[0] == len(one.obstacles) == len(s.obstacles) + len(reused)
        assert one._samples_share[1] == pytest.approx(
            limits._samples_share(one.obstacles, one.spacing), rel=1e-12)
    # most paths came back unchanged, every time: the reuse was exercised
    assert min(r[0] for r in reused) > 0.5 and min(r[1] for r in reused) > 0.5
    assert same_reach >= 2  # the grid pairs' bound summed for the new obstacle only


def test_a_refused_add_leaves_what_the_next_add_reuses(scenario):
    """An add refused (a box around the robot: it closes every way to the goal) leaves the
    planner as it was: the next add gives what it gives on a planner that never saw the refusal."""
    s = scenario
    pts = np.random.default_rng(1).uniform(0.0, 20.0, (1000, 2))
    tried, plain = FuzzyPlanner.from_scenario(s), FuzzyPlanner.from_scenario(s)
    x, y = (float(v) for v in s.start[:2])
    box = [[max(x - 1.0, 0.0), max(y - 1.0, 0.0)], [x + 1.0, max(y - 1.0, 0.0)],
           [x + 1.0, y + 1.0], [max(x - 1.0, 0.0), y + 1.0]]
    with pytest.raises(ScenarioError, match=r"^obstacle: "):
        tried.add_obstacle(box, robot=s.start[:2])  # the robot inside it
    for verts in _adds(s)[:3]:
        tried.add_obstacle(verts)
        plain.add_obstacle(verts)
        _same_planner(tried, plain, pts)


def test_rounded_ends_follow_the_pieces_array(scenario):
    """``CrispGraph.rounded_ends`` is made once per ``pieces`` array: a graph given other
    pieces (``dataclasses.replace``) rounds those, a pickled graph keeps its own."""
    crisp = FuzzyPlanner.from_scenario(scenario).crisp
    P = np.ascontiguousarray(crisp.pieces, float)
    want = np.round(np.concatenate([P[:, :2], P[:, 2:]]), 7)
    assert crisp.rounded_ends()[0].tobytes() == want.tobytes()
    moved = dataclasses.replace(crisp, pieces=crisp.pieces + 0.25)
    got = moved.rounded_ends()[0]
    assert got.tobytes() == np.round(np.concatenate([P[:, :2], P[:, 2:]]) + 0.25, 7).tobytes()
    assert not np.array_equal(got, want)
    back = pickle.loads(pickle.dumps(crisp))
    assert back.rounded_ends()[0].tobytes() == want.tobytes()
    assert back.rounded_ends()[1].tobytes() == crisp.rounded_ends()[1].tobytes()
