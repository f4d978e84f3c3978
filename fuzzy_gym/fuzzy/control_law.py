"""The fuzzy control law (paper, Section 4.3: equations 17-18) and its parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_gym.checks import is_real
from fuzzy_gym.files import shown

__all__ = ["FuzzyParams", "center_of_gravity", "AVOID", "GOAL", "DRIFT", "SHIFT", "add_rule",
           "center_of_gravity_at", "ACC_NUM_X", "ACC_NUM_Y", "ACC_DEN", "ACC_FAMILY",
           "ACC_GUIDE_X", "ACC_GUIDE_Y", "ACC_LIFT", "ACC_SIZE"]

# the rule families, in the order of their weights in eq. 17's sums (see add_rule)
AVOID, GOAL, DRIFT, SHIFT = 0, 1, 2, 3

# The slots of a point's accumulator ``acc`` (the field kernel's ``Scratch.acc``): eq. 17's sums
# (add_rule), then what the field adds after eq. 17 (fuzzy_gym.fuzzy.field.point_field). From
# ACC_DEN on they are the field's output columns (fuzzy_gym.fuzzy.field.OUT_COLUMNS).
ACC_NUM_X = 0  # eq. 17's numerator: the sum of w v n_x over the fired rule instances
ACC_NUM_Y = 1  # the same for n_y
ACC_DEN = 2  # eq. 17's denominator: the sum of the weights w
ACC_FAMILY = 3  # acc[ACC_FAMILY + family]: the summed weight of one family (AVOID ... SHIFT)
ACC_GUIDE_X = ACC_FAMILY + 4  # the cost-to-go guide's direction (fuzzy_gym.fuzzy.guide; 0: none)
ACC_GUIDE_Y = ACC_GUIDE_X + 1
ACC_LIFT = ACC_GUIDE_Y + 1  # the speed the guide's floor added along that direction
ACC_SIZE = ACC_LIFT + 1  # the slots in all


def _finite(v) -> bool:
    """Whether a real number is finite; an integer too large for a float is not (numpy's
    ``isfinite`` refuses it with a ``TypeError``)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


@dataclass(frozen=True)
class FuzzyParams:
    """Parameters of the planner, with units.

    ``v_drift = 2 v_rep = 2 v_att`` is eq. 18; pass ``v_rep`` / ``v_drift``
    explicitly to break it.

    Widths: ``sigma`` keeps Rule I local (a wide obstacle width lets the sum
    of many far obstacles push the robot into a near one). The fuzzy edges
    use the generalized surfaces (eq. 5), which never vanish; ``Eq`` is a
    triangle of ``eq_width`` metres on a low tail (``eq_tail``) that reaches
    ``edge_width`` metres (``auto``: twice the largest clearance of the free
    space, the most by which the two nearest surfaces of a free point can
    differ), so every free point has a positive total weight in eq. 17, as
    the paper's use of generalized surfaces intends. ``Gr``'s "almost" is
    ``gr_width`` metres.
    """

    v_att: float = 0.5  # m/s, Rule II/IV speed; the trip speed (paper, "robot dynamics")
    v_rep: float | None = None  # m/s, Rule I; default v_att (eq. 18)
    v_drift: float | None = None  # m/s, Rule III; default 2 v_att (eq. 18)
    sigma: float = 1.0  # m, obstacle width of eq. 1: Rule I acts within sigma of a surface
    sigma_goal: float | str = "auto"  # m, goal width of eq. 8; auto: the largest clearance
    eq_width: float = 1.0  # m, Eq (Fig. 7): surfaces within this distance gap are "almost equal"
    eq_tail: float = 0.1  # height of Eq's low, wide tail (0 = none)
    edge_width: float | str = "auto"  # m, reach of Eq's tail; auto: twice the largest clearance,
    # the most by which a free point's two nearest surfaces can differ: every free point is covered
    # m, the "almost" of Gr (Fig. 7): how far below the top a surface still counts
    gr_width: float = 0.5
    tnorm: str = "min"  # fuzzy intersection of eq. 12: "min" or "product"
    slow_radius: float = 1.0  # m: all speeds scale by min(1, d_goal / slow_radius) (Section 4.4)
    reference: str = "triangular"  # reference function f for Rule I (eq. 4) or "exponential"
    spacing: float | None = None  # m, boundary sampling of the crisp graph; default radius / 2
    clearance_weight: float = 1.0  # crisp-graph cost: length * (1 + w exp(-clearance / scale))
    clearance_scale: float = 0.5  # m
    gate_goal_region: bool = True  # Rule II acts in the goal's region of the fuzzy graph only
    guide_floor: float = 0.2  # of v_att: the least speed toward the crisp graph's cost-to-go guide
    # (fuzzy_gym.fuzzy.guide; 0: the rules' field alone, which can hold the robot where they cancel)

    def __post_init__(self):
        for name in ("v_att", "sigma", "eq_width", "gr_width", "slow_radius", "clearance_scale"):
            v = getattr(self, name)
            if not (is_real(v) and _finite(v) and v > 0):
                raise ValueError(f"{name}: must be a positive number, got {shown(v)}")
        for name in ("v_rep", "v_drift", "spacing"):
            v = getattr(self, name)
            if v is not None and not (is_real(v) and _finite(v) and v > 0):
                raise ValueError(f"{name}: must be a positive number or None, got {shown(v)}")
        for name in ("sigma_goal", "edge_width"):
            v = getattr(self, name)
            if (not (isinstance(v, str) and v == "auto")
                    and not (is_real(v) and _finite(v) and v > 0)):
                raise ValueError(f"{name}: must be a positive number or 'auto', "
                                 f"got {shown(v)}")
        if not isinstance(self.gate_goal_region, (bool, np.bool_)):
            raise ValueError(f"gate_goal_region: must be a bool, "
                             f"got {shown(self.gate_goal_region)}")
        if self.tnorm not in ("min", "product"):
            raise ValueError(f"tnorm: expected 'min' or 'product', got {shown(self.tnorm)}")
        if self.reference not in ("triangular", "exponential"):
            raise ValueError(f"reference: expected 'triangular' or 'exponential', "
                             f"got {shown(self.reference)}")
        if not (is_real(self.guide_floor) and 0.0 <= self.guide_floor <= 1.0):
            raise ValueError(f"guide_floor: must be a number in [0, 1] (a fraction of v_att), "
                             f"got {shown(self.guide_floor)}")
        if not (is_real(self.eq_tail) and 0.0 <= self.eq_tail <= 1.0):
            raise ValueError(f"eq_tail: must be in [0, 1], got {shown(self.eq_tail)}")
        if not (is_real(self.clearance_weight) and _finite(self.clearance_weight)
                and self.clearance_weight >= 0):
            raise ValueError(f"clearance_weight: must be a finite number >= 0, "
                             f"got {shown(self.clearance_weight)}")

    @property
    def rep(self) -> float:
        return self.v_att if self.v_rep is None else self.v_rep

    @property
    def drift(self) -> float:
        return 2.0 * self.v_att if self.v_drift is None else self.v_drift


