"""The field of eq. 17 and the nearest surfaces (eq. 2) at one point: compiled, unchecked.

A caller that asks at one point per step (a robot following the planner) would pay more for
the public API's input checks, its batch arrays and a fresh set of per-point working arrays
than for the field itself. :class:`PointTables` holds, behind one reference, the field's
tables (:class:`~fuzzy_gym.fuzzy.tables.FieldTables`), one set of working arrays
(:class:`~fuzzy_gym.fuzzy.tables.Scratch`, reused from call to call as a batch reuses it from
point to point) and the planner's surface candidate grid as it was built (its own arrays, not
pruned: ``FuzzyPlanner.nearest_surfaces`` ranks every surface listed in the point's cell). The
kernels
here read it and write into arrays the caller holds. They check nothing: the point must be
finite and in the arena (``FuzzyPlanner`` checks that at its public API).

The numbers are those of the batch kernel (:func:`fuzzy_gym.fuzzy.field.field_batch`) and of
``FuzzyPlanner.nearest_surfaces``: the same functions in the same order.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.experimental import structref

from fuzzy_gym.fuzzy.control_law import ACC_DEN, ACC_SIZE
from fuzzy_gym.fuzzy.field import new_scratch, point_field
from fuzzy_gym.fuzzy.primitives import grid_cell
from fuzzy_gym.fuzzy.structs import StructType
from fuzzy_gym.fuzzy.surfaces import CandidateGrid, surface_distance
from fuzzy_gym.fuzzy.tables import FieldTables

__all__ = ["PointTables", "point_tables", "point_velocity", "field_at", "nearest_at"]


@structref.register
class PointTablesType(StructType):
    pass


class PointTables(structref.StructRefProxy):
    """What the one-point kernels read, behind one reference. Fields::

        tables: FieldTables  # the field's tables (fuzzy_gym.fuzzy.tables)
        scratch: Scratch  # the per-point working arrays, reused by every call
        # the candidate grid's (CandidateGrid): per cell (the cells of tables.grid), the
        # surfaces listed, ids ascending, padded with -1; and how many
        near_table: np.ndarray  # (cells, width) int64
        near_counts: np.ndarray  # (cells,) int64
    """


structref.define_proxy(PointTables, PointTablesType,
                       ["tables", "scratch", "near_table", "near_counts"])


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def _new_point_tables(tables, near_table, near_counts):
    return PointTables(tables=tables, scratch=new_scratch(tables), near_table=near_table,
                       near_counts=near_counts)


def point_tables(tables: FieldTables, grid: CandidateGrid) -> PointTables:
    """:class:`PointTables` for a planner's field ``tables`` and the surface candidate
    ``grid`` they were packed from (its arrays are shared, not copied)."""
    return _new_point_tables(tables, np.ascontiguousarray(grid.table, dtype=np.int64),
                             np.ascontiguousarray(grid.counts, dtype=np.int64))


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def point_velocity(pt: PointTables, x: float, y: float) -> tuple[float, float]:
    """Eq. 17 at ``(x, y)`` (m/s, :func:`fuzzy_gym.fuzzy.field.point_field`); the sums of
    eq. 17 and the guide's slots are left in ``pt.scratch.acc``."""
    t = pt.tables
    return point_field(t.surfaces, t.grid, t.sight, t.branches, t.params, pt.scratch, x, y)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def field_at(pt: PointTables, x: float, y: float, out: np.ndarray) -> None:
    """The field at ``(x, y)`` into ``out`` ``(10,)``: the columns of
    :data:`fuzzy_gym.fuzzy.field.OUT_COLUMNS`, as one row of the batch kernel."""
    out[0], out[1] = point_velocity(pt, x, y)
    acc = pt.scratch.acc
    for c in range(ACC_DEN, min(len(out), ACC_SIZE)):  # a loop: a slice assignment compiles
        out[c] = acc[c]  # numba's shape-mismatch error path (seconds of compilation)


@njit(cache=True, no_cfunc_wrapper=True, error_model="numpy")
def nearest_at(pt: PointTables, x: float, y: float, r: np.ndarray, alpha: np.ndarray) -> int:
    """The ``k = len(r)`` nearest surfaces at ``(x, y)`` among those listed in its cell: the
    distance to each (eq. 2) into ``r`` and its outward normal into ``alpha (k, 2)``, nearest
    first (equal distances in the order listed, ids ascending: a stable sort); returns how many
    were written (fewer than ``k`` where fewer are listed)."""
    surf, table = pt.tables.surfaces, pt.near_table
    k = len(r)
    c = grid_cell(pt.tables.grid, x, y)  # the candidate grid's cells
    n = 0
    for e in range(pt.near_counts[c]):
        d, ax, ay = surface_distance(surf, table[c, e], x, y)
        pos = n
        while pos > 0 and r[pos - 1] > d:  # after every kept one at the same distance
            pos -= 1
        if pos >= k:
            continue
        for q in range(min(n, k - 1), pos, -1):
            r[q], alpha[q, 0], alpha[q, 1] = r[q - 1], alpha[q - 1, 0], alpha[q - 1, 1]
        r[pos], alpha[pos, 0], alpha[pos, 1] = d, ax, ay
        n = min(n + 1, k)
    return n
