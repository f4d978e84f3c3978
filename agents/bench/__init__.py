"""Benchmarks behind ``fuzzy-gym bench NAME`` (thin scripts in ``benchmarks/`` call these)."""

from __future__ import annotations

import json
import statistics


def write_json(path: str, payload: dict) -> None:
    """Write a benchmark's figures as JSON to ``path`` (``-``: stdout)."""
    text = json.dumps(payload, indent=2)
    if path == "-":
        print(text)
    else:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")


def timing(steps: int, runs: list[float], **extra) -> dict:
    """Steps/s and us/step of the median of timed ``runs`` (seconds for ``steps`` steps each)."""
    elapsed = float(statistics.median(runs))
    return {"steps": steps, "seconds": elapsed, "steps_per_s": steps / elapsed,
            "us_per_step": 1e6 * elapsed / steps, "runs_steps_per_s": [steps / r for r in runs], **extra}
