"""The planner as a whole: coverage, safety, obstacles added at run time, the crisp graph."""

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzzy_gym
from fuzzy_gym import FuzzyPlanner, ScenarioError


def _free_grid(scenario, step):
    x0, y0, x1, y1 = scenario.arena
    xs, ys = np.arange(x0 + step / 2, x1, step), np.arange(y0 + step / 2, y1, step)
    X, Y = np.meshgrid(xs, ys)
    pts = np.c_[X.ravel(), Y.ravel()]
    free = scenario.free_space()
    return pts[shapely.contains_xy(free, pts[:, 0], pts[:, 1])]


@pytest.fixture(scope="module")
def planners():
    return {name: FuzzyPlanner.from_scenario(name) for name in fuzzy_gym.bundled_scenarios()}


@pytest.mark.parametrize("name", fuzzy_gym.bundled_scenarios())
def test_no_free_point_has_zero_total_weight(planners, name):
    """The denominator of eq. 17 is positive on a 0.25 m grid of the free space."""
    s = fuzzy_gym.load_scenario(name)
    pts = _free_grid(s, 0.25)
    den = planners[name].total_weight(pts)
    assert np.all(den > 0), pts[den <= 0][:5]
    v = planners[name].velocity(pts)
    assert np.all(np.isfinite(v))
    far = np.linalg.norm(pts - s.goal_xy, axis=1) > 1.0
    assert np.all(np.linalg.norm(v[far], axis=1) > 1e-3)  # no stall point on the grid


def test_velocity_shapes(planners):
    p = planners["default"]
    assert p.velocity([2.0, 2.0]).shape == (2,)
    assert p.velocity(np.zeros((0, 2))).shape == (0, 2)
    assert p.velocity([]).shape == (0, 2)  # no points
    assert p.velocity(np.array([[2.0, 2.0], [3.0, 3.0]])).shape == (2, 2)
    np.testing.assert_allclose(p.velocity(np.array([[2.0, 2.0]]))[0], p.velocity([2.0, 2.0]))


@pytest.mark.parametrize(("p", "words"), [
    (np.zeros((2, 3)), "shape (2, 3)"),  # not read as three points
    (np.zeros((2, 2, 2)), "shape (2, 2, 2)"),
    (np.array([3.0, 10.0, 5.0, 5.0]), "shape (4,)"),
    (np.zeros((0, 3)), "shape (0, 3)"),  # no points, but not of (x, y)
    (np.zeros((3, 0)), "shape (3, 0)"),
    ([[]], "shape (1, 0)"),
    ([[1.0, 2.0], [3.0]], "of numbers"),  # ragged
    (["a", "b"], "of numbers"),
    ([np.nan, 3.0], "not finite"),
    ([[3.0, 3.0], [np.inf, 3.0]], "not finite"),
    ([25.0, 10.0], "outside the arena"),
])
def test_velocity_refuses_bad_points(planners, p, words):
    planner = planners["default"]
    with pytest.raises(ValueError, match=r"^p: ") as info:
        planner.velocity(p)
    assert words in str(info.value)
    x0, y0, x1, y1 = planner.arena
    assert planner.velocity([[x0, y0], [x1, y1]]).shape == (2, 2)  # the arena is closed


def test_bad_point_messages_shorten_the_numbers(planners):
    planner = planners["default"]
    with pytest.raises(ValueError, match=r"^p: point \(0\.333333, 1e\+300\) is outside the arena "
                                         r"\[0, 0, 20, 20\]$"):
        planner.velocity([1.0 / 3.0, 1e300])
    with pytest.raises(ValueError, match=r"^p: point \(nan, 0\.333333\) is not finite$"):
        planner.velocity([[2.0, 2.0], [np.nan, 1.0 / 3.0]])
    with pytest.raises(ValueError, match=r"^arena: .*, got \[0\.1, 0\.1, .*\.\.\.\]$") as info:
        FuzzyPlanner([], [0.1] * 100, (10, 10), 0.2)
    assert len(str(info.value)) < 150
    # a number too large for numpy's isfinite, or no number, is refused naming its field
    with pytest.raises(ValueError,
                       match=r"^robot_radius: .*, got -1000000\.\.\.0000 \(101 digits\)$"):
        FuzzyPlanner([], (0, 0, 20, 20), (10, 10), -10**100)
    with pytest.raises(ValueError, match=r"^robot_radius: .*, got 'wide'$"):
        FuzzyPlanner([], (0, 0, 20, 20), (10, 10), "wide")


