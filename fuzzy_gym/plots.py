"""Figures of the paper's constructions, drawn from a :class:`FuzzyPlanner`.

=============================  ==============================================================
:func:`plot_polygon_membership` Fig. 2: FMF (eq. 2, triangular f of eq. 4) of one polygon
:func:`plot_membership`         Figs. 2/5: max fuzzy obstacle membership and the fuzzy goal
:func:`plot_surfaces`           Fig. 5: upper envelope of the generalized surfaces (eqs. 5, 9)
:func:`plot_graph`              Figs. 6/8: crisp graph (directed to the goal) over the fuzzy
                                edge membership (eq. 12, summed over edges)
:func:`plot_field`              Fig. 9 style: streamlines of the reference velocity (eq. 17)
=============================  ==============================================================

Every function takes a scenario (name, path, dict or :class:`Scenario`) or a
ready planner (then ``scenario=`` may add the start and the name), an
optional matplotlib ``ax`` to draw into and ``path=`` to save a PNG, and
returns the Figure. Nothing touches pyplot: figures are
plain :class:`matplotlib.figure.Figure` objects on an Agg canvas, so importing
this module (or calling it in a headless process) changes no global state.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import shapely

from fuzzy_gym.fuzzy import FuzzyPlanner
from fuzzy_gym.fuzzy.membership import (
    generalized_goal_surface,
    generalized_surface,
    obstacle_membership,
)
from fuzzy_gym.scenario import load_scenario

__all__ = [
    "plot_membership",
    "plot_surfaces",
    "plot_graph",
    "plot_field",
    "plot_polygon_membership",
    "draw_map",
    "draw_grid",
    "new_figure",
    "save",
]

PAPER_POLYGON = ((3, 2), (5, 4), (6, 3), (4, 2))


# --- helpers -------------------------------------------------------------------------------


def _label(ax, text: str, xy) -> None:
    """A bold letter beside a marker (start, goal), on a white box."""
    ax.annotate(text, xy, xytext=(6, 6), textcoords="offset points", fontsize=10,
                weight="bold", zorder=7,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


def new_figure(figsize=(6.4, 6.0)):
    """A pyplot-free Figure on an Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # matplotlib: loaded only to draw
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _axes(ax, figsize=(6.4, 6.0)):
    if ax is not None:
        return ax.figure, ax
    fig = new_figure(figsize)
    return fig, fig.add_subplot(1, 1, 1)


def save(fig, path: str | os.PathLike | None, dpi: int = 110) -> None:
    """Save ``fig`` as a PNG at ``path`` (no-op for ``None``)."""
    if path is not None:
        fig.savefig(os.fspath(path), dpi=dpi, bbox_inches="tight")


def _resolve(scenario_or_planner, scenario=None) -> tuple[Any, Any]:
    """``(scenario or None, planner)`` from a scenario-like object or a planner.

    With a planner, ``scenario`` (optional) supplies the start and the name.
    """
    if isinstance(scenario_or_planner, FuzzyPlanner):
        return (None if scenario is None else load_scenario(scenario)), scenario_or_planner
    s = load_scenario(scenario_or_planner)
    return s, FuzzyPlanner.from_scenario(s)


def _grid(arena, resolution: int):
    x0, y0, x1, y1 = arena
    step = max(x1 - x0, y1 - y0) / resolution
    xs = np.arange(x0 + step / 2, x1, step)
    ys = np.arange(y0 + step / 2, y1, step)
    X, Y = np.meshgrid(xs, ys)
    return xs, ys, np.c_[X.ravel(), Y.ravel()]


def draw_map(
    ax,
    planner,
    scenario=None,
    *,
    obstacle_color="0.45",
    edge_color="k",
    goal_color="tab:green",
    start=True,
    title=None,
) -> None:
    """Arena border, obstacles, the goal (with its tolerance) and the start; equal aspect. A
    scenario traced from an occupancy grid has the grid drawn under its polygons."""
    from matplotlib.patches import Circle  # matplotlib: loaded only to draw
    from matplotlib.patches import Polygon as MplPolygon

    x0, y0, x1, y1 = planner.arena
    ax.add_patch(
        MplPolygon(
            [(x0, y0), (x1, y0), (x1, y1), (x0, y1)],
            closed=True,
            fill=False,
            lw=2,
            ec=edge_color,
            zorder=4,
        )
    )
    grid = getattr(scenario, "map", None)
    if grid is not None:
        draw_grid(ax, grid)
    for o in planner.obstacles:
        ax.add_patch(
            MplPolygon(
                np.asarray(o), closed=True, fc=obstacle_color, ec=edge_color, lw=0.8, zorder=4,
                alpha=0.6 if grid is not None else None,
            )
        )
    tol = scenario.goal_tolerance if scenario is not None else 0.3
    ax.add_patch(
        Circle(tuple(planner.goal), max(tol, 0.2), fc=goal_color, ec="k", lw=0.8, zorder=6)
    )
    _label(ax, "G", tuple(planner.goal))
    if start and scenario is not None:
        sx, sy = scenario.start[:2]
        ax.plot(sx, sy, "o", ms=7, mfc="white", mec="k", zorder=6)
        _label(ax, "S", (sx, sy))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)


