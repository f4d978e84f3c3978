"""Figures (fuzzy_gym.plots), ``fuzzy-gym plot`` and ``fuzzy-gym reproduce``."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest
import yaml

from agents.cli import main
from fuzzy_gym import plots

SMALL = {
    "name": "small",
    "arena": [0, 0, 8, 6],
    "robot": {"radius": 0.2, "start": [1.0, 3.0, 0.0]},
    "goal": [7.0, 3.0],
    "obstacles": [[[3, 2], [5, 2], [5, 4.5], [4.6, 4.5], [4.6, 2.4], [3, 2.4]]],  # concave L
    "max_steps": 600,
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _is_png(path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == PNG_MAGIC


@pytest.fixture(scope="module")
def planner():
    import fuzzy_gym

    return fuzzy_gym.FuzzyPlanner.from_scenario(SMALL)


@pytest.mark.parametrize(
    "fn", [plots.plot_membership, plots.plot_surfaces, plots.plot_graph, plots.plot_field]
)
def test_map_plots_write_png(fn, planner, tmp_path):
    out = tmp_path / f"{fn.__name__}.png"
    fig = fn(planner, scenario=SMALL, path=out, resolution=40)
    assert _is_png(out)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0  # equal aspect
    assert ax.get_xlim() == (0.0, 8.0) and ax.get_ylim() == (0.0, 6.0)
    assert "small" in ax.get_title()


def test_plot_from_scenario_and_into_given_axes(tmp_path):
    fig = plots.new_figure((8, 4))
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    assert plots.plot_membership(SMALL, ax=ax1, resolution=30) is fig
    plots.plot_field(SMALL, ax=ax2, resolution=30, kind="quiver")
    plots.save(fig, tmp_path / "both.png")
    assert _is_png(tmp_path / "both.png")
    with pytest.raises(ValueError, match="kind"):
        plots.plot_field(SMALL, resolution=20, kind="arrows")


def test_polygon_membership_fig2(tmp_path):
    import numpy as np

    m = plots.polygon_membership(
        plots.PAPER_POLYGON, 1.0, [4.5, 4.0, 2.5, 0.0], [3.0, 1.5, 2.0, 0.0]
    )
    assert np.allclose(
        m, [1.0, 0.5, 0.5, 0.0]
    )  # inside; 0.5 m below (4,2); 0.5 m left of (3,2); far
    out = tmp_path / "fig2.png"
    fig = plots.plot_polygon_membership(path=out, resolution=40)
    assert _is_png(out)
    assert len(fig.axes) >= 2


def test_plot_trajectories_shared_map(tmp_path):
    from agents.plots import plot_trajectories

    other = dict(SMALL, name="small_b", robot={"radius": 0.2, "start": [1.0, 1.0, 0.0]})
    out = tmp_path / "traj.png"
    fig = plot_trajectories([SMALL, other], ["oracle"], path=out)
    assert _is_png(out)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert len(labels) == 2 and all(lbl.startswith("oracle from S") for lbl in labels)
    moved = dict(SMALL, name="moved", goal=[7.0, 1.0])
    with pytest.raises(ValueError, match="share the map"):
        plot_trajectories([SMALL, moved], ["oracle"])


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("error: ")
    return err[0]


def test_cli_plot_bad_scenario_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\narena: [0, 0, 10]\n")
    assert (
        main(["plot", "membership", "--scenario", str(bad), "--out", str(tmp_path / "m.png")]) == 2
    )
    _one_error_line(capsys)
    missing = ["plot", "field", "--scenario", "no_such_map", "--out", str(tmp_path / "f.png")]
    assert main(missing) == 2
    _one_error_line(capsys)
    assert not (tmp_path / "m.png").exists() and not (tmp_path / "f.png").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["plot", "nonsense", "--scenario", "default", "--out", "x.png"],
        ["plot", "field", "--out", "x.png"],
        ["plot", "field", "--scenario", "default", "--out", "x.jpg"],
        ["plot", "field", "--scenario", "default", "--out", "/no/such/dir/x.png"],
        ["plot", "trajectories", "--scenario", "default", "--agent", "nobody", "--out", "x.png"],
        ["plot", "field", "--scenario", "default", "--agent", "apf", "--out", "x.png"],
    ],
)
def test_cli_plot_usage_errors(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    _one_error_line(capsys)
    assert not (tmp_path / "x.png").exists()


def test_cli_plot_writes_png(tmp_path, capsys):
    scen = tmp_path / "small.yaml"
    scen.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "traj.png"
    argv = [
        "plot",
        "trajectories",
        "--scenario",
        str(scen),
        "--agent",
        "oracle",
        "--agent",
        "fuzzy",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    assert _is_png(out)
    out = tmp_path / "surf.png"
    assert main(["plot", "surfaces", "--scenario", str(scen), "--out", str(out)]) == 0
    assert _is_png(out)


@pytest.mark.slow
def test_reproduce_writes_everything(tmp_path, capsys):
    out = tmp_path / "docs"
    assert main(["reproduce", str(out), "--no-progress"]) == 0
    for name in (
        "fig2_membership.png",
        "fig5_surfaces.png",
        "fig8_fuzzy_graph.png",
        "fig9_trajectories.png",
        "field_u_trap.png",
    ):
        assert _is_png(out / name), name
    md = (out / "results.md").read_text()
    for word in ("fuzzy", "apf", "oracle", "indoor", "fig9_s1", "u_trap", "goal_in_pocket"):
        assert word in md
    rows = [
        line
        for line in md.splitlines()
        if line.startswith("| paper |") or line.startswith("| traps |")
    ]
    assert len(rows) == 7 + 6  # 7 scenarios, 2 suites x 3 agents


def test_reproduce_refuses_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", str(f)]) == 2
    _one_error_line(capsys)