def test_crisp_graph_is_directed_towards_the_goal(planners):
    p = planners["u_trap"]
    g = p.crisp
    assert g.graph.has_node("goal") and len(g.pieces) > 100
    # every ridge node reaches the goal, and pieces run downhill in cost-to-go
    nodes = [n for n in g.graph.nodes if n != "goal"]
    assert np.all(np.isfinite(g.cost_to_go[nodes]))
    # node i lies at nodes[i] (the ridge ends, rounded to 1e-7 m); the goal's neighbours are the
    # nodes nearest to it, at their straight-line cost
    node_of = {tuple(xy): i for i, xy in enumerate(g.nodes.tolist())}
    for n in g.graph.neighbors("goal"):
        d = np.linalg.norm(g.nodes[n] - p.goal)
        assert g.graph.edges["goal", n]["cost"] == pytest.approx(d) and g.cost_to_go[n] <= d + 1e-9
    ends = [node_of.get(tuple(np.round(e, 7))) for e in g.pieces[:, 2:].tolist()]
    starts = [node_of.get(tuple(np.round(s, 7))) for s in g.pieces[:, :2].tolist()]
    down = [g.cost_to_go[e] <= g.cost_to_go[s]
            for s, e in zip(starts, ends, strict=True) if s is not None and e is not None]
    assert len(down) > 50 and all(down)
    # the cost at each piece's end is its end node's
    has_end = np.array([e is not None for e in ends])
    np.testing.assert_array_equal(g.piece_cost_to_go[has_end, 1],
                                  g.cost_to_go[[e for e in ends if e is not None]])
    # the ridge inside the U's pocket exists (a real passage between two parts of one obstacle)
    pocket = (g.pieces[:, 0] > 7) & (g.pieces[:, 0] < 11) & (np.abs(g.pieces[:, 1] - 10) < 0.5)
    assert pocket.any()
    # the pocket's ridge flows out of the pocket (west), towards the opening
    assert np.all(g.pieces[pocket, 2] <= g.pieces[pocket, 0] + 1e-9)


def test_no_ridge_along_decomposition_seams():
    """An L obstacle split in two convex parts: no crisp edge runs out of its outer corner side."""
    L = [(5, 5), (11, 5), (11, 7), (7, 7), (7, 11), (5, 11)]
    p = FuzzyPlanner(
        [L], (0, 0, 16, 16), (14.0, 14.0), 0.2
    )
    pcs = p.crisp.pieces
    mid = 0.5 * (pcs[:, :2] + pcs[:, 2:])
    # the outer sides x = 5 (west) and y = 5 (south) face open space up to the walls at 0:
    # the only ridges there are with the walls, about 2.5 m out; nothing within 1.5 m of the sides
    west = (mid[:, 0] > 3.5) & (mid[:, 0] < 5) & (mid[:, 1] > 5.5) & (mid[:, 1] < 10.5)
    south = (mid[:, 1] > 3.5) & (mid[:, 1] < 5) & (mid[:, 0] > 5.5) & (mid[:, 0] < 10.5)
    assert not west.any() and not south.any()
    # but the real ridge from the inner (reflex) corner (7, 7) along the bisector is there
    inner = ((mid[:, 0] > 7.5) & (mid[:, 1] > 7.5) & (np.abs(mid[:, 0] - mid[:, 1]) < 0.2)
             & (mid[:, 0] < 10))
    assert inner.any()


