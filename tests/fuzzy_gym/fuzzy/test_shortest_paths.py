"""The compiled Dijkstra and the ridge graph's arrays against networkx, ties included."""

import networkx as nx
import numpy as np
import pytest

from fuzzy_gym.fuzzy.crisp_graph import GOAL_NODE, RidgeGraph
from fuzzy_gym.fuzzy.shortest_paths import csr_rows, dijkstra


def _random_ridges(seed: int, n_nodes: int, n_ridges: int):
    """Ridges between random nodes with small integer costs (many equal path lengths), zero-cost
    ones, repeated node pairs (either way round) and ridges from a node to itself."""
    rng = np.random.default_rng(seed)
    ends = rng.integers(0, n_nodes, size=(n_ridges, 2))
    ends[rng.random(n_ridges) < 0.1] = ends[0]  # repeats of one pair
    flip = rng.random(n_ridges) < 0.5
    ends[flip] = ends[flip][:, ::-1]
    cost = rng.integers(0, 4, n_ridges).astype(float)
    cost[rng.random(n_ridges) < 0.3] += 0.5
    return ends, cost


def _networkx(ends, cost, goal_nodes, goal_cost):
    G = nx.Graph()
    G.add_edges_from((int(u), int(v), {"cost": float(c), "piece": i})
                     for i, ((u, v), c) in enumerate(zip(ends, cost, strict=True)) if u != v)
    G.add_node("goal")
    for n, c in zip(goal_nodes, goal_cost, strict=True):
        G.add_edge("goal", int(n), cost=float(c), piece=-1)
    return G


@pytest.mark.parametrize("seed", range(12))
def test_ridge_graph_and_dijkstra_are_networkx_bit_for_bit(seed):
    n_nodes = 40 + 7 * seed
    ends, cost = _random_ridges(seed, n_nodes, 3 * n_nodes)
    graph = RidgeGraph.of(ends, cost, n_nodes)
    rng = np.random.default_rng(100 + seed)
    graph.goal_nodes = rng.choice(graph.order, size=min(3, len(graph.order)), replace=False)
    graph.goal_cost = rng.integers(0, 3, len(graph.goal_nodes)).astype(float)
    G = _networkx(ends, cost, graph.goal_nodes, graph.goal_cost)
    # the same nodes and edges, in networkx's order
    assert [n for n in G.nodes if n != "goal"] == graph.order.tolist()
    want = [(u, v, d["piece"], d["cost"]) for u, v, d in G.edges(data=True) if d["piece"] >= 0]
    got = [(int(u), int(v), int(i), float(c))
           for (u, v, i), c in zip(graph.edges, graph.edge_cost, strict=True)]
    assert got == want
    # the networkx graph it builds is that graph
    assert list(graph.graph.edges(data=True)) == list(G.edges(data=True))
    # distances and first predecessors
    pred, dist = nx.dijkstra_predecessor_and_distance(G, "goal", weight="cost")
    cost_to_go, parent = graph.cost_to_go()
    for n in range(n_nodes):
        if n in dist:
            assert cost_to_go[n] == dist[n]
            p = pred[n][0]
            assert parent[n] == (GOAL_NODE if p == "goal" else p)
        else:
            assert cost_to_go[n] == np.inf and parent[n] == -1
    # the ties are real: some node has two shortest ways in
    assert any(len(p) > 1 for p in pred.values())
    # the ridge rows with the goal's entries put in are the rows of one sort of every entry
    for got, sorted_ in zip(graph.rows(), graph._sorted_rows(), strict=True):
        np.testing.assert_array_equal(got, sorted_)
        assert got.dtype == sorted_.dtype


def test_ridge_rows_without_a_goal_list_each_ridge_from_both_ends_by_first_ridge():
    # ridges 0-1, 1-2, 2-0, a loop at 1 (no edge) and 1-0 again (the edge keeps ridge 0's place
    # and takes ridge 4's cost)
    ends = np.array([[0, 1], [1, 2], [2, 0], [1, 1], [1, 0]])
    graph = RidgeGraph.of(ends, np.array([1.0, 2.0, 3.0, 4.0, 5.0]), 3)
    start, nbr, weight = graph.rows()
    np.testing.assert_array_equal(start, [0, 2, 4, 6, 6])  # the goal's row is empty
    np.testing.assert_array_equal(nbr, [1, 2, 0, 2, 1, 0])
    np.testing.assert_array_equal(weight, [5.0, 3.0, 5.0, 2.0, 2.0, 3.0])
    for got, sorted_ in zip((start, nbr, weight), graph._sorted_rows(), strict=True):
        np.testing.assert_array_equal(got, sorted_)