def draw_grid(ax, grid, zorder: float = 1) -> None:
    """The occupancy grid of a scenario's ``map`` (a :class:`~fuzzy_gym.scenario.MapSource`, or
    an :class:`~fuzzy_gym.occupancy.OccupancyMap`) as an image under the polygons: free cells
    white, occupied dark, unknown grey."""
    from fuzzy_gym.occupancy import OccupancyMap, grid_image

    occ = grid if isinstance(grid, OccupancyMap) else grid.load()
    x0, y0, x1, y1 = occ.extent
    ax.imshow(grid_image(occ), origin="upper", extent=(x0, x1, y0, y1),
              interpolation="nearest", zorder=zorder)


def _image(ax, field, xs, ys, **kw):
    step = xs[1] - xs[0] if len(xs) > 1 else 1.0
    extent = (xs[0] - step / 2, xs[-1] + step / 2, ys[0] - step / 2, ys[-1] + step / 2)
    return ax.imshow(field, origin="lower", extent=extent, interpolation="nearest", **kw)


def _colorbar(fig, mappable, ax, label, **kw):
    cb = fig.colorbar(mappable, ax=ax, fraction=0.046, pad=0.03, **kw)
    cb.set_label(label)
    return cb


# --- the figures ---------------------------------------------------------------------------


def plot_membership(
    scenario_or_planner, ax=None, *, path=None, scenario=None, resolution: int = 200
):
    """Max over all surfaces of the fuzzy obstacle membership (eqs. 1-2) and the fuzzy goal (eq. 8).

    The image is ``max(max_k Ob_k, Goal)``; the goal's cone is also outlined
    by dashed contours, so it reads apart from the obstacles.
    """
    scenario, planner = _resolve(scenario_or_planner, scenario)
    fig, ax = _axes(ax)
    xs, ys, pts = _grid(planner.arena, resolution)
    ob = planner.obstacle_membership(pts).max(axis=1).reshape(len(ys), len(xs))
    goal = planner.goal_membership(pts).reshape(len(ys), len(xs))
    im = _image(ax, np.maximum(ob, goal), xs, ys, cmap="viridis", vmin=0, vmax=1)
    ax.contour(xs, ys, goal, levels=[0.25, 0.5, 0.75], colors="w", linestyles="--", linewidths=0.8)
    draw_map(
        ax,
        planner,
        scenario,
        obstacle_color="none",
        edge_color="w",
        title=f"Fuzzy obstacles and goal: {_name(scenario)} (σ = {planner.sigma:g} m)",
    )
    _colorbar(fig, im, ax, r"membership  $\max(Ob_k,\ Goal)$")
    save(fig, path)
    return fig


def _surface_envelope(planner, pts):
    """``(envelope, label)``: max of the generalized surfaces (eq. 5, eq. 9) and who attains it.

    The label is the obstacle index for a convex part (parts of one obstacle
    share it), ``1000 + k`` for wall ``k`` and ``-1`` for the goal.
    """
    K = len(planner.surfaces)
    idx = np.tile(np.arange(K), len(pts))
    r, _ = planner.surfaces.evaluate(np.repeat(pts, K, axis=0), idx)
    S = generalized_surface(r, planner.sigma).reshape(len(pts), K)
    G = generalized_goal_surface(np.linalg.norm(pts - planner.goal, axis=1), planner.sigma)
    k = np.argmax(S, axis=1)
    top = S[np.arange(len(pts)), k]
    owner = planner.surfaces.owner
    label = np.where(owner[k] >= 0, owner[k], 1000 + k)
    label = np.where(G >= top, -1, label)
    return np.maximum(top, G), label