def test_points_on_an_obstacle_boundary_are_pushed_outward(planners):
    p = planners["u_trap"]
    # just outside the inflated back wall of the U (x = 12 + 0.2 radius), facing east
    v = p.velocity(np.array([[12.21, 8.0], [12.21, 12.0], [11.19, 10.0]]))
    assert v[0, 0] > 0 and v[1, 0] > 0  # outside: pushed east, away from the wall
    assert v[2, 0] < 0  # inside the pocket, against the back wall: pushed west, out


def test_add_obstacle_updates_rules_and_graph():
    s = fuzzy_gym.load_scenario("default")
    p = FuzzyPlanner.from_scenario(s)
    n_surfaces, n_pieces = len(p.surfaces), len(p.crisp.pieces)
    wall = [(9.0, 0.0), (9.4, 0.0), (9.4, 8.5), (9.0, 8.5)]
    p.add_obstacle(wall)
    assert len(p.surfaces) == n_surfaces + 1 and len(p.obstacles) == len(s.obstacles) + 1
    assert len(p.crisp.pieces) != n_pieces
    fresh = FuzzyPlanner.from_scenario(s.with_obstacles([wall]), sigma=p.sigma,
                                       edge_width=p.edge_width, sigma_goal=p.sigma_goal)
    pts = _free_grid(s.with_obstacles([wall]), 0.5)
    np.testing.assert_allclose(p.velocity(pts), fresh.velocity(pts), atol=1e-9)
    # just west of the new wall, the field no longer points into it
    v = p.velocity([8.7, 4.0])
    assert v[0] < 0.05
    with pytest.raises(ScenarioError, match="obstacle"):
        p.add_obstacle([(0, 0), (1, 1)])


@pytest.mark.parametrize("seed", [0, 1])
def test_add_obstacle_local_voronoi_equals_a_full_build(seed):
    """add_obstacle recomputes the Voronoi diagram only near the new obstacle: the crisp graph
    (pieces, their surfaces, branches) is the one a planner built with the obstacle has."""
    s = fuzzy_gym.generate_scenario(seed, n_obstacles=20)
    corner = np.asarray(s.obstacles[0], float)[0]  # a square touching an existing obstacle
    sq = [(corner[0] - 0.6, corner[1] - 0.6), (corner[0], corner[1] - 0.6), tuple(corner),
          (corner[0] - 0.6, corner[1])]
    p = FuzzyPlanner.from_scenario(s)
    p.add_obstacle(sq)
    fresh = FuzzyPlanner.from_scenario(s.with_obstacles([sq]))
    assert p.crisp.stats["local_update"] and not fresh.crisp.stats["local_update"]
    assert p.crisp.stats["samples"] == fresh.crisp.stats["samples"]

    def pieces(c):
        return sorted(map(tuple,
                          np.c_[np.round(c.pieces, 6), c.piece_left, c.piece_right].tolist()))

    assert pieces(p.crisp) == pieces(fresh.crisp)
    np.testing.assert_array_equal(p.crisp.left, fresh.crisp.left)
    np.testing.assert_array_equal(p.crisp.right, fresh.crisp.right)

    # a local zone too small to be exact (clearance bound lied about) is caught: full build
    q = FuzzyPlanner.from_scenario(s)
    q.crisp.max_clearance = 0.0
    q.add_obstacle(sq)
    assert not q.crisp.stats["local_update"]
    assert pieces(q.crisp) == pieces(fresh.crisp)


