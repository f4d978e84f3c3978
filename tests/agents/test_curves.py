"""The learning curves of a comparison (``agents.curves``): pooled over seeds and drawn."""

import numpy as np
import pytest

from agents.curves import plot_curves, pool_curves


def test_scripted_reference_lines_are_drawn_above_the_learned_curves(tmp_path, monkeypatch):
    """A learned curve at 1.0 hid the planner's dashed line there: the reference lines now sit
    above the curves, in their own colours, with their values written beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    saved = {}
    real_savefig = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kw):
        saved["fig"] = fig
        return real_savefig(fig, path, *args, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    curves = {"ppo-residual": {"timesteps": [0, 1000, 2000], "iqm": [1.0, 1.0, 1.0],
                               "lo": [1.0] * 3, "hi": [1.0] * 3}}
    assert plot_curves(curves, tmp_path / "c.png", {"fuzzy": 1.0, "apf": 0.25}).stat().st_size > 0
    ax = saved["fig"].axes[0]
    learned = [ln for ln in ax.lines if ln.get_label() == "ppo-residual"][0]
    refs = [ln for ln in ax.lines if ln.get_label().endswith("(scripted)")]
    assert len(refs) == 2 and all(r.get_zorder() > learned.get_zorder() for r in refs)
    assert len({r.get_color() for r in refs} | {learned.get_color()}) == 3
    assert {t.get_text() for t in ax.texts} == {"fuzzy 1.00", "apf 0.25"}
    assert ax.get_ylim()[1] > 1.05  # a line at 1.0 is not on the frame


def test_curves_pool_the_eval_points_every_seed_has():
    runs = [{"label": "ppo", "curve": {"timesteps": [0, 100, 200], "success": [0.0, 0.5, 1.0]}},
            {"label": "ppo", "curve": {"timesteps": [100, 200], "success": [0.25, 0.75]}}]
    c = pool_curves(runs)["ppo"]
    assert c["timesteps"] == [100, 200]
    assert c["per_seed"] == [[0.5, 1.0], [0.25, 0.75]]


def test_curves_pool_every_metric_and_draw_path_ratio_and_time_to_goal(tmp_path):
    runs = [{"label": "ppo+residual",
             "curve": {"timesteps": [0, 100], "success": [1.0, 1.0], "collision": [0.0, 0.0],
                       "spl": [0.8, 0.9], "path_ratio": [1.25, 1.1], "time_to_goal": [80, 70]}},
            {"label": "ppo+residual",
             "curve": {"timesteps": [0, 100], "success": [0.0, 1.0], "collision": [1.0, 0.0],
                       "spl": [0.0, 0.7], "path_ratio": [None, 1.3], "time_to_goal": [None, 90]}}]
    c = pool_curves(runs)["ppo+residual"]
    assert c["iqm"] == [0.5, 1.0]
    assert c["metrics"]["path_ratio"]["iqm"] == [1.25, pytest.approx(1.2)]  # a failure: no ratio
    assert np.isnan(c["metrics"]["time_to_goal"]["per_seed"][1][0])
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    saved = {}
    real = Figure.savefig

    def keep(fig, path, *a, **kw):
        saved["fig"] = fig
        return real(fig, path, *a, **kw)

    Figure.savefig = keep
    try:
        plot_curves({"ppo+residual": c}, tmp_path / "c.png", {"fuzzy": 1.0},
                    {"path_ratio": {"fuzzy": 1.3}, "time_to_goal": {"fuzzy": 95.0}})
    finally:
        Figure.savefig = real
    axes = saved["fig"].axes
    assert len(axes) == 3  # success, path ratio, time to goal
    assert [ax.get_ylabel().split(" (")[0] for ax in axes] == [
        "eval success rate", "path ratio", "time to goal"]
    ratio = [ln for ln in axes[1].lines if ln.get_label() == "ppo+residual"][0]
    assert list(ratio.get_ydata()) == [1.25, pytest.approx(1.2)]
    assert {t.get_text() for t in axes[2].texts} == {"fuzzy 95"}


@pytest.mark.slow
def test_curves_json_holds_the_evaluations_numbers(tmp_path):
    """A SAC residual whose budget ends before ``learning_starts`` makes no gradient step: the
    model at every evaluation point is the final one, so each point's episode is the harness's
    episode of the saved model (the planner's path under a zero residual)."""
    import json

    pytest.importorskip("stable_baselines3")
    from tiny_setup import SMALL_300, TINY

    from agents.caveats import TableWarning
    from agents.evaluate import evaluate
    from agents.train import train

    with pytest.warns(TableWarning, match="no gradient step was made"):
        res = train("sac", "FuzzyNav-v0", tmp_path / "r", on_top="residual", scenario=SMALL_300,
                    timesteps=100, n_envs=1, eval_freq=50, eval_episodes=1,
                    hyperparams={**TINY["sac"], "learning_starts": 1000}, progress_bar=False,
                    tensorboard=False)
    curves = json.loads(open(res["curves"]).read())
    npz = np.load(res["evaluations"])
    assert curves["timesteps"] == npz["timesteps"].tolist() == [0, 50, 100]
    assert curves["success"] == npz["successes"].mean(axis=1).tolist() == [1.0, 1.0, 1.0]
    ev = evaluate([SMALL_300], [f"sb3:{res['model']}"], episodes=1, seed=0, progress=False)
    e = ev["episodes"][0]
    assert e["success"] and e["path_ratio"] > 1.0
    for k, point in enumerate(curves["episodes"]):
        (ep,) = point
        assert ep["success"] and not ep["collision"] and ep["steps"] == e["steps"]
        assert ep["path_length"] == pytest.approx(e["path_length"], rel=1e-9)
        assert ep["optimal_length"] == pytest.approx(e["optimal_length"], rel=1e-9)
        assert curves["path_ratio"][k] == pytest.approx(e["path_ratio"], rel=1e-9)
        assert curves["spl"][k] == pytest.approx(e["spl"], rel=1e-9)
        assert curves["time_to_goal"][k] == e["steps"]
        assert curves["collision"][k] == 0.0
