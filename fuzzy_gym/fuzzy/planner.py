"""The global fuzzy planner: every part of the paper put together.

>>> import fuzzy_gym
>>> planner = fuzzy_gym.FuzzyPlanner.from_scenario(fuzzy_gym.load_scenario("u_trap"))
>>> planner.velocity([3.0, 10.0]).shape
(2,)
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fuzzy_gym.fuzzy import membership
from fuzzy_gym.fuzzy.control_law import FuzzyParams, center_of_gravity
from fuzzy_gym.fuzzy.graph import (
    BranchIndex,
    CrispGraph,
    build_crisp_graph,
    eq_membership,
    gr_membership,
    tnorm,
)
from fuzzy_gym.fuzzy.rules import (
    attract_direction,
    avoid_direction,
    drift_direction,
    shift_direction,
)
from fuzzy_gym.fuzzy.surfaces import CandidateGrid, SurfaceSet
from fuzzy_gym.scenario import Scenario, ScenarioError, _polygon, load_scenario

__all__ = ["FuzzyPlanner"]

_SIGHT = np.linspace(0.05, 0.95, 8)  # fractions of the way to a rival's nearest point probed for sight
_SIMPLIFY = 0.05  # branch polylines simplified within this fraction of the sample spacing (Rule III lookup)
_TOP = 4  # surfaces per point that compete in eq. 12 (a fifth is below Gr's reach in practice)
_PAIRS = {m: np.triu_indices(m, 1) for m in range(2, _TOP + 3)}  # read-only table of index pairs


def _rank(S: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Column order of each row by decreasing surface value; exact ties (parts sharing a vertex)
    go to the lower surface index, as in the crisp graph, so both name a ridge's surfaces alike."""
    rows = np.arange(len(S))[:, None]
    key = np.where(np.isfinite(S), np.round(S, 9), -np.inf)
    order = np.argsort(ids, axis=1, kind="stable")
    by_value = np.argsort(-key[rows, order], axis=1, kind="stable")
    return order[rows, by_value]


def _behind_line(x: np.ndarray, q: np.ndarray, alpha: np.ndarray, d: np.ndarray) -> np.ndarray:
    """A lower bound on the distance from ``x`` to a convex surface whose nearest point to some
    outside point (at distance ``d > 0``) is ``q`` with outward normal ``alpha``: the surface lies
    behind the line through ``q`` normal to ``alpha``. ``-inf`` (no bound) where ``d <= 0``."""
    lb = np.einsum("ij,ij->i", x - q, alpha)
    return np.where(d > 1e-12, lb, -np.inf)


def _downstream_ends(crisp: CrispGraph) -> tuple[np.ndarray, np.ndarray]:
    """``(B, m, 2)``: the points where each branch's directed pieces end without a piece of the
    same branch going on, ``inf``-padded; and ``(B,)`` the branch the way to the goal takes from
    there (-1: the goal, or none). In practice ``m`` is 1: the two halves of a piece split at
    its middle flow apart, so their (left, right) sides swap and they belong to two branches."""
    P, pb = crisp.pieces, crisp.piece_branch
    n_b = len(crisp.left)
    if len(P) == 0:
        return np.full((n_b, 1, 2), np.inf), np.full(n_b, -1)
    # a piece end is terminal when no piece of its branch starts there
    key = np.round(np.r_[P[:, :2], P[:, 2:]], 7)
    _, node = np.unique(key, axis=0, return_inverse=True)
    node = node.ravel()
    n_node = int(node.max()) + 1
    start_key = pb * n_node + node[: len(P)]
    end_key = pb * n_node + node[len(P):]
    term = np.flatnonzero(~np.isin(end_key, start_key))
    term = term[np.argsort(pb[term], kind="stable")]
    counts = np.bincount(pb[term], minlength=n_b)
    ends = np.full((n_b, max(int(counts.max(initial=0)), 1), 2), np.inf)
    slot = np.arange(len(term)) - np.repeat(np.cumsum(counts) - counts, counts)
    ends[pb[term], slot] = P[term, 2:]
    # the next branch: that of a piece of another branch starting where this one ends (the
    # first terminal end of a branch that flows to both ends)
    first = term[slot == 0]
    nxt = np.full(n_b, -1)
    starts_at = np.full(n_node, -1)
    other = np.arange(len(P))[::-1]  # the lowest piece index wins
    starts_at[node[: len(P)][other]] = other
    cont = starts_at[node[len(P):][first]]
    has = cont >= 0
    nxt[pb[first[has]]] = pb[cont[has]]
    nxt[nxt == np.arange(n_b)] = -1
    return ends, nxt