def test_add_obstacle_gives_the_field_of_a_full_build_to_float_noise():
    """Two boxes across the walls of an empty 10 x 6 m arena, where the local diagram's
    circumcentres come out of other corners of their triangles than the whole diagram's (a
    centre is computed from the corner its triangle starts at, which depends on the whole
    triangulation's visit order): the same ridges, the largest clearance and
    the field equal to float noise (1e-12), as ``add_obstacle`` states."""
    arena, goal = (0.0, 0.0, 10.0, 6.0), (8.0, 3.0)
    boxes = [np.array([[5.53, -0.26], [8.53, -0.26], [8.53, 2.74], [5.53, 2.74]]),
             np.array([[8.459, 4.666], [9.959, 4.666], [9.959, 6.166], [8.459, 6.166]])]
    p = FuzzyPlanner([], arena, goal, 0.25)
    for box in boxes:
        p.add_obstacle(box)
    fresh = FuzzyPlanner(boxes, arena, goal, 0.25)
    assert p.crisp.stats["local_update"]
    assert abs(p.crisp.max_clearance - fresh.crisp.max_clearance) <= 1e-12
    X, Y = np.meshgrid(np.linspace(0.001, 9.999, 45), np.linspace(0.001, 5.999, 45))
    pts = np.c_[X.ravel(), Y.ravel()]
    mine, full = p.velocity(pts), fresh.velocity(pts)
    np.testing.assert_allclose(mine, full, rtol=0, atol=1e-12)

    def pieces(c):  # the ridges with their two surfaces, in one order, to 1e-9 m
        return sorted(map(tuple,
                          np.c_[np.round(c.pieces, 9), c.piece_left, c.piece_right].tolist()))

    assert pieces(p.crisp) == pieces(fresh.crisp)


def _integrate(planner, scenario, start, steps=4000, h=0.05):
    free = scenario.free_space()
    x = np.array(start, dtype=float)
    for _ in range(steps):
        v = planner.velocity(x)
        n = np.linalg.norm(v)
        if np.linalg.norm(x - scenario.goal_xy) < scenario.goal_tolerance:
            return True, x
        if n < 1e-9 or not free.contains(shapely.Point(x)):
            return False, x
        x = x + h * v / n * min(1.0, n / 0.25)
    return False, x


# u_trap's and nested_trap's starts lie on the map's exact mirror axis, on the saddle between the
# two equal routes round the trap: the field must not hold the robot there
@pytest.mark.parametrize("name", ["u_trap", "nested_trap", "fig9_s1", "fig9_s2", "start_in_pocket",
                                  "goal_in_pocket", "indoor"])
def test_field_leads_from_the_start_to_the_goal(planners, name):
    s = fuzzy_gym.load_scenario(name)
    ok, end = _integrate(planners[name], s, s.start[:2])
    assert ok, f"stopped at {end}"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n=st.integers(0, 12))
def test_generated_maps_finite_and_outward(seed, n):
    s = fuzzy_gym.generate_scenario(seed, n_obstacles=n, concave_fraction=0.4)
    p = FuzzyPlanner.from_scenario(s)
    pts = np.random.default_rng(seed).uniform(s.arena[:2], s.arena[2:], size=(400, 2))
    v = p.velocity(pts)
    assert np.all(np.isfinite(v))
    # points on the boundary of an inflated obstacle (where the robot touches it): no
    # inward component
    for verts in s.obstacles:
        ring = shapely.Polygon(verts).buffer(s.robot_radius + 1e-6).exterior
        b = shapely.get_coordinates(shapely.segmentize(ring, 0.3))[:-1]
        inside_arena = np.all((b > np.array(s.arena[:2]) + 0.3) & (b < np.array(s.arena[2:]) - 0.3),
                              axis=1)
        b = b[inside_arena & (np.linalg.norm(b - s.goal_xy, axis=1) > 0.5)]
        if not len(b):
            continue
        near = shapely.get_coordinates(shapely.shortest_line(shapely.points(b),
                                                             shapely.Polygon(verts)))[1::2]
        outward = (b - near) / np.linalg.norm(b - near, axis=1, keepdims=True)
        vb = p.velocity(b)
        assert np.all(np.einsum("ij,ij->i", vb, outward) >= -1e-6)  # m/s: none beyond rounding


@pytest.mark.slow
@pytest.mark.parametrize("name", fuzzy_gym.bundled_scenarios())
def test_global_convergence_map(planners, name):
    """The field leads to the goal from every free cell of a 1 m grid (0.5 m: `fuzzy-gym bench
    convergence`)."""
    from fuzzy_gym.fuzzy.convergence import convergence_map

    report = convergence_map(planners[name], name, spacing=1.0, step=0.1)
    assert report.fraction == 1.0, (report.starts[~report.reached][:5],
                                    report.ends[~report.reached][:5])


