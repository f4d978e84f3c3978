"""The spatial indexes behind the planner agree with shapely's exact answers."""

import numpy as np
import pytest
import shapely

import fuzzy_gym
from fuzzy_gym import FuzzyPlanner
from fuzzy_gym.fuzzy import branch_index, crisp_graph
from fuzzy_gym.fuzzy import surfaces as surface_module
from fuzzy_gym.fuzzy.crisp_graph import (
    NearestSurface,
    sample_boundaries,
    unique_points,
    voronoi_edges,
)
from fuzzy_gym.fuzzy.surfaces import CandidateGrid, SurfaceSet, nearest_of_all
from fuzzy_gym.geometry import convex_parts_of


@pytest.fixture(scope="module")
def world():
    s = fuzzy_gym.generate_scenario(5, n_obstacles=15)
    surfaces = SurfaceSet.build([np.asarray(o, float) for o in s.obstacles], s.arena,
                                s.robot_radius)
    return s, surfaces


@pytest.mark.parametrize("reach", [0.33, 1.07, 2.71])  # off the 0.5 m grid (ties at = reach)
def test_candidate_grid_is_shapely_dwithin(world, reach):
    """Cells list exactly the surfaces within ``reach`` of the cell box (convex parts and walls)."""
    s, surfaces = world
    grid = CandidateGrid.for_surfaces(surfaces, s.arena, reach, 0.5)
    nx, ny = grid.shape
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x0, y0 = s.arena[0] + ix.ravel() * 0.5, s.arena[1] + iy.ravel() * 0.5
    boxes = shapely.box(x0, y0, x0 + 0.5, y0 + 0.5)
    cell, geom = shapely.STRtree(surfaces.geometries()).query(boxes, predicate="dwithin",
                                                              distance=reach)
    expected = {(int(c), int(g)) for c, g in zip(cell, geom, strict=True)}
    got = {(c, int(g)) for c in range(nx * ny) for g in grid.table[c] if g >= 0}
    assert got == expected


def _exact_pairs(surfaces, shape, origin, cell, reach):
    """Every cell of each item's box placed by :func:`surface_module.cell_near_item` alone."""
    cells, items = [], []
    for g in range(len(surfaces)):
        a, b = surfaces.seg_a[g], surfaces.seg_b[g]
        n_edges = len(a)
        while n_edges > 1 and np.array_equal(a[n_edges - 1], a[0]) and np.array_equal(
                b[n_edges - 1], b[0]):
            n_edges -= 1
        edge = np.empty((len(a), 7))
        surface_module._item_edges(surfaces.seg_a, surfaces.seg_b, g, n_edges, edge)
        lo = np.minimum(a.min(axis=0), b.min(axis=0)) - reach
        hi = np.maximum(a.max(axis=0), b.max(axis=0)) + reach
        i0, j0 = np.clip(np.floor((lo - origin) / cell).astype(int), 0, np.array(shape) - 1)
        i1, j1 = np.clip(np.floor((hi - origin) / cell).astype(int), 0, np.array(shape) - 1)
        for ix in range(i0, i1 + 1):
            for iy in range(j0, j1 + 1):
                c = origin + (np.array([ix, iy]) + 0.5) * cell
                if surface_module.cell_near_item(c[0], c[1], 0.5 * cell, edge, n_edges,
                                                 bool(surfaces.is_polygon[g]), reach):
                    cells.append(ix * shape[1] + iy)
                    items.append(g)
    return np.array(cells, np.int64), np.array(items, np.int64)


@pytest.mark.parametrize("offset", [0.0, 1e4])
@pytest.mark.parametrize("reach", [0.0, 0.21, 3.3])
def test_grid_pairs_are_those_of_the_exact_test(reach, offset):
    """The cells the grid places without the exact distance (those near an item's first
    vertex) are those the exact test places: a part much wider than the reach, whose inner
    cells lie far from every vertex, a thin one, and the walls, in the same order."""
    big = np.array([[1.13, 1.07], [8.91, 1.41], [9.37, 7.77], [1.61, 8.29]]) + offset
    thin = np.array([[2.03, 9.11], [8.87, 9.17], [8.89, 9.23], [2.01, 9.19]]) + offset
    arena = (offset, offset, offset + 10.3, offset + 10.1)
    surfaces = SurfaceSet.build([big, thin], arena, 0.2)
    cell = 0.25
    shape = (42, 41)
    origin = np.array(arena[:2])
    cells, items = surface_module.grid_pairs(shape, origin, cell, surfaces.seg_a,
                                             surfaces.seg_b, surfaces.is_polygon, reach)
    want_cells, want_items = _exact_pairs(surfaces, shape, origin, cell, reach)
    assert len(want_cells) > 100
    np.testing.assert_array_equal(items, want_items)
    np.testing.assert_array_equal(cells, want_cells)


