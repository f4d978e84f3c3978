"""The paper's global fuzzy planner: membership (eqs. 1-10), graph (11-12), rules (13-16),
law (17-18)."""

from fuzzy_gym.fuzzy.control_law import FuzzyParams
from fuzzy_gym.fuzzy.planner import FuzzyPlanner

__all__ = ["FuzzyParams", "FuzzyPlanner"]