@pytest.mark.parametrize(("map_", "starts"), [
    ((1, 10), [[9.25, 0.25], [10.75, 1.25], [11.25, 1.75], [10.25, 2.25], [10.75, 2.25],
               [11.75, 2.25], [12.25, 2.75], [12.25, 3.75], [13.25, 3.75], [14.75, 3.75],
               [11.25, 4.75], [14.25, 4.75]]),
    ("clutter_a", [[11.75, 3.75]]),
    # a 20 x 8 arena with a 2 x 2 box in the middle: the left, bottom and top walls and the box are
    # equally near at (4, 4), a 45-degree junction whose way on (below the box) is perpendicular
    # to the corner's bisector that leads in; starts on that bisector used to flip at (4, 4)
    ({"name": "box", "arena": [0, 0, 20, 8], "robot": {"radius": 0.2, "start": [2, 4, 0.0]},
      "goal": [18, 4], "obstacles": [[[8, 3], [10, 3], [10, 5], [8, 5]]]},
     [[0.75, 0.75], [1.25, 1.25], [2.25, 2.25], [3.25, 3.25], [2.0, 4.0]]),
    # generate_scenario(11, 5): a zigzag obstacle whose pocket opens away from these starts; the
    # pocket's edge (between two of its parts) led them into the back wall, where its passage
    # test flipped: an edge with a surface seen only through another one is no passage now
    ((11, 5), [[7.25, 10.25], [7.75, 11.25], [8.25, 12.25], [8.75, 12.75], [9.25, 13.75],
               [11.25, 13.25]]),
    # the office map: (10, 5) and (11, 5) were pushed into a 0.16 m^2 cabinet by the parts of
    # the wall beside it; the others stopped in rooms and doorways, and (27, 19) cycled across
    # the ridge of the north-south corridor at (29.47, 11.51)
    ("office", [[10.0, 5.0], [11.0, 5.0], [21.0, 11.0], [2.0, 15.0], [-9.0, 16.0],
                [28.0, 18.0], [27.0, 19.0]]),
])
def test_starts_that_used_to_stall_reach_the_goal(map_, starts):
    """Grid starts of the convergence benchmark that used to stop (or circle), one case per rule:
    (1) where three or more Voronoi cells meet, both crisp edges of the nearest surface's cell can
    flow into the junction head-on, the way out being the edge between two other surfaces
    (generate_scenario(1, 10): the bottom wall's cell at (15.34, 4.09), exit to the north;
    clutter_a near (13.7, 8.1)): that edge is a Rule III candidate; (2) at a 45-degree junction
    the way on can be perpendicular to the edge that leads in: it is kept as its continuation;
    (3) an edge with a surface seen only through another one is no passage; (4) Rule I counts a
    stretch of boundary once, so the many parts of a traced wall do not push the point into a
    small obstacle beside it; (5) the guide searches the cell borders of the strongest surfaces
    almost as near the nearest one (on the office map the one tied with the nearest was left
    out, and the guide's point lay across the way). All reach the goal."""
    from fuzzy_gym.fuzzy.convergence import convergence_map

    s = (fuzzy_gym.generate_scenario(*map_) if isinstance(map_, tuple)
         else fuzzy_gym.load_scenario(map_))
    report = convergence_map(FuzzyPlanner.from_scenario(s), s, starts=starts)
    assert len(report.starts) == len(starts)
    assert report.reached.all(), report.ends[~report.reached]