class FuzzyPlanner:
    """Reference velocity field of eq. 17 over a map of polygon obstacles.

    Surfaces are the convex parts of the obstacles inflated by the robot
    radius, plus the arena walls. The rules are: one Rule I per surface
    (eq. 13), Rule II for the goal (eq. 14), one Rule III per directed branch
    of the crisp graph (eq. 15) and one Rule IV per surface bordering the
    goal's region (eq. 16), combined by centre of gravity (eq. 17).

    Parameters are those of :class:`FuzzyParams`, passed as keywords.
    """

    def __init__(self, obstacles, arena, goal, robot_radius: float, params: FuzzyParams | None = None):
        if params is not None and not isinstance(params, FuzzyParams):
            raise TypeError(f"params: expected a FuzzyParams (or use from_scenario(..., **params)), got {params!r}")
        self.params = params or FuzzyParams()
        self.arena = tuple(float(x) for x in arena)
        if len(self.arena) != 4 or not np.all(np.isfinite(self.arena)) or not (
                self.arena[0] < self.arena[2] and self.arena[1] < self.arena[3]):
            raise ValueError(f"arena: expected finite [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax, "
                             f"got {arena!r}")
        self.goal = np.asarray(goal, dtype=float).reshape(2)
        if not (np.all(np.isfinite(self.goal)) and self.arena[0] <= self.goal[0] <= self.arena[2]
                and self.arena[1] <= self.goal[1] <= self.arena[3]):
            raise ValueError(f"goal: must be a finite point in the arena, got {self.goal.tolist()}")
        self.robot_radius = float(robot_radius)
        if not (np.isfinite(self.robot_radius) and self.robot_radius > 0):
            raise ValueError(f"robot_radius: must be a positive number, got {robot_radius!r}")
        self.obstacles = [np.asarray(_polygon(v, f"obstacles[{i}]"), dtype=float) for i, v in enumerate(obstacles)]
        self.spacing = self.params.spacing or max(self.robot_radius / 2.0, 0.02)
        self._f = membership.triangular if self.params.reference == "triangular" else membership.exponential
        self.surfaces = SurfaceSet.build(self.obstacles, self.arena, self.robot_radius)
        self._widths: tuple[float, float, float] | None = None
        self._rebuild_graph()

    # --- construction -----------------------------------------------------------------------
    @classmethod
    def from_scenario(cls, scenario, **params) -> FuzzyPlanner:
        """A planner for a :class:`Scenario` (or anything :func:`load_scenario` takes)."""
        s: Scenario = load_scenario(scenario)
        return cls(s.obstacles, s.arena, s.goal, s.robot_radius, FuzzyParams(**params))

    def _rebuild_graph(self, added=None) -> None:
        p = self.params
        self.crisp: CrispGraph = build_crisp_graph(
            self.surfaces, self.obstacles, self.arena, self.goal, self.spacing,
            clearance_weight=p.clearance_weight, clearance_scale=p.clearance_scale,
            previous=getattr(self, "crisp", None) if added is not None else None, added=added,
        )
        if self._widths is None:  # fixed at construction: a new obstacle only lowers clearances
            clear = max(self.crisp.max_clearance, 2 * self.spacing)
            self._widths = (
                float(p.sigma),
                1.05 * clear if p.sigma_goal == "auto" else float(p.sigma_goal),
                2.1 * clear if p.edge_width == "auto" else float(p.edge_width),
            )
        sigma, _, width = self._widths
        self.sigma_goal = self._widths[1]
        self._w = p.eq_width / sigma  # Eq widths in units of the generalized surfaces
        self._w_tail = width / sigma
        self._wg = p.gr_width / sigma  # Gr width
        cell = 0.5
        self._surface_grid = CandidateGrid.for_surfaces(
            self.surfaces, self.arena,
            # Rule I acts within sigma; the nearest surface of a free point is at most the largest
            # clearance away (the rivals ranked below it matter only as far as Gr reaches; Rule
            # IV's "goal above all others" sees every surface listed, so the reach is one for all)
            reach=max(sigma, 1.1 * self.crisp.max_clearance + p.gr_width) + self.robot_radius + 1e-6, cell=cell,
        )
        # the crisp edge a point faces lies at most the largest clearance away along its normal
        self._branch_reach = 1.1 * self.crisp.max_clearance + p.gr_width + 2 * self.spacing
        self._branch_ends, self._next_branch = _downstream_ends(self.crisp)
        self._branches = BranchIndex(self.crisp, len(self.surfaces), self.arena, reach=self._branch_reach,
                                     cell=2 * cell, tolerance=_SIMPLIFY * self.spacing)

    @property
    def sigma(self) -> float:
        """Obstacle width of eq. 1 (m)."""
        return self._widths[0]

    @property
    def edge_width(self) -> float:
        """Reach of the tail of Eq (Fig. 7), in metres of surface-distance difference."""
        return self._widths[2]

    def add_obstacle(self, vertices) -> None:
        """Add an obstacle at any time: its Rule I surfaces, the graph and the edge directions.

        The obstacle's convex parts are appended to the surfaces (the others
        are kept, not decomposed again). The Voronoi diagram behind the crisp
        graph is recomputed only near the new obstacle (the rest of it cannot
        change; see ``graph._LocalUpdate``), then the ridges are filtered, the
        graph re-weighted and every edge re-directed by a new Dijkstra from the
        goal: a new obstacle can change the best route anywhere. The result is
        the crisp graph of a planner built with the obstacle; ``sigma`` and the
        edge widths are kept (a new obstacle only lowers clearances).
        """
        try:
            verts = np.asarray(_polygon(vertices, "obstacle"), dtype=float)
        except ScenarioError:
            raise
        self.obstacles.append(verts)
        self.surfaces = self.surfaces.extend(verts, owner=len(self.obstacles) - 1)
        self._rebuild_graph(added=verts)

    # --- the field --------------------------------------------------------------------------
    def _points(self, p) -> np.ndarray:
        """``p`` as ``(n, 2)`` points in the arena (one point ``(2,)`` gives ``(1, 2)``); a wrong
        shape, a non-finite coordinate or a point outside the arena (the field is defined on
        the arena: its walls are obstacles too) is a ``ValueError``."""
        pts = np.asarray(p, dtype=float)
        if pts.size == 0 and pts.ndim <= 2:  # no points: [] or (0, 2)
            return np.zeros((0, 2))
        if not (pts.shape == (2,) or (pts.ndim == 2 and pts.shape[1] == 2)):
            raise ValueError(f"p: expected one point (2,) or points (n, 2), got shape {pts.shape}")
        pts = pts.reshape(-1, 2)
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            raise ValueError(f"p: point {pts[np.argmax(bad)].tolist()} is not finite")
        xmin, ymin, xmax, ymax = self.arena
        out = (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
        if out.any():
            raise ValueError(f"p: point {pts[np.argmax(out)].tolist()} is outside the arena {list(self.arena)}")
        return pts

    def velocity(self, p) -> np.ndarray:
        """Reference velocity of eq. 17 at one point ``(2,)`` or many ``(n, 2)`` (m/s), same shape.

        Points must lie in the arena (``ValueError`` otherwise, as for a wrong shape or a
        non-finite coordinate).
        """
        pts = self._points(p)
        if len(pts) == 0:
            return np.zeros((0, 2))
        v, _ = self._evaluate(pts)
        return v[0] if np.ndim(p) == 1 else v

    def total_weight(self, p) -> np.ndarray:
        """The denominator of eq. 17 (sum of all rule weights) at ``(n, 2)`` points."""
        return self._evaluate(self._points(p))[1]

    def rule_weights(self, p) -> dict[str, np.ndarray]:
        """Per-point summed weight of each rule family (``avoid``, ``drift``, ``goal``, ``shift``)."""
        return self._evaluate(self._points(p), detail=True)[2]

    def obstacle_membership(self, p) -> np.ndarray:
        """Fuzzy obstacle memberships (eqs. 1-2) ``(n, K)`` of every surface at ``(n, 2)`` points."""
        pts = self._points(p)
        K = len(self.surfaces)
        idx = np.tile(np.arange(K), len(pts))
        r, _ = self.surfaces.evaluate(np.repeat(pts, K, axis=0), idx)
        return membership.obstacle_membership(r, self.sigma, self._f).reshape(len(pts), K)

    def goal_membership(self, p) -> np.ndarray:
        """Fuzzy goal membership, eq. 8."""
        d = np.linalg.norm(self._points(p) - self.goal, axis=1)
        return membership.goal_membership(d, self.sigma_goal)

    def _evaluate(self, pts: np.ndarray, detail: bool = False):
        prm = self.params
        sigma, w, wg = self.sigma, self._w, self._wg
        T = tnorm(prm.tnorm)
        sf, rad = self.surfaces, self.robot_radius
        n = len(pts)
        rows = np.arange(n)
        # surfaces near each point, evaluated once: distances r, normals alpha, generalized
        # surfaces S (eq. 5); every later use is a lookup in these (n, C) tables
        cand = self._surface_grid.candidates(pts)  # (n, C)
        C = cand.shape[1]
        pi, ci = np.nonzero(cand >= 0)
        si = cand[pi, ci]
        r, alpha = sf.evaluate(pts[pi], si)
        R = np.full((n, C), np.inf)
        R[pi, ci] = r
        A = np.zeros((n, C, 2))
        A[pi, ci] = alpha
        S = np.full((n, C), -np.inf)
        S[pi, ci] = membership.generalized_surface(r, sigma)

        def lookup(at: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """r and alpha of surfaces ``k`` at points ``pts[at]``, from the tables when listed."""
            hit = cand[at] == k[:, None]
            col = np.argmax(hit, 1)
            r_k, a_k = R[at, col], A[at, col]
            miss = np.flatnonzero(~hit[np.arange(len(at)), col])
            if len(miss):
                r_k[miss], a_k[miss] = sf.evaluate(pts[at[miss]], k[miss])
            return r_k, a_k

        # The surfaces that compete in eq. 12's Gr. A surface is no rival of the nearest one when the
        # midpoint of their two nearest points lies on an obstacle (a shared vertex, a decomposition
        # seam, two stretches of one straight line): no free space separates them there, so the
        # locus of eq. 11 between them is not a path.
        m = min(_TOP + 2, C)
        col = _rank(S, cand)[:, :m]  # (n, m) columns of the top surfaces in the tables
        top_S = S[rows[:, None], col]
        top_id = np.where(np.isfinite(top_S), cand[rows[:, None], col], -1)
        seen_through = np.zeros(0, np.int64)
        if m > 1:
            # nearest point on each top surface
            r_top = R[rows[:, None], col]
            a_top = A[rows[:, None], col]
            q = pts[:, None] - (np.where(np.isfinite(r_top), r_top, 0.0) + rad)[..., None] * a_top
            ci_, cj_ = _PAIRS[m]  # every pair of the top surfaces, i ranked above j
            rr, pp = np.nonzero((top_id[:, ci_] >= 0) & (top_id[:, cj_] >= 0))
            pi_, pj_ = ci_[pp], cj_[pp]
            si_, sj_ = top_id[rr, pi_], top_id[rr, pj_]
            qi, qj = q[rr, pi_], q[rr, pj_]
            q_mid = 0.5 * (qi + qj)
            # ...or when surface j is seen only through surface i (the way from the point to j's
            # nearest point crosses i): a pocket behind a wall is no rival
            # (parts of one concave obstacle: its pocket seen through its own wall)
            own = sf.owner
            same = (own[si_] == own[sj_]) & (own[si_] >= 0)
            # Shortcuts that change no result: a convex surface seen from outside lies behind the
            # line through its nearest point q normal to alpha, so (x - q) . alpha bounds the
            # distance from x to it below; the midpoint is evaluated only when the bounds leave
            # the gap test open, and the sight line only when it reaches behind that line.
            lb_i = _behind_line(q_mid, qi, a_top[rr, pi_], r_top[rr, pi_] + rad)
            lb_j = _behind_line(q_mid, qj, a_top[rr, pj_], r_top[rr, pj_] + rad)
            test = np.flatnonzero(np.minimum(lb_i, lb_j) < 0.5 * self.spacing + 1e-9)
            look = np.flatnonzero(same & (_behind_line(qj, qi, a_top[rr, pi_], r_top[rr, pi_] + rad) < 1e-9))
            p_look = pts[rr[look], None]
            probe = p_look + _SIGHT[None, :, None] * (qj[look][:, None] - p_look)
            # one pass for the midpoints (against both surfaces) and the sight probes
            r_all, _ = sf.evaluate(np.concatenate([q_mid[test], q_mid[test], probe.reshape(-1, 2)]),
                                   np.concatenate([si_[test], sj_[test], np.repeat(si_[look], len(_SIGHT))]))
            npair, nt = len(rr), len(test)
            gap = np.full(npair, np.inf)
            gap[test] = np.minimum(r_all[:nt], r_all[nt:2 * nt]) + rad
            behind = np.zeros(npair, bool)
            behind[look] = (r_all[2 * nt:].reshape(len(look), len(_SIGHT)) + rad < -0.25 * self.spacing).any(1)
            touching = gap < 0.5 * self.spacing
            hide = touching | behind
            seen_through = rr[behind] * len(sf) + sj_[behind]  # (point, surface) keys for Rule III
            top_S[rr[hide], pj_[hide]] = -np.inf
            # Rule I counts one physical stretch of boundary once: a convex part whose nearest
            # point shares no free space with a stronger part of the same obstacle (a seam, a
            # shared vertex) adds no second repulsion (else a concave obstacle pushes twice as
            # hard where two of its parts meet, which can balance the drift and stall the robot)
            merged = np.flatnonzero(touching & same)
            absorbed = np.zeros((n, C), bool)
            absorbed[rr[merged], col[rr[merged], pj_[merged]]] = True
            resort = _rank(top_S, top_id)
            top_S = top_S[rows[:, None], resort]
            col = col[rows[:, None], resort]
            top_id = np.where(np.isfinite(top_S), top_id[rows[:, None], resort], -1)
        top_S, top_id, col = top_S[:, :_TOP], top_id[:, :_TOP], col[:, :_TOP]
        if top_S.shape[1] < _TOP:  # fewer candidates than ranks: pad (np.pad costs ~50 us a call)
            pad = (n, _TOP - top_S.shape[1])
            top_S = np.concatenate([top_S, np.full(pad, -np.inf)], axis=1)
            top_id = np.concatenate([top_id, np.full(pad, -1, dtype=top_id.dtype)], axis=1)
            col = np.concatenate([col, np.zeros(pad, dtype=col.dtype)], axis=1)

        # goal surface (eq. 9) and the goal's region: Goal^G >= every obstacle surface (eq. 11)
        d_goal = np.linalg.norm(pts - self.goal, axis=1)
        # compared with the obstacle surfaces on one scale, so the goal's region is its Voronoi cell
        G = membership.generalized_goal_surface(d_goal, sigma)
        in_goal_region = gr_membership(G - top_S[:, 0], wg)
        n_g = attract_direction(pts, self.goal)
        terms = []

        # Rule I (eq. 13): weight Ob_k (eq. 1/6), direction alpha_k
        ob = membership.obstacle_membership(r, sigma, self._f)
        if m > 1:
            ob = np.where(absorbed[pi, ci], 0.0, ob)
        if prm.gate_goal_region:
            ob = ob * (1.0 - in_goal_region[pi])
        fired = ob > 0
        terms.append((pi[fired], ob[fired], prm.rep, avoid_direction(alpha[fired])))

        # Rule II (eq. 14): the fuzzy goal (eq. 8), within the goal's region
        goal_w = membership.goal_membership(d_goal, self.sigma_goal)
        if prm.gate_goal_region:
            goal_w = T(goal_w, in_goal_region)
        terms.append((rows, goal_w, prm.v_att, n_g))

        # Rule IV (eq. 16): edges between the goal and the top surfaces
        for j in range(3):
            s_k = top_S[:, j]
            s_oth = top_S[:, 1] if j == 0 else top_S[:, 0]
            mu = T(T(eq_membership(G - s_k, w, self._w_tail, prm.eq_tail), gr_membership(G - s_oth, wg)),
                   gr_membership(s_k - s_oth, wg))
            fired = np.flatnonzero((top_id[:, j] >= 0) & (mu > 0))
            if len(fired):
                a_k = A[fired, col[fired, j]]
                terms.append((fired, mu[fired], prm.v_att, shift_direction(n_g[fired], a_k, sigma, sigma)))

        # Rule III (eq. 15): directed branches of the crisp graph near each point. Candidates: the
        # crisp edges bounding the region of the point's nearest surface (the point lies in that
        # surface's Voronoi cell, whose border is made of its crisp edges).
        drift_w = np.zeros(n)
        bp, br, dist = self._branches.query(pts, top_id[:, 0])
        # Near a junction of three or more cells the way out can be the crisp edge between two
        # surfaces that are both almost as near as the nearest one (eq. 12: Gr > 0 for both) but
        # not the nearest itself; the edges bounding the nearest one's cell may all lead into the
        # junction and hold the point there. Such an edge is a candidate too, within gr_width of
        # the point and where the point is not beyond its downstream end (there eq. 15 leads on,
        # away from the junction).
        close = (top_id >= 0) & (top_S >= top_S[:, :1] - wg)
        close[:, 0] = False
        jp, jr = np.nonzero(close & (close.sum(axis=1) >= 2)[:, None])
        if len(jp):
            ep, eb, ed = self._branches.query(pts[jp], top_id[jp, jr])
            ep, ej = jp[ep], top_id[jp[ep], jr[ep]]
            other = np.where(self.crisp.left[eb] == ej, self.crisp.right[eb], self.crisp.left[eb])
            d_end = np.sqrt(((pts[ep][:, None] - self._branch_ends[eb]) ** 2).sum(axis=2)).min(axis=1)
            take = ((close[ep] & (top_id[ep] == other[:, None])).any(axis=1) & (ed <= prm.gr_width)
                    & (ed < d_end - _SIMPLIFY * self.spacing))
            bp, br, dist = np.r_[bp, ep[take]], np.r_[br, eb[take]], np.r_[dist, ed[take]]
        near = dist <= self._branch_reach
        K = len(sf)
        if len(seen_through):
            # an edge with a surface seen only through another one (a pocket behind a wall, as in
            # the ranking above) is no passage from here
            near &= ~(np.isin(bp * K + self.crisp.left[br], seen_through)
                      | np.isin(bp * K + self.crisp.right[br], seen_through))
        bp, br, dist = bp[near], br[near], dist[near]
        if len(bp):
            L, Rs = self.crisp.left[br], self.crisp.right[br]
            pair = np.minimum(L, Rs) * K + np.maximum(L, Rs)
            o = np.lexsort((dist, bp * (K * K) + pair))  # by point, surface pair, distance
            bp, br, L, Rs, pair, dist = bp[o], br[o], L[o], Rs[o], pair[o], dist[o]
            first = np.concatenate(([True], (bp[1:] != bp[:-1]) | (pair[1:] != pair[:-1])))
            bp, br, L, Rs, dist = bp[first], br[first], L[first], Rs[first], dist[first]
            nb = len(bp)
            r_lr, a_lr = lookup(np.concatenate([bp, bp]), np.concatenate([L, Rs]))
            rl, al, rr_, ar = r_lr[:nb], a_lr[:nb], r_lr[nb:], a_lr[nb:]
            sl = membership.generalized_surface(rl, sigma)
            sr = membership.generalized_surface(rr_, sigma)
            # a passage only where free space separates the two surfaces: the midpoint of their
            # nearest points lies off both (on a decomposition seam, at a shared vertex or between
            # two stretches of one straight line it lies on an obstacle: the locus there is no path)
            q_l, q_r = pts[bp] - (rl + rad)[:, None] * al, pts[bp] - (rr_ + rad)[:, None] * ar
            q_mid = 0.5 * (q_l + q_r)
            # evaluated only where the bounds of the shortcut above leave the gap below 0.5 rad
            lb = np.minimum(_behind_line(q_mid, q_l, al, rl + rad), _behind_line(q_mid, q_r, ar, rr_ + rad))
            test = np.flatnonzero(lb < 0.5 * rad + 1e-9)
            r_mid, _ = sf.evaluate(np.concatenate([q_mid[test], q_mid[test]]), np.concatenate([L[test], Rs[test]]))
            gap = np.full(len(bp), np.inf)
            gap[test] = np.minimum(r_mid[:len(test)], r_mid[len(test):]) + rad
            # eq. 12: Eq of the two surfaces at the point, in the goal's region faded out (Rules II/IV
            # lead there); its Gr part ("both above the others") is measured along the crisp graph:
            # the nearest edge that passes the tests above has Gr = 1, others fade within gr_width
            mu = T(T(eq_membership(sl - sr, w, self._w_tail, prm.eq_tail), np.minimum(np.maximum(gap / (0.5 * rad), 0.0), 1.0)),
                   1.0 - in_goal_region[bp])
            d_min = np.full(n, np.inf)
            np.minimum.at(d_min, bp[mu > 0], dist[mu > 0])
            mu = T(mu, gr_membership(-(dist - d_min[bp]), prm.gr_width))
            n_ij = drift_direction(al, ar, sigma)
            fired = (mu > 0) & (np.einsum("ij,ij->i", n_ij, n_ij) > 0.25)  # eq. 15 undefined where alpha_i = alpha_j
            n_ij = n_ij[fired]
            bpf, muf, brf = bp[fired], mu[fired], br[fired]
            # Two edges that lead head-on into one junction (the point lies between them, in the
            # cell of the surface they share) hand over to the junction's outgoing edge: their own
            # eq. 15 directions there run across the way to the junction and cancel along it.
            # Drifts are grouped by the edge they lead into; a group whose members oppose its
            # strongest one is replaced by one drift along that edge, of the strongest's weight.
            # (Grouped by the next edge, not by the junction: two edges that join it at different
            # nodes count too; if that edge is itself a candidate here, it is kept as well.)
            nxt = self._next_branch[brf]
            g = np.lexsort((brf, -np.round(muf, 9), nxt, bpf))  # strongest first in each group
            new_g = np.ones(len(g), bool)
            new_g[1:] = (bpf[g][1:] != bpf[g][:-1]) | (nxt[g][1:] != nxt[g][:-1])
            head = g[np.flatnonzero(new_g)][np.cumsum(new_g) - 1]  # each member's strongest, in g order
            head_of = np.empty_like(g)
            head_of[g] = head
            clash = (nxt >= 0) & (np.einsum("ij,ij->i", n_ij, n_ij[head_of]) < -0.5)
            if clash.any():
                hd = np.unique(head_of[clash])  # the strongest drift of each clashing group
                hp, exit_b = bpf[hd], nxt[hd]
                _, a_x = lookup(np.r_[hp, hp], np.r_[self.crisp.left[exit_b], self.crisp.right[exit_b]])
                n_exit = drift_direction(a_x[: len(hd)], a_x[len(hd):], sigma)
                ok = np.einsum("ij,ij->i", n_exit, n_exit) > 0.25
                hd, exit_b, n_exit = hd[ok], exit_b[ok], n_exit[ok]
                gone = np.isin(head_of, hd)  # the whole group, replaced by its exit drift
                brf = np.r_[brf[~gone], exit_b]
                bpf, muf, n_ij = np.r_[bpf[~gone], bpf[hd]], np.r_[muf[~gone], muf[hd]], np.r_[n_ij[~gone], n_exit]
            # A drift that opposes the point's strongest one is dropped (ties go to the lower branch
            # index). Where two routes round an obstacle cost the same, the point lies on a saddle of
            # the field; blended, the two drifts cancel along the mirror line and hold the robot on it.
            o = np.lexsort((brf, -np.round(muf, 9), bpf))  # near-ties (mirror maps) by branch index
            lead = np.full(n, -1)
            lead[bpf[o][::-1]] = o[::-1]  # the first of each point's run in o: its strongest drift
            cos_lead = np.einsum("ij,ij->i", n_ij, n_ij[lead[bpf]])
            # perpendicular ones are dropped too, except the edge the strongest one leads into (its
            # continuation past the junction ahead: at a 45-degree junction it is perpendicular)
            agree = (cos_lead > 1e-9) | ((brf == self._next_branch[brf[lead[bpf]]]) & (cos_lead > -0.5))
            bpf, muf, n_ij = bpf[agree], muf[agree], n_ij[agree]
            terms.append((bpf, muf, prm.drift, n_ij))
            drift_w = np.bincount(bpf, muf, minlength=n)

        v, den = center_of_gravity(n, terms)
        # Rule I's rationale, enforced: close to the two nearest surfaces the velocity keeps no part
        # that points into them. Off a ridge, eq. 15's level curves can bend into a near obstacle, and
        # several weaker repulsions can add up to more than the nearest one's; within a contact band
        # of a quarter of sigma the inward part is removed progressively, all of it at contact.
        for j in reversed(range(min(2, top_id.shape[1]))):  # the nearest last: it is exact at contact
            ok = np.flatnonzero(top_id[:, j] >= 0)
            r_j, a_j = R[ok, col[ok, j]], A[ok, col[ok, j]]
            inward = np.minimum(np.einsum("ij,ij->i", v[ok], a_j), 0.0)
            v[ok] -= (np.minimum(np.maximum(1.0 - r_j / (0.25 * sigma), 0.0), 1.0) * inward)[:, None] * a_j
        # Section 4.4: all speeds converge to zero at the goal
        v *= np.minimum(1.0, d_goal / prm.slow_radius)[:, None]
        if not detail:
            return v, den
        weights = {
            "avoid": np.bincount(terms[0][0], terms[0][1], minlength=n),
            "goal": goal_w,
            "drift": drift_w,
        }
        weights["shift"] = den - weights["avoid"] - weights["goal"] - weights["drift"]
        return v, den, weights

    def replace(self, **params) -> FuzzyPlanner:
        """A planner over the same map with some parameters changed."""
        return FuzzyPlanner(self.obstacles, self.arena, self.goal, self.robot_radius,
                            dataclasses.replace(self.params, **params))
