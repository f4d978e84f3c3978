"""Argument checks shared by every module: a number is a real number that is not a bool.

Python's ``bool`` is an ``int`` (and numpy's ``bool_`` is neither), so ``isinstance(v, int)``
takes ``True`` for 1; these say what a field of a scenario, an env argument or a parameter
may be, once, for the whole library.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["is_real", "is_integer"]


def is_real(value: Any) -> bool:
    """A Python or numpy real number (int or float), not a bool."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def is_integer(value: Any) -> bool:
    """A Python or numpy integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