def test_nearest_surface_matches_strtree(world):
    s, surfaces = world
    xy = np.random.default_rng(0).uniform(s.arena[:2], s.arena[2:], size=(4000, 2))
    # reach small: many points take the fallback
    idx, r = NearestSurface(surfaces, s.arena, reach=1.0)(xy)
    inp, found = shapely.STRtree(surfaces.geometries()).query_nearest(shapely.points(xy))
    best = np.full(len(xy), np.iinfo(np.int64).max)
    np.minimum.at(best, inp, found)
    d_exact = shapely.distance(shapely.points(xy), surfaces.geometries()[best])
    d_got = shapely.distance(shapely.points(xy), surfaces.geometries()[idx])
    # same distance (a tie may pick another part)
    np.testing.assert_allclose(d_got, d_exact, atol=1e-9)
    assert (idx == best).mean() > 0.99
    r_check, _ = surfaces.evaluate(xy, idx)
    np.testing.assert_allclose(r, r_check)


def test_near_grid_gives_the_grids_answer(world, monkeypatch):
    """Ranking by the near grid first changes no answer: where the full-reach grid answers, the
    nearest surface and its ``r`` are its own, also about the near grid's reach (a point there
    may list a surface of its cell beyond the nearest one it does not list)."""
    s, surfaces = world
    monkeypatch.setattr(crisp_graph, "_NEAR_CROWD", 0.0)  # a near grid on any map
    ns = NearestSurface(surfaces, s.arena, reach=2.2)
    assert ns.near_grid is not None
    xy = np.random.default_rng(3).uniform(s.arena[:2], s.arena[2:], size=(8000, 2))
    idx, r = ns(xy)
    g_idx, g_r, g_key = ns.grid.nearest(surfaces, xy)
    own = g_key + surfaces.radius <= ns.reach  # the others are ranked against every surface
    about = np.abs(g_r + surfaces.radius - ns.near_reach) < 0.1
    assert own.mean() > 0.5 and (own & about).sum() > 100
    np.testing.assert_array_equal(idx[own], g_idx[own])
    np.testing.assert_array_equal(r[own], g_r[own])


def test_nearest_of_all_leaves_ties_to_shapely():
    # an empty 10 x 10 arena: its centre is equally far from the four walls, a point on a
    # diagonal from two; elsewhere one wall is nearest
    surfaces = SurfaceSet.build([], (0.0, 0.0, 10.0, 10.0), 0.2)
    xy = np.array([[5.0, 5.0], [2.0, 2.0], [7.5, 2.5], [3.0, 5.0], [5.0, 9.0], [1.0, 4.0]])
    idx, r, sure = nearest_of_all(surfaces.arrays, xy, 1e-9)
    np.testing.assert_array_equal(sure, [False, False, False, True, True, True])
    np.testing.assert_allclose(r[sure], [3.0 - 0.2, 1.0 - 0.2, 1.0 - 0.2])
    # the walls are listed bottom, right, top, left: the unique nearest of each sure point
    np.testing.assert_array_equal(idx[sure], [3, 2, 3])
    # NearestSurface (no grid cell reaches these points) gives shapely's lowest index at a tie
    got, r_got = NearestSurface(surfaces, (0.0, 0.0, 10.0, 10.0), reach=0.5)(xy)
    inp, found = shapely.STRtree(surfaces.geometries()).query_nearest(shapely.points(xy))
    best = np.full(len(xy), np.iinfo(np.int64).max)
    np.minimum.at(best, inp, found)
    np.testing.assert_array_equal(got, best)
    np.testing.assert_array_equal(r_got, surfaces.evaluate(xy, best)[0])