def test_head_on_junction_hands_over_to_its_exit():
    """A wall across the arena (x from 9 to 11) with a 0.6 m slit at y = 10; start (3, 10), goal
    (17, 10). In the left wall's Voronoi cell the two crisp edges around the slit's corners (the
    parabolas between the wall and each corner) meet head-on at (4.5, 10), where the slit's own
    edge starts. Their eq. 15 directions run across the axis (+-90 degrees, a 2 cm/s forward
    part): the field follows the slit's edge instead, and the robot drives straight through."""
    import gymnasium as gym

    from agents.fuzzy_policy import FuzzyPolicy

    s = {"name": "slit", "arena": [0, 0, 20, 20], "robot": {"radius": 0.2, "start": [3, 10, 0.0]},
         "goal": [17, 10], "obstacles": [[[9, 0], [11, 0], [11, 9.7], [9, 9.7]],
                                         [[9, 10.3], [11, 10.3], [11, 20], [9, 20]]]}
    p = FuzzyPlanner.from_scenario(s)
    v = p.velocity(np.array([[3.0, 10.05], [3.0, 9.95], [2.0, 10.4], [4.0, 9.6], [4.4, 10.0]]))
    assert np.all(v[:, 0] > 0.99 * np.linalg.norm(v, axis=1)) and np.all(v[:, 0] > 0.9)
    env = gym.make("FuzzyNav-v0", scenario=s)
    policy = FuzzyPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(600):  # 14 m at up to 1 m/s and 0.1 s a step: ~260 steps
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            break
    assert info["is_success"] and env.unwrapped.step_count < 400, (env.unwrapped.step_count, info)


def test_rule_one_counts_a_seam_once():
    """Two convex parts of one L-shaped obstacle meet at (4, 4) (the seam is its diagonal): a
    point off that corner is repelled once, with the membership of eq. 6 at its distance, not
    once per part; a U-trap's two arms (different stretches of boundary) still both repel."""
    L = [(4, 4), (8, 4), (8, 6), (6, 6), (6, 8), (4, 8)]
    p = FuzzyPlanner([L], (0, 0, 12, 12), (11, 11), 0.2)
    x = np.array([[3.8, 3.8]])
    r = np.hypot(0.2, 0.2) - 0.2
    assert np.sort(p.obstacle_membership(x)[0])[-2:] == pytest.approx([1 - r, 1 - r])  # both parts
    assert p.rule_weights(x)["avoid"][0] == pytest.approx(1 - r)
    # in the bundled U-trap, between its arms: two separate repulsions add up
    u = FuzzyPlanner.from_scenario(fuzzy_gym.load_scenario("u_trap"))
    pts = _free_grid(fuzzy_gym.load_scenario("u_trap"), 0.5)
    ob = u.obstacle_membership(pts)
    two = (ob > 0).sum(axis=1) >= 2
    w = u.rule_weights(pts[two])["avoid"]
    assert (w > ob[two].max(axis=1) + 1e-9).any()  # somewhere two repulsions add up


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"goal": (np.nan, 5.0)}, "goal"),
    ({"goal": (30.0, 5.0)}, "goal"),
    ({"robot_radius": np.nan}, "robot_radius"),
    ({"robot_radius": -1.0}, "robot_radius"),
    ({"arena": (0, 0, 0, 20)}, "arena"),
])
def test_planner_arguments_are_checked(kwargs, field):
    args = {"obstacles": [[[6, 6], [8, 6], [8, 8]]], "arena": (0, 0, 20, 20), "goal": (17, 10),
            "robot_radius": 0.2, **kwargs}
    with pytest.raises(ValueError, match=f"^{field}"):
        FuzzyPlanner(**args)
    with pytest.raises(TypeError, match="params"):
        FuzzyPlanner(args["obstacles"], (0, 0, 20, 20), (17, 10), 0.2, params={"sigma": 2})


def test_fuzzy_params_numbers():
    from fuzzy_gym.fuzzy.control_law import FuzzyParams

    assert FuzzyParams(sigma=np.float32(1.5), v_att=np.int64(1)).sigma == 1.5
    for bad in ({"sigma": True}, {"clearance_weight": np.inf}, {"gate_goal_region": "x"}):
        with pytest.raises(ValueError, match=f"^{next(iter(bad))}"):
            FuzzyParams(**bad)
    # a long value is cut in the message
    with pytest.raises(ValueError, match=r"^sigma: must be a positive number, got \[0\.1, ") as e:
        FuzzyParams(sigma=[0.1] * 100)
    assert len(str(e.value)) < 80 and str(e.value).endswith("...]")
    # an integer of a hundred digits: a ValueError naming the field (numpy's isfinite raised a
    # TypeError on it), the number cut
    with pytest.raises(ValueError, match=r"^sigma: must be a positive number, "
                                         r"got -1000000\.\.\.0000 \(101 digits\)$"):
        FuzzyParams(sigma=-10**100)
    with pytest.raises(ValueError, match=r"^v_rep: must be a positive number or None"):
        FuzzyParams(v_rep=10**400)


