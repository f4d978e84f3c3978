"""The large-map benchmark: each case in a fresh process, its library ``run``."""

from __future__ import annotations

from agents.bench import limits as bench_limits


def test_bench_limits_case_runs_in_its_own_process():
    lines = []
    data = bench_limits.run(cases=["planner, empty 1 km x 1 km arena"], log=lines.append)
    (r,) = data["cases"]
    assert r["name"] == "planner, empty 1 km x 1 km arena"
    assert r["refused"].startswith("arena: 1,000,000 m^2")
    assert r["peak_rss_mb"] > 50 and r["seconds"] >= 0
    assert data["cores"] >= 1 and lines[-1].startswith(r["name"]) and "refused=arena" in lines[-1]