def test_surface_centroids_are_shapelys():
    """The parts' centroids are shapely's (GEOS's triangle sums in its order), bit for bit, on
    a map's parts and on convex polygons far from the origin; a ring of no area falls back to
    shapely's own."""
    rng = np.random.default_rng(7)
    s = fuzzy_gym.generate_scenario(11, n_obstacles=40)
    parts = [q for ps in convex_parts_of(s.obstacles) for q in ps]
    for _ in range(300):
        m = int(rng.integers(3, 40))
        ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, m))
        r = rng.uniform(0.01, 50.0) * (1.0 + 0.3 * rng.uniform(size=m))
        c = rng.uniform(-1.0, 1.0, 2) * 10.0 ** rng.integers(0, 7)
        parts.append(np.c_[c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)])
    parts.append(np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]))
    centroid = surface_module._padded_parts(parts, max(len(p) for p in parts))[2]
    rings = [shapely.LinearRing(p) for p in parts]
    expected = shapely.get_coordinates(shapely.centroid(shapely.polygons(rings)))
    assert centroid.tobytes() == expected.tobytes()
    np.testing.assert_array_equal(centroid[-1], [1.5, 0.0])  # its ring's length centroid


def test_built_surfaces_are_those_of_their_padded_rows(world):
    """A built set's compiled arrays, made from its parts, are those its padded rows give (as
    after pickling): the same distances, normals and nearest surfaces, bit for bit."""
    s, surfaces = world
    again = SurfaceSet(surfaces.seg_a, surfaces.seg_b, surfaces.is_polygon, surfaces.centroid,
                       surfaces.owner, surfaces.radius)
    xy = np.random.default_rng(2).uniform(s.arena[:2], s.arena[2:], size=(2000, 2))
    idx = np.arange(len(xy)) % len(surfaces)
    for a, b in zip(surfaces.evaluate(xy, idx), again.evaluate(xy, idx), strict=True):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(nearest_of_all(surfaces.arrays, xy, 1e-9),
                    nearest_of_all(again.arrays, xy, 1e-9), strict=True):
        assert a.tobytes() == b.tobytes()


def test_branch_index_distances(world):
    """The Rule III lookup finds every branch bounding the nearest surface's cell within the
    point's local reach, at its distance to within the simplification tolerance."""
    s, _ = world
    p = FuzzyPlanner.from_scenario(s)
    pts = np.random.default_rng(1).uniform(s.arena[:2], s.arena[2:], size=(300, 2))
    t1 = p.surfaces.evaluate(np.repeat(pts, len(p.surfaces), 0),
                             np.tile(np.arange(len(p.surfaces)), len(pts)))[0]
    t1 = t1.reshape(len(pts), -1).argmin(1)
    bp, br, dist = p._branches.query(pts, t1)
    tol = 0.05 * p.spacing + 1e-9
    crisp = p.crisp
    reach = p._branches.reach(pts)
    for i in range(len(pts)):
        bounding = np.flatnonzero((crisp.left == t1[i]) | (crisp.right == t1[i]))
        d = shapely.distance(shapely.points(pts[i]), crisp.branch_geoms[bounding])
        want = set(bounding[d <= reach[i] - tol].tolist())
        got = dict(zip(br[bp == i].tolist(), dist[bp == i].tolist(), strict=True))
        assert want <= set(got)
        for b, db in got.items():  # a branch partly beyond reach: its listed part's distance
            true = d[bounding.tolist().index(b)]
            assert abs(db - true) <= tol if true <= reach[i] - tol else db >= true - tol


def _same_edges(a, b, a2, b2, tol=1e-7) -> bool:
    """The segments ``(a, b)`` and ``(a2, b2)`` are the same set up to ``tol`` (either orientation);
    zero-length ones (four co-circular sites) are ignored."""
    keep, keep2 = np.linalg.norm(b - a, axis=1) > tol, np.linalg.norm(b2 - a2, axis=1) > tol
    a, b, a2, b2 = a[keep], b[keep], a2[keep2], b2[keep2]
    if len(a) != len(a2):
        return False
    tree = shapely.STRtree(shapely.points(0.5 * (a2 + b2)))
    i, j = tree.query_nearest(shapely.points(0.5 * (a + b)), max_distance=tol)
    same = (np.maximum(np.abs(a[i] - a2[j]).max(1), np.abs(b[i] - b2[j]).max(1)) <= tol) | (
        np.maximum(np.abs(a[i] - b2[j]).max(1), np.abs(b[i] - a2[j]).max(1)) <= tol)
    return len(np.unique(i[same])) == len(a) and len(np.unique(j[same])) == len(a2)