def plot_surfaces(scenario_or_planner, ax=None, *, path=None, scenario=None, resolution: int = 200):
    """Upper view of the generalized obstacle and goal surfaces (Fig. 5).

    Colour and contours: ``max(max_k Ob^G_k, Goal^G)`` (eqs. 5 and 9, one
    ``σ``). Black lines: where the top surface changes, i.e. the crisp edges
    of eq. 11 (seams between convex parts of one obstacle are not edges).
    """
    scenario, planner = _resolve(scenario_or_planner, scenario)
    fig, ax = _axes(ax)
    xs, ys, pts = _grid(planner.arena, resolution)
    env, label = _surface_envelope(planner, pts)
    env = env.reshape(len(ys), len(xs))
    label = label.reshape(len(ys), len(xs))
    lo = float(np.floor(env.min() * 2) / 2)
    levels = np.arange(lo, 1.0001, 0.25)
    cs = ax.contourf(xs, ys, env, levels=levels, cmap="terrain")
    ax.contour(xs, ys, env, levels=levels, colors="k", linewidths=0.3, alpha=0.5)
    edge = np.zeros_like(label, dtype=bool)
    edge[1:, :] |= label[1:, :] != label[:-1, :]
    edge[:, 1:] |= label[:, 1:] != label[:, :-1]
    _image(
        ax,
        np.ma.masked_where(~edge, edge.astype(float)),
        xs,
        ys,
        cmap="gray_r",
        vmin=0,
        vmax=1,
        zorder=3,
    )
    draw_map(ax, planner, scenario, title=f"Generalized surfaces: {_name(scenario)}")
    _colorbar(fig, cs, ax, r"$\max(Ob^G_k,\ Goal^G)$  (eqs. 5, 9)")
    save(fig, path)
    return fig


def _spread(points: np.ndarray, min_dist: float) -> np.ndarray:
    """Indices of a greedy subset of ``points`` at least ``min_dist`` apart."""
    keep: list[int] = []
    for i, p in enumerate(points):
        if not keep or np.min(np.linalg.norm(points[keep] - p, axis=1)) >= min_dist:
            keep.append(i)
    return np.asarray(keep, dtype=int)


def plot_graph(
    scenario_or_planner,
    ax=None,
    *,
    path=None,
    scenario=None,
    resolution: int = 140,
    arrow_spacing: float | None = None,
    include_goal_edges: bool = True,
):
    """The directed crisp graph over the fuzzy graph (Figs. 6 and 8).

    Background: the fuzzy edge memberships (eq. 12) summed over the edges,
    ``rule_weights(...)["drift"]`` (Rule III), plus the goal's edges
    ``["shift"]`` (Rule IV) unless ``include_goal_edges=False`` (sums exceed 1
    where edges overlap, at the graph's nodes). Red lines: the crisp ridge pieces;
    arrows (at most one per ``arrow_spacing`` metres) point along them towards
    the goal.
    """
    from matplotlib.collections import LineCollection  # matplotlib: loaded only to draw

    scenario, planner = _resolve(scenario_or_planner, scenario)
    fig, ax = _axes(ax)
    xs, ys, pts = _grid(planner.arena, resolution)
    w = planner.rule_weights(pts)
    edges = w["drift"] + (w["shift"] if include_goal_edges else 0.0)
    edges = np.clip(edges.reshape(len(ys), len(xs)), 0.0, None)
    im = _image(ax, edges, xs, ys, cmap="YlGnBu", vmin=0, vmax=max(1.0, float(edges.max())))
    pieces = np.asarray(planner.crisp.pieces, dtype=float).reshape(-1, 4)
    if len(pieces):
        ax.add_collection(
            LineCollection(pieces.reshape(-1, 2, 2), colors="tab:red", linewidths=1.2, zorder=5)
        )
        x0, y0, x1, y1 = planner.arena
        spacing = arrow_spacing or max(x1 - x0, y1 - y0) / 16
        d = pieces[:, 2:] - pieces[:, :2]
        ln = np.linalg.norm(d, axis=1)
        ok = ln > 1e-9
        mid = 0.5 * (pieces[:, :2] + pieces[:, 2:])
        sel = np.flatnonzero(ok)[_spread(mid[ok], spacing)]
        u = d[sel] / ln[sel, None]
        ax.quiver(
            mid[sel, 0],
            mid[sel, 1],
            u[:, 0],
            u[:, 1],
            color="tab:red",
            angles="xy",
            scale_units="xy",
            scale=1 / (0.45 * spacing),
            width=0.006,
            headwidth=4,
            headlength=4.5,
            headaxislength=4,
            pivot="middle",
            zorder=6,
        )
    draw_map(
        ax, planner, scenario, title=f"Fuzzy graph and directed crisp graph: {_name(scenario)}"
    )
    label = r"$\sum Edge_{ij} + \sum Edge_{gk}$" if include_goal_edges else r"$\sum Edge_{ij}$"
    _colorbar(fig, im, ax, f"fuzzy edges (eq. 12): {label}")
    save(fig, path)
    return fig