@pytest.mark.parametrize(("arena", "goal", "field"), [
    ("abcd", (9, 9), "arena"), ((0, 0, 10), (9, 9), "arena"), (None, (9, 9), "arena"),
    ((0, 0, "x", 10), (9, 9), "arena"), ((0, 0, 10, 10), (9, 9, 1), "goal"),
    ((0, 0, 10, 10), "ab", "goal"), ((0, 0, 10, 10), None, "goal")])
def test_an_arena_or_a_goal_that_is_no_such_thing_is_refused_by_name(arena, goal, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        FuzzyPlanner([], arena, goal, 0.2)


@pytest.mark.parametrize("obstacles", [None, 3])
def test_obstacles_that_are_no_list_are_refused_by_name(obstacles):
    with pytest.raises(ValueError, match=r"^obstacles: expected a list of polygons, got "):
        FuzzyPlanner(obstacles, (0, 0, 10, 10), (9, 9), 0.2)


def test_planner_refuses_an_obstacle_at_the_goal():
    """Only the scenario loader refused these before: the field then stalled short of the goal."""
    box = [[9.0, 9.0], [11.0, 9.0], [11.0, 11.0], [9.0, 11.0]]
    with pytest.raises(ScenarioError, match=r"obstacles\[1\]: covers the goal"):
        FuzzyPlanner([[[1, 1], [2, 1], [2, 2]], box], (0, 0, 20, 20), (10, 10), 0.2)
    p = FuzzyPlanner([], (0, 0, 20, 20), (10, 10), 0.2)
    with pytest.raises(ScenarioError,
                       match=r"obstacle: is 0.1 m from the goal, closer than the robot radius"):
        p.add_obstacle([[10.1, 9.0], [11.0, 9.0], [11.0, 11.0], [10.1, 11.0]])
    assert len(p.obstacles) == 0  # refused before anything changed
    p.add_obstacle([[10.3, 9.0], [11.0, 9.0], [11.0, 11.0], [10.3, 11.0]])  # 0.3 m away: fine
    assert len(p.obstacles) == 1


def test_planner_refuses_an_enclosed_goal_given_the_start_or_the_robot():
    """The field stalled (v = 0) in an enclosed goal's pocket; with the start or the robot's
    position the planner can tell, and refuses before anything changes."""
    # a room around the goal in two halves, 0.2 m apart (narrower than the robot's 0.4 m)
    parts = [[[8, 8], [9.9, 8], [9.9, 8.6], [8.6, 8.6], [8.6, 11.4], [9.9, 11.4], [9.9, 12],
              [8, 12]],
             [[10.1, 8], [12, 8], [12, 12], [10.1, 12], [10.1, 11.4], [11.4, 11.4], [11.4, 8.6],
              [10.1, 8.6]]]
    with pytest.raises(ScenarioError, match=r"^start: cannot reach the goal from \(2, 2\)"):
        FuzzyPlanner(parts, (0, 0, 20, 20), (10, 10), 0.2, start=(2, 2))
    FuzzyPlanner(parts, (0, 0, 20, 20), (10, 10), 0.2, start=(9.5, 9.5))  # inside the room: fine
    p = FuzzyPlanner(parts[:1], (0, 0, 20, 20), (10, 10), 0.2)  # the room's left half: open
    assert p.reachable([[2.0, 2.0], [9.5, 9.5]]).tolist() == [True, True]
    with pytest.raises(ScenarioError,
                       match=r"^obstacle: closes every way from the robot at \(2, 2\) to the goal"):
        p.add_obstacle(parts[1], robot=(2, 2))
    assert len(p.obstacles) == 1  # refused before anything changed
    p.add_obstacle(parts[1])  # without the robot's position nothing can be told
    assert p.reachable([[2.0, 2.0], [9.5, 9.5]]).tolist() == [False, True]


def test_reachability_checks_name_their_argument_and_accept_a_robot_in_contact():
    square = [[4, 6], [6, 6], [6, 4], [4, 4]]
    p = FuzzyPlanner([square], (0, 0, 20, 20), (18, 18), 0.2)
    # the env lets the disc sit a collision slop (0.1 mm) inside the obstacle's inflation
    assert p.reachable([[3.8001, 5.0]]).tolist() == [True]
    p.add_obstacle([[8, 1], [9, 1], [9, 2], [8, 2]], robot=(3.8001, 5.0))  # far away: accepted
    with pytest.raises(ValueError, match=r"^robot: expected a finite point"):
        p.add_obstacle([[12, 1], [13, 1], [13, 2], [12, 2]], robot=[np.nan, 1.0])
    with pytest.raises(ScenarioError,
                       match=r"^goal: within the robot radius \(0.2\) of the arena wall"):
        FuzzyPlanner([], (0, 0, 20, 20), (19.9, 10), 0.2)


def test_obstacles_are_checked_as_a_scenario_checks_them():
    """The planner's obstacles are what ``check_polygon`` makes of them (duplicates and a closing
    vertex dropped), whatever their form, and the first bad one is named with its reason."""
    from fuzzy_gym.scenario import check_polygon

    square = [[2.0, 2.0], [3.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0], [2.0, 2.0]]
    tri = np.array([[5.0, 5.0], [6.0, 5.0], [5.5, 6.0]])
    p = FuzzyPlanner([square, tri, ((8, 8), (9, 8), (9, 9))], (0, 0, 20, 20), (15, 15), 0.2)
    for got, v in zip(p.obstacles, [square, tri, ((8, 8), (9, 8), (9, 9))], strict=True):
        np.testing.assert_array_equal(got, np.asarray(check_polygon(v, "x"), dtype=float))
    assert len(p.obstacles[0]) == 4 and p.obstacles[1] is not tri
    bow_tie = [[8, 8], [12, 12], [12, 8], [8, 12]]
    for bad, reason in ((bow_tie, "crosses itself"), ([[1, 1], [2, 2], [3, 3]], "zero area"),
                        ([[1, 1], [2, 1], [1, 1]], "fewer than 3 distinct vertices")):
        with pytest.raises(ScenarioError, match=rf"^obstacles\[1\]: .*{reason}"):
            FuzzyPlanner([square, bad, [[1, "x"]]], (0, 0, 20, 20), (15, 15), 0.2)
    with pytest.raises(ScenarioError, match=r"^obstacles\[1\]\[0\]\[1\]: expected a number"):
        FuzzyPlanner([square, [[1, "x"]], bow_tie], (0, 0, 20, 20), (15, 15), 0.2)


def test_an_obstacle_wholly_outside_the_arena_is_refused_and_one_across_a_wall_kept():
    """As the scenario loader: no part inside the walls is a typo (named with its bounds);
    a polygon across a wall is bounded by it. A refused ``add_obstacle`` leaves the planner
    as it was."""
    arena, goal, inside = (0.0, 0.0, 10.0, 10.0), (8.0, 8.0), [[2, 2], [3, 2], [3, 3], [2, 3]]
    outside = [[12, 2], [13, 2], [13, 3], [12, 3]]
    across = [[9.5, 4], [11, 4], [11, 5], [9.5, 5]]
    with pytest.raises(ScenarioError, match=r"^obstacles\[1\]: outside the arena \[0\.0, 0\.0, "
                                            r"10\.0, 10\.0\]: no part of it lies inside "
                                            r"\(its bounds \[12, 2, 13, 3\]\)$"):
        FuzzyPlanner([inside, outside], arena, goal, 0.2)
    planner = FuzzyPlanner([inside, across], arena, goal, 0.2)
    before = planner.velocity([5.0, 5.0])
    with pytest.raises(ScenarioError, match=r"^obstacle: outside the arena "):
        planner.add_obstacle(outside)
    assert len(planner.obstacles) == 2
    np.testing.assert_array_equal(planner.velocity([5.0, 5.0]), before)