@pytest.mark.parametrize("case", ["map", "shuffled", "grid"])
def test_voronoi_from_delaunay_is_shapely_voronoi(world, case):
    """The dual of the Delaunay triangulation gives shapely's Voronoi edges inside the arena,
    also with many co-circular sites (a square lattice: every Delaunay quad is degenerate) and
    with sites in no order (their triangles' corners found by a search, not a hash)."""
    s, _ = world
    if case in ("map", "shuffled"):
        arena = s.arena
        samples = sample_boundaries([np.asarray(o, float) for o in s.obstacles], arena, 0.1)
        if case == "shuffled":
            samples = samples[np.random.default_rng(0).permutation(len(samples))]
    else:
        arena = (0.0, 0.0, 3.0, 2.0)
        gx, gy = np.meshgrid(np.linspace(0, 3, 31), np.linspace(0, 2, 21))
        samples = np.unique(np.c_[gx.ravel(), gy.ravel()], axis=0)
    a, b = voronoi_edges(samples, arena)
    edges = shapely.voronoi_polygons(shapely.multipoints(samples), only_edges=True,
                                     extend_to=shapely.box(*arena))
    ends = shapely.get_coordinates(shapely.get_parts(edges)).reshape(-1, 2, 2)
    lo, hi = np.array(arena[:2]), np.array(arena[2:])
    inside = np.all((ends > lo) & (ends < hi), axis=(1, 2))
    assert inside.sum() > (1000 if case == "grid" else 3000)
    assert _same_edges(a, b, ends[inside, 0], ends[inside, 1])
    drop = np.arange(len(a)) != np.argmax(np.linalg.norm(b - a, axis=1))
    assert not _same_edges(a[drop], b[drop], ends[inside, 0], ends[inside, 1])  # the check can fail


def test_unique_points_are_numpys_unique_rows():
    """The crisp graph numbers its nodes with ``unique_points``: the rows, order and ids of
    ``np.unique(axis=0)``, signed zeros and rounding included."""
    rng = np.random.default_rng(0)
    xy = np.round(rng.uniform(-2, 2, (500, 2)), 1)  # many repeats
    xy[:20] = [[0.0, -0.0], [-0.0, 0.0]] * 10
    xy[20:40] = xy[40:60] + 3e-8  # equal once rounded to 1e-7
    points, ids = unique_points(xy, 7)
    want, want_ids = np.unique(np.round(xy, 7), axis=0, return_inverse=True)
    np.testing.assert_array_equal(points, want)
    np.testing.assert_array_equal(ids, want_ids.ravel())
    np.testing.assert_array_equal(points[ids], np.round(xy, 7))


def _branch_geoms(pieces: np.ndarray, branch: np.ndarray, n_branch: int) -> np.ndarray:
    return np.array([shapely.multilinestrings([p.reshape(2, 2) for p in pieces[branch == b]])
                     for b in range(n_branch)], dtype=object)


def test_branch_lines_are_shapelys_line_merge(world):
    """The branch index joins each branch's pieces into lines as ``shapely.line_merge`` does:
    a map's branches (paths, joined without shapely), and branches that are no path (a fork,
    a loop, a piece of no length, two apart: shapely's own merge)."""
    from types import SimpleNamespace

    from fuzzy_gym.fuzzy.branch_index import merged_lines

    s, _ = world
    crisp = FuzzyPlanner.from_scenario(s).crisp
    got, want = merged_lines(crisp), shapely.line_merge(crisp.branch_geoms)
    assert len(got) == len(want) > 50
    for g, w in zip(got, want, strict=True):
        assert g.geom_type == w.geom_type == "LineString"
        np.testing.assert_array_equal(shapely.get_coordinates(g), shapely.get_coordinates(w))
    pieces = np.array([
        [0, 0, 1, 0], [1, 0, 2, 0],  # a path (reversed order below)
        [0, 1, 1, 1], [1, 1, 2, 2], [1, 1, 2, 0.5],  # a fork
        [0, 3, 1, 3], [1, 3, 1, 4], [1, 4, 0, 3],  # a loop
        [5, 5, 5, 5], [5, 5, 6, 5],  # a piece of no length
        [7, 0, 8, 0], [9, 0, 10, 0],  # two apart
    ], float)
    branch = np.array([0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 4, 4])
    pieces[[0, 1]] = pieces[[1, 0]]
    fake = SimpleNamespace(pieces=pieces, piece_branch=branch, left=np.zeros(5, int),
                           branch_geoms=_branch_geoms(pieces, branch, 5))
    got, want = merged_lines(fake), shapely.line_merge(fake.branch_geoms)
    for g, w in zip(got, want, strict=True):
        assert shapely.equals_exact(g, w, tolerance=0.0), (g, w)
    assert got[0].geom_type == "LineString" and got[1].geom_type == "MultiLineString"


