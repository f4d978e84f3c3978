"""Benchmarks behind ``fuzzy-gym bench NAME`` (:mod:`agents.cli.bench`).

Each module's ``run(*, ..., log=print)`` measures, reports its progress lines through
``log`` and returns its figures as a JSON-ready dict; bad input raises :class:`BenchError`
(a ``ValueError``) whose message starts with the parameter's name
(``"steps: must be positive, got 0"``), before any work runs.
"""

from __future__ import annotations

import math
import numbers
import statistics
from collections.abc import Callable

__all__ = ["BenchError", "Log", "check_int", "check_positive", "timing"]

#: what ``run`` reports its progress lines through (one line per call, no newline)
Log = Callable[[str], object]


class BenchError(ValueError):
    """Bad benchmark input: one line that starts with the parameter's name."""


def check_int(name: str, value, least: int = 1) -> int:
    """``value`` as an ``int`` of at least ``least`` (``least=1``: "must be positive")."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise BenchError(f"{name}: must be an integer, got {value!r}")
    if value < least:
        bound = "positive" if least == 1 else f">= {least}"
        raise BenchError(f"{name}: must be {bound}, got {value}")
    return int(value)


def check_positive(name: str, value) -> float:
    """``value`` as a finite ``float`` above 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise BenchError(f"{name}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise BenchError(f"{name}: must be finite, got {value}")
    if value <= 0:
        raise BenchError(f"{name}: must be positive, got {value}")
    return float(value)


def timing(steps: int, runs: list[float], **extra) -> dict:
    """Steps/s and us/step of the median of timed ``runs`` (seconds for ``steps`` steps each)."""
    elapsed = float(statistics.median(runs))
    return {"steps": steps, "seconds": elapsed, "steps_per_s": steps / elapsed,
            "us_per_step": 1e6 * elapsed / steps, "runs_steps_per_s": [steps / r for r in runs],
            **extra}
