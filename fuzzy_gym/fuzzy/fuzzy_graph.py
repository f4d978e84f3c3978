"""The fuzzy graph's edges (paper, Section 3: equation 12): memberships per point.

A fuzzy edge between surfaces i and j is ``Eq_ij ∩ Gr_ik ∩ Gr_jk`` (eq. 12): the two surfaces
almost equal (``Eq``, Fig. 7) and both greater than or almost equal to every other surface
(``Gr``), under a t-norm. Two forms of the same functions: over arrays of surface values
(:func:`eq_membership`, :func:`gr_membership`, :func:`fuzzy_edge_membership`), for plots and
tests, and at one point, compiled (:func:`eq_at`, :func:`gr_at`, :func:`t_norm_at`,
:func:`edge_membership_at`), for the field's Rules III and IV
(:mod:`fuzzy_gym.fuzzy.rules`). The crisp edges of eq. 11 that the fuzzy edges surround are
built in :mod:`fuzzy_gym.fuzzy.crisp_graph`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "eq_membership",
    "gr_membership",
    "tnorm",
    "fuzzy_edge_membership",
    "eq_at",
    "gr_at",
    "t_norm_at",
    "edge_membership_at",
]


def eq_membership(x: np.ndarray, width: float, tail_width: float | None = None,
                  tail: float = 0.0) -> np.ndarray:
    """``Eq``, Fig. 7: almost-equality of two surfaces as a function of their difference ``x``.

    A triangle ``(1 - |x|/width)+``; with ``tail > 0`` it sits on a low, wide
    triangle ``tail * (1 - |x|/tail_width)+`` (the larger of the two), so far
    from every crisp edge the nearest one still has a small weight and eq. 17
    is defined at every free point, while near obstacles Rule I dominates it.
    """
    core = np.maximum(1.0 - np.abs(x) / width, 0.0)  # <= 1 already
    if tail <= 0.0 or tail_width is None:
        return core
    return np.maximum(core, tail * (1.0 - np.abs(x) / tail_width))  # core >= 0 clips the tail


def gr_membership(x: np.ndarray, width: float) -> np.ndarray:
    """``Gr``, Fig. 7: "greater than or almost equal": 1 for ``x >= 0``, a ramp to 0 at
    ``x = -width``."""
    return np.minimum(np.maximum(1.0 + np.asarray(x) / width, 0.0), 1.0)


def tnorm(name: str):
    """The fuzzy intersection of eq. 12: ``"min"`` or ``"product"``."""
    if name == "min":
        return np.minimum
    if name == "product":
        return np.multiply
    raise ValueError(f"tnorm: expected 'min' or 'product', got {name!r}")


def fuzzy_edge_membership(s_i, s_j, s_other, width: float, t: str = "min") -> np.ndarray:
    """Fuzzy edge between surfaces i and j, eq. 12: ``Eq_ij ∩ Gr_ik ∩ Gr_jk``.

    ``s_other`` is the largest of the other surfaces at each point (the
    intersection over ``k != i, j`` of a monotone ``Gr`` is its value at the
    largest ``s_k``); pass ``-inf`` where there is none.
    """
    T = tnorm(t)
    return T(T(eq_membership(s_i - s_j, width), gr_membership(s_i - s_other, width)),
             gr_membership(s_j - s_other, width))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def eq_at(x: float, width: float, tail_width: float, tail: float) -> float:
    """:func:`eq_membership` (Fig. 7) at one surface difference ``x``."""
    core = max(1.0 - abs(x) / width, 0.0)
    if tail <= 0.0:
        return core
    return max(core, tail * (1.0 - abs(x) / tail_width))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def gr_at(x: float, width: float) -> float:
    """:func:`gr_membership` (Fig. 7) at one difference ``x``: 1 for ``x >= 0``, 0 at ``-width``."""
    return min(max(1.0 + x / width, 0.0), 1.0)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def t_norm_at(a: float, b: float, product: bool) -> float:
    """The fuzzy intersection of eq. 12: ``min(a, b)``, or ``a * b`` with ``product``."""
    return a * b if product else min(a, b)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def edge_membership_at(s_i: float, s_j: float, gr_i: float, gr_j: float, eq_width: float,
                       eq_tail_width: float, eq_tail: float, product: bool) -> float:
    """Fuzzy edge between surfaces i and j, eq. 12, at one point: ``Eq_ij ∩ Gr_i ∩ Gr_j``.

    ``s_i, s_j`` are the two surfaces' values (generalized, eqs. 5 and 9); ``gr_i, gr_j`` the
    memberships of "i (and j) greater than or almost equal to the others", which the caller
    measures: Rule IV against the strongest other surface, Rule III along the crisp graph
    (see :func:`fuzzy_gym.fuzzy.rules.drift_along_edges`).
    """
    eq = eq_at(s_i - s_j, eq_width, eq_tail_width, eq_tail)
    return t_norm_at(t_norm_at(eq, gr_i, product), gr_j, product)
