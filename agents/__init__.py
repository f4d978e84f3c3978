"""Scripted policies (fuzzy, apf, oracle, random), evaluation and training code."""

from agents.base import ScriptedPolicy
from agents.fuzzy_policy import FuzzyPolicy
from agents.registry import check_env, load_model

__all__ = ["FuzzyPolicy", "ScriptedPolicy", "load_model", "check_env"]
