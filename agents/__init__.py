"""Scripted policies (fuzzy, apf, oracle, random), evaluation and training code."""

from agents.base import ScriptedPolicy
from agents.fuzzy_policy import FuzzyPolicy

__all__ = ["FuzzyPolicy", "ScriptedPolicy"]
