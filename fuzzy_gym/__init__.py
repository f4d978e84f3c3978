"""fuzzy_gym: a Gymnasium testbed for global fuzzy path planning and learned navigation."""

# first: numba's cache folder is settled before any kernel is defined (fuzzy_gym.kernels)
from fuzzy_gym import kernels as _kernels  # noqa: F401, I001

from fuzzy_gym.envs import register_envs as _register_envs
from fuzzy_gym.fuzzy import FuzzyParams, FuzzyPlanner
from fuzzy_gym.generate import generate_scenario
from fuzzy_gym.scenario import (
    Event,
    Scenario,
    ScenarioError,
    bundled_scenario_path,
    bundled_scenarios,
    load_scenario,
)

__all__ = [
    "FuzzyParams",
    "FuzzyPlanner",
    "Scenario",
    "Event",
    "ScenarioError",
    "load_scenario",
    "generate_scenario",
    "bundled_scenarios",
    "bundled_scenario_path",
]
__version__ = "0.2.0"

# Registration is idempotent, so gym.make("fuzzy_gym:FuzzyNav-v0") works in any process.
_register_envs()