def center_of_gravity(n: int, terms) -> tuple[np.ndarray, np.ndarray]:
    """Mamdani inference with singleton fuzzifier and centre-of-gravity defuzzifier, eq. 17.

    ``terms`` is an iterable of ``(point_index (m,), weight (m,), speed, direction (m, 2))``:
    one entry per fired rule instance. Returns ``V (n, 2) = sum w v n / sum w`` and
    the total weight ``(n,)``; a point with zero total weight gets ``V = 0``.
    """
    terms = list(terms)
    idx = np.concatenate([np.asarray(t[0], dtype=np.intp) for t in terms])
    w = np.concatenate([t[1] for t in terms])
    wv = np.concatenate([(t[1] * t[2])[:, None] * t[3] for t in terms])
    den = np.bincount(idx, w, minlength=n)
    num = np.stack([np.bincount(idx, wv[:, 0], minlength=n),
                    np.bincount(idx, wv[:, 1], minlength=n)], 1)
    v = np.divide(num, den[:, None], out=np.zeros_like(num), where=den[:, None] > 0)
    return v, den


@njit(cache=True, inline="always")
def add_rule(acc: np.ndarray, family: int, weight: float, speed: float, ux: float,
             uy: float) -> None:
    """One fired rule instance into eq. 17's sums at a point: ``w v n`` to the numerator
    (:data:`ACC_NUM_X`, :data:`ACC_NUM_Y`), ``w`` to the denominator (:data:`ACC_DEN`) and to
    its family's weight (``ACC_FAMILY + family``)."""
    wv = weight * speed
    acc[ACC_NUM_X] += wv * ux
    acc[ACC_NUM_Y] += wv * uy
    acc[ACC_DEN] += weight
    acc[ACC_FAMILY + family] += weight


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def center_of_gravity_at(acc: np.ndarray) -> tuple[float, float]:
    """Eq. 17 at one point from the sums of :func:`add_rule`: ``sum w v n / sum w`` (zero where
    no rule fired)."""
    if acc[ACC_DEN] > 0.0:
        return acc[ACC_NUM_X] / acc[ACC_DEN], acc[ACC_NUM_Y] / acc[ACC_DEN]
    return 0.0, 0.0