def test_dijkstra_on_a_square_takes_the_first_settled_of_two_equal_ways():
    # 0 - 1 - 3 and 0 - 2 - 3, all of cost 1: node 3 is reached through 1 (settled first, being
    # pushed first), at distance 2; node 4 hangs off 3 at cost 0.5
    src = np.array([0, 1, 0, 2, 1, 3, 2, 3, 3, 4])
    dst = np.array([1, 0, 2, 0, 3, 1, 3, 2, 4, 3])
    w = np.array([1, 1, 1, 1, 1, 1, 1, 1, 0.5, 0.5])
    start, nbr, weight = csr_rows(5, src, dst, w, np.arange(len(src)))
    dist, parent = dijkstra(start, nbr, weight, 0)
    np.testing.assert_array_equal(dist, [0.0, 1.0, 1.0, 2.0, 2.5])
    np.testing.assert_array_equal(parent, [-1, 0, 0, 1, 3])
    # listing 2 before 1 in node 0's row turns the tie the other way
    start, nbr, weight = csr_rows(5, src, dst, w, np.r_[1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(dijkstra(start, nbr, weight, 0)[1], [-1, 0, 0, 2, 3])


def test_csr_rows_of_distinct_keys_sorted_unstably_are_the_stable_rows():
    """Entries that share no (source, rank) pair have one order: the unstable sort that
    ``distinct=True`` asks for gives the rows of the stable one, entry for entry."""
    rng = np.random.default_rng(3)
    n, m = 300, 4000
    src = rng.integers(0, n, m)
    rank = rng.permutation(m)  # distinct ranks: no two entries tie
    dst, w = rng.integers(0, n, m), rng.random(m)
    want = csr_rows(n, src, dst, w, rank)
    got = csr_rows(n, src, dst, w, rank, distinct=True)
    assert not np.all(np.diff(want[1]) >= 0)  # rows in rank order, not sorted by neighbour
    for g, x in zip(got, want, strict=True):
        assert g.dtype == x.dtype and g.tobytes() == x.tobytes()


def _rows_by_hand(ends, cost, n_nodes, goal_nodes, goal_cost):
    """``(order, edges, edge_cost, edge_first, rows)`` of the ridge graph built one ridge at a
    time with dicts: the nodes by first appearance over the ridges whose ends differ, an edge
    per node pair at its first ridge's place with its last ridge's cost and index, listed from
    its end that comes first in that order; each node's neighbours by place, its goal entry
    (if any) after them, the goal's row in the goal list's order."""
    order, place_of, last_of = [], {}, {}
    for j, i in enumerate(k for k in range(len(ends)) if ends[k][0] != ends[k][1]):
        a, b = (int(c) for c in ends[i])
        for w in (a, b):
            if w not in order:
                order.append(w)
        pair = (min(a, b), max(a, b))
        place_of.setdefault(pair, (j, a, b))
        last_of[pair] = i
    rank = {w: r for r, w in enumerate(order)}
    edges = []
    for pair, (j, a, b) in place_of.items():
        lo, hi = (a, b) if rank[a] < rank[b] else (b, a)
        edges.append((rank[lo], j, lo, hi, last_of[pair]))
    edges.sort()
    rows = [[] for _ in range(n_nodes + 1)]
    for _, _j, lo, hi, i in sorted(edges, key=lambda e: e[1]):
        rows[lo].append((hi, cost[i]))
        rows[hi].append((lo, cost[i]))
    for g, c in zip(goal_nodes, goal_cost, strict=True):
        rows[g].append((n_nodes, c))
        rows[n_nodes].append((g, c))
    start = np.cumsum([0] + [len(r) for r in rows])
    flat = [e for r in rows for e in r]
    return (order, [(lo, hi, i) for _, _, lo, hi, i in edges],
            [cost[i] for *_, i in edges], [j for _, j, *_ in edges],
            (start, [e[0] for e in flat], [e[1] for e in flat]))


@pytest.mark.parametrize("seed", range(40))
def test_ridge_graph_arrays_and_rows_are_those_built_by_hand(seed):
    """:meth:`RidgeGraph.of` and :meth:`RidgeGraph.rows` against a graph built one ridge at a
    time: repeated pairs either way round, loops, isolated nodes, and goal lists that are
    empty, of distinct nodes, or that name one node twice (the sorted rows' case)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    ends, cost = _random_ridges(seed, n, int(rng.integers(1, 60)))
    if seed % 10 == 9:  # loops alone, or no ridge at all
        ends, cost = (ends[:3] * 0 + [[0, 0]], cost[:3]) if seed % 20 == 9 else (ends[:0], cost[:0])
    graph = RidgeGraph.of(ends, cost, n)
    goal = [np.zeros(0, np.int64), rng.permutation(n)[: int(rng.integers(1, n + 1))],
            rng.integers(0, n, 4)][seed % 3].astype(np.int64)
    graph.goal_nodes, graph.goal_cost = goal, rng.integers(0, 3, len(goal)) + 0.25
    order, edges, edge_cost, edge_first, rows = _rows_by_hand(
        ends, cost, n, goal.tolist(), graph.goal_cost.tolist())
    np.testing.assert_array_equal(graph.order, order)
    np.testing.assert_array_equal(graph.edges.reshape(-1, 3), np.reshape(edges, (-1, 3)))
    np.testing.assert_array_equal(graph.edge_cost, edge_cost)
    np.testing.assert_array_equal(graph.edge_first, edge_first)
    for got, want in zip(graph.rows(), rows, strict=True):
        np.testing.assert_array_equal(got, want)
    assert graph.rows()[0][-1] == 2 * len(edges) + 2 * len(goal)


@pytest.mark.parametrize("ends", [[[0, 5]], [[0, -1]], [[3, 0]]])
def test_a_ridge_graph_refuses_node_ids_outside_its_nodes(ends):
    # the compiled pass indexes its tables by the ids: one out of 0 .. n_nodes - 1 is refused
    # by name before it runs
    with pytest.raises(ValueError, match=r"ends: node ids must lie in 0 \.\. 2"):
        RidgeGraph.of(np.array(ends), np.array([1.0]), 3)
    assert RidgeGraph.of(np.array([[0, 2]]), np.array([1.0]), 3).edges.tolist() == [[0, 2, 0]]
