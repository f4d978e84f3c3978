"""Scripted policies (fuzzy, apf, oracle, random), evaluation and training code."""
