"""Benchmarks behind ``fuzzy-gym bench NAME`` (thin scripts in ``benchmarks/`` call these)."""
