"""Benchmarks behind ``fuzzy-gym bench NAME`` (thin scripts in ``benchmarks/`` call these)."""

from __future__ import annotations

import json


def write_json(path: str, payload: dict) -> None:
    """Write a benchmark's figures as JSON to ``path`` (``-``: stdout)."""
    text = json.dumps(payload, indent=2)
    if path == "-":
        print(text)
    else:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
