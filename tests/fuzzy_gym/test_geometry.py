"""Convex decomposition: the parts tile the polygon, each is convex, and the compiled tests that
skip shapely's calls give the parts shapely alone gives."""

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from fuzzy_gym import generate_scenario
from fuzzy_gym.geometry import ccw, convex_parts, convex_parts_of, is_convex


def _shapely_parts(vertices) -> list[np.ndarray]:
    """The decomposition with shapely's calls only: constrained Delaunay triangles merged while
    the union of two that share an edge stays convex (each pair tested by shapely)."""
    v = ccw(np.asarray(vertices, dtype=float))
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(Polygon(v)))
    parts = [t for t in tris if t.area > 1e-12]
    merged = True
    while merged:
        merged = False
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                if parts[i].boundary.intersection(parts[j].boundary).length <= 1e-9:
                    continue
                union = parts[i].union(parts[j])
                if union.geom_type != "Polygon":
                    continue
                if abs(union.convex_hull.area - union.area) <= 1e-9 * max(union.area, 1.0):
                    parts[i] = union.convex_hull
                    del parts[j]
                    merged = True
                    break
            if merged:
                break
    out = []
    for p in parts:
        c = ccw(np.asarray(p.exterior.coords[:-1]))
        prev, nxt = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
        cross = ((c[:, 0] - prev[:, 0]) * (nxt[:, 1] - c[:, 1])
                 - (c[:, 1] - prev[:, 1]) * (nxt[:, 0] - c[:, 0]))
        keep = np.abs(cross) > 1e-9
        out.append(c[keep] if keep.sum() >= 3 else c)
    return out


def _star(seed: int, k: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radii = rng.uniform(0.3, 1.5, k)
    return np.round(np.c_[radii * np.cos(angles), radii * np.sin(angles)] + 5.0, 3)


COMB = [(0, 0), (6, 0), (6, 3), (5, 3), (5, 1), (4, 1), (4, 3), (3, 3), (3, 1), (2, 1), (2, 3),
        (1, 3), (1, 1), (0, 1)]
# an L with extra vertices along its edges (collinear), given clockwise
L_COLLINEAR = [(0, 0), (0, 2), (0, 4), (1, 4), (1, 1), (2, 1), (3, 1), (3, 0), (1.5, 0)]
CONCAVE = {"comb": COMB, "L_collinear": L_COLLINEAR,
           **{f"star{s}": _star(s, 9 + s) for s in range(8)}}
CONCAVE.update({f"generated{s}_{i}": o for s in range(6)
                for i, o in enumerate(generate_scenario(s, n_obstacles=20).obstacles[:6])})


@pytest.mark.parametrize("name", sorted(CONCAVE))
def test_parts_tile_the_polygon_and_are_convex(name):
    verts = np.asarray(CONCAVE[name], dtype=float)
    poly = Polygon(verts)
    assert poly.is_valid
    parts = convex_parts(verts)
    polys = [Polygon(p) for p in parts]
    # each part convex, counter-clockwise, inside the polygon; the parts' areas sum to its area
    # and their union is the polygon (no gap, no overlap)
    assert all(is_convex(p) and Polygon(p).exterior.is_ccw for p in parts)
    assert all(poly.buffer(1e-9).contains(q) for q in polys)
    assert sum(q.area for q in polys) == pytest.approx(poly.area, rel=1e-12)
    assert shapely.union_all(polys).symmetric_difference(poly).area < 1e-9 * poly.area
    # the same parts, vertex for vertex, as the decomposition by shapely's calls alone
    want = _shapely_parts(verts)
    assert len(parts) == len(want)
    for got, exp in zip(parts, want, strict=True):
        np.testing.assert_array_equal(got, exp)


def test_a_concave_polygon_splits_and_a_convex_one_does_not():
    assert len(convex_parts(COMB)) >= 4  # the spine and three teeth: no two make a convex part
    hexagon = [(np.cos(a), np.sin(a)) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    (whole,) = convex_parts(hexagon[::-1])  # clockwise in, one CCW part out
    np.testing.assert_allclose(whole, np.asarray(hexagon), atol=0)
    # a vertex in the middle of an edge is dropped
    (square,) = convex_parts([(0, 0), (1, 0), (2, 0), (2, 2), (0, 2)])
    np.testing.assert_array_equal(square, [(0, 0), (2, 0), (2, 2), (0, 2)])


def test_parts_of_many_polygons_are_each_polygons_parts():
    """The batch (one triangulation call for the concave ones) gives each polygon's parts, in
    order, convex and concave mixed, either winding, and a sliver whose signed area is at the
    float noise of its coordinates (its orientation then read by numpy's sums)."""
    sliver = [(1e6, 1e6), (1e6 + 1.0, 1e6), (1e6 + 0.5, 1e6 + 1e-9)]
    polys = [*CONCAVE.values(), [(0, 0), (1, 0), (1, 1)], COMB[::-1], sliver, L_COLLINEAR]
    batch = convex_parts_of(polys)
    assert len(batch) == len(polys)
    for verts, got in zip(polys, batch, strict=True):
        want = _shapely_parts(verts) if not is_convex(np.asarray(verts, float)) else (
            convex_parts(verts))
        assert len(got) == len(want)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)
    assert [len(p) for p in batch[: len(CONCAVE)]] == [len(convex_parts(v))
                                                       for v in CONCAVE.values()]


def _concave_polygons() -> list[np.ndarray]:
    """The concave obstacles of generated maps (U, L and C shapes) and star polygons with
    vertices on a 0.25 m grid (collinear edges: the unsure shared boundaries)."""
    polys = [np.asarray(o) for s in range(30)
             for o in generate_scenario(s, concave_fraction=1.0).obstacles]
    rng = np.random.default_rng(5)
    for _ in range(60):
        k = int(rng.integers(5, 12))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = rng.uniform(0.5, 1.5, k)
        p = np.round(np.c_[rad * np.cos(ang), rad * np.sin(ang)] * 4) / 4
        if Polygon(p).is_valid and not is_convex(p):
            polys.append(p)
    return polys


def test_compiled_merges_give_the_loops_parts(monkeypatch):
    import fuzzy_gym.geometry as geometry

    polys = _concave_polygons()
    calls = []
    compiled = geometry._merged_compiled

    def spy(*args):
        out = compiled(*args)
        calls.append(out[-1])
        return out

    monkeypatch.setattr(geometry, "_merged_compiled", spy)
    fast = [convex_parts(p) for p in polys]
    # every generated obstacle (its triangles share whole edges) is merged by the kernel
    assert all(calls[:90]) and len(calls) >= 90
    monkeypatch.setattr(geometry, "_merged_compiled",
                        lambda *args: (*compiled(*args)[:4], False))
    slow = [convex_parts(p) for p in polys]
    for a, b in zip(fast, slow, strict=True):
        assert len(a) == len(b) and len(a) >= 2
        for pa, pb in zip(a, b, strict=True):
            np.testing.assert_array_equal(pa, pb)