def plot_field(
    scenario_or_planner,
    ax=None,
    *,
    path=None,
    scenario=None,
    resolution: int = 90,
    kind: str = "stream",
):
    """The reference velocity of eq. 17: streamlines (``kind="stream"``) or unit arrows ("quiver").

    Colour is the speed ``|V|``; obstacle interiors are masked.
    """
    scenario, planner = _resolve(scenario_or_planner, scenario)
    fig, ax = _axes(ax)
    xs, ys, pts = _grid(planner.arena, resolution)
    v = planner.velocity(pts)
    speed = np.linalg.norm(v, axis=1)
    u = np.divide(v, speed[:, None], out=np.zeros_like(v), where=speed[:, None] > 1e-12)
    blocked = np.zeros(len(pts), dtype=bool)
    if planner.obstacles:
        polys = shapely.union_all([shapely.Polygon(o) for o in planner.obstacles])
        blocked = shapely.contains_xy(polys, pts[:, 0], pts[:, 1])
    shape = (len(ys), len(xs))
    U = np.ma.masked_where(blocked, u[:, 0]).reshape(shape)
    V = np.ma.masked_where(blocked, u[:, 1]).reshape(shape)
    C = np.ma.masked_where(blocked, speed).reshape(shape)
    if kind == "stream":
        sp = ax.streamplot(
            xs, ys, U, V, color=C, cmap="plasma", density=1.6, linewidth=0.8, arrowsize=0.8
        )
        mappable = sp.lines
    elif kind == "quiver":
        step = max(1, resolution // 30)
        sl = (slice(None, None, step), slice(None, None, step))
        mappable = ax.quiver(
            xs[::step],
            ys[::step],
            U[sl],
            V[sl],
            C[sl],
            cmap="plasma",
            angles="xy",
            pivot="middle",
            scale=40,
            width=0.003,
        )
    else:
        raise ValueError(f"kind: expected 'stream' or 'quiver', got {kind!r}")
    draw_map(ax, planner, scenario, title=f"Reference velocity field (eq. 17): {_name(scenario)}")
    _colorbar(fig, mappable, ax, "|V| (m/s)")
    save(fig, path)
    return fig


def polygon_membership(vertices, sigma: float, x, y) -> np.ndarray:
    """Eq. 2 with the triangular f of eq. 4 at points ``(x, y)``: 1 inside, ``f(r / σ)`` outside."""
    poly = shapely.Polygon(vertices)
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    r = shapely.distance(poly, shapely.points(x.ravel(), y.ravel()))  # 0 inside
    return obstacle_membership(r, sigma).reshape(x.shape)


def plot_polygon_membership(
    vertices=PAPER_POLYGON, sigma: float = 1.0, *, path=None, resolution: int = 120
):
    """Fig. 2: the FMF of the polygon (3,2), (5,4), (6,3), (4,2) with the triangular f (eq. 4).

    Left: the surface in 3D; right: its top view with the polygon outlined.
    Distances come from shapely (no robot-radius inflation: the paper's example).
    """
    from matplotlib.patches import Polygon as MplPolygon  # matplotlib: loaded only to draw

    verts = np.asarray(vertices, dtype=float)
    (xmin, ymin), (xmax, ymax) = verts.min(0) - 2 * sigma, verts.max(0) + 2 * sigma
    xs = np.linspace(xmin, xmax, resolution)
    ys = np.linspace(ymin, ymax, max(2, int(resolution * (ymax - ymin) / (xmax - xmin))))
    X, Y = np.meshgrid(xs, ys)
    M = polygon_membership(verts, sigma, X, Y)
    fig = new_figure((11.5, 4.8))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot_surface(
        X, Y, M, cmap="viridis", rstride=2, cstride=2, linewidth=0, antialiased=True, vmin=0, vmax=1
    )
    closed = np.vstack([verts, verts[:1]])
    ax3.plot(closed[:, 0], closed[:, 1], np.ones(len(closed)), "k-", lw=1.2)
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlim(0, 1.05)
    ax3.set_box_aspect((xmax - xmin, ymax - ymin, 0.4 * (xmax - xmin)))
    ax3.view_init(elev=32, azim=-60)
    ax3.set_title(r"FMF $\mu_{Ob}(x, y)$ of the polygon (eq. 2, triangular f)")
    ax = fig.add_subplot(1, 2, 2)
    fig.subplots_adjust(wspace=0.25)
    im = ax.imshow(
        M, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap="viridis", vmin=0, vmax=1
    )
    ax.contour(xs, ys, M, levels=[0.25, 0.5, 0.75], colors="w", linewidths=0.7)
    ax.add_patch(MplPolygon(verts, closed=True, fill=False, ec="k", lw=1.5))
    for vx, vy in verts:
        ax.annotate(
            f"({vx:g},{vy:g})",
            (vx, vy),
            fontsize=8,
            ha="center",
            xytext=(0, 6 if vy >= verts[:, 1].mean() else -12),
            textcoords="offset points",
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"top view (σ = {sigma:g})")
    _colorbar(fig, im, ax, r"$\mu_{Ob}$")
    save(fig, path)
    return fig


def _name(scenario) -> str:
    return scenario.name if scenario is not None else "planner"
