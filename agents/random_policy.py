"""Uniform random actions: the floor every other agent should beat."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import ScriptedPolicy

__all__ = ["RandomPolicy"]


class RandomPolicy(ScriptedPolicy):
    """Actions drawn uniformly from ``[-1, 1]^2`` with a seeded ``numpy`` Generator.

    Parameters
    ----------
    env : the env it drives (only its action space's shape is used).
    seed : seed of the generator at construction; ``reset(seed=s)`` reseeds it
        with the episode seed, so an episode's actions depend only on ``s``.
    """

    name = "random"

    def __init__(self, env: Any, seed: int | None = 0):
        super().__init__(env)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        space = getattr(env, "action_space", None)
        self._shape = tuple(getattr(space, "shape", None) or (2,))

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray | None) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=self._shape).astype(np.float32)