def test_branch_paths_simplify_as_shapely_does():
    """The branch index simplifies its paths itself (Douglas-Peucker, as GEOS's ``simplify``
    without topology): the same points, bit for bit, as ``shapely.simplify`` of the line, on
    random, noisy, collinear lines with repeated points and ties of distance."""
    rng = np.random.default_rng(3)
    for t in range(3000):
        n = int(rng.integers(2, 40))
        if t % 3 == 0:  # a random walk of small steps
            xy = np.cumsum(rng.normal(scale=0.02, size=(n, 2)), axis=0)
        elif t % 3 == 1:  # on one line, points repeated
            u = np.sort(rng.integers(0, 8, n)) * 0.1
            xy = np.column_stack([u, 2 * u + 0.3])
        else:  # on a coarse grid: repeats and equal distances
            xy = rng.integers(0, 4, size=(n, 2)) * 0.05
        tolerance = float(rng.choice([0.0, 0.005, 0.02, 0.05]))
        keep, stack = np.zeros(n, bool), np.empty((n, 2), np.int64)
        branch_index._douglas_peucker(xy, 0, n - 1, tolerance, keep, stack)
        want = shapely.get_coordinates(shapely.simplify(shapely.linestrings(xy), tolerance,
                                                        preserve_topology=False))
        assert xy[keep].tobytes() == want.tobytes(), (t, xy, tolerance)


def test_branch_index_sorts_its_entries_alike_by_one_key_or_two(world, monkeypatch):
    """The branch index's one counting sort by (cell, surface) key and its two counting sorts
    (by surface, then by cell: a map with too many keys for one table) give the same index: the
    same runs of keys and the same segments in them."""
    s, _ = world
    planner = FuzzyPlanner.from_scenario(s)
    one = planner._branches
    monkeypatch.setattr(branch_index, "_RUN_KEYS", 0)
    monkeypatch.setattr(branch_index, "_sorted_runs", None)  # the two-sort path only
    two = branch_index.BranchIndex(planner.crisp, len(planner.surfaces), planner.arena,
                                   reach=planner._branch_reach, cell=one.cell,
                                   tolerance=0.05 * planner.spacing, node_reach=one.node_reach,
                                   reach_cell=one.reach_cell)
    assert len(one.segs) > 10_000 and len(one.keys) > 1_000
    for name in ("keys", "starts", "counts", "segs"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
        assert getattr(one, name).dtype == getattr(two, name).dtype == np.int64


def test_branch_index_after_add_obstacle_is_the_one_built_without_reuse(world):
    """After ``add_obstacle`` the planner takes the clearance of the pieces of each branch whose
    path did not change from the index before (most of them), and the branch index the cells of
    its segments away from the cells whose reach changed: the same segments, costs and entries
    as an index of the same graph built from nothing, the same clearances as measured anew."""
    from agents.bench.planner import free_square
    from fuzzy_gym.fuzzy.reach import piece_clearance

    s, _ = world
    planner = FuzzyPlanner.from_scenario(s)
    before = planner._branches
    planner.add_obstacle(free_square(s, seed=0))
    one = planner._branches
    _, same, same_piece = branch_index.path_match(planner.crisp, None, before,
                                                  0.05 * planner.spacing)
    assert 0.5 * len(same) < np.count_nonzero(same >= 0) < len(same)  # reused, not all
    assert 0.5 * len(same_piece) < np.count_nonzero(same_piece >= 0) < len(same_piece)
    assert planner._clearance.tobytes() == piece_clearance(planner.surfaces,
                                                           planner.crisp).tobytes()
    fresh = branch_index.BranchIndex(planner.crisp, len(planner.surfaces), planner.arena,
                                     reach=planner._branch_reach, cell=one.cell,
                                     tolerance=0.05 * planner.spacing, node_reach=one.node_reach,
                                     reach_cell=one.reach_cell)
    for name in ("a", "b", "branch", "cost_a", "cost_b", "keys", "starts", "counts", "segs"):
        got, want = getattr(one, name), getattr(fresh, name)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), name
