"""numba StructRefs for the containers that compiled functions pass to each other.

A named tuple of arrays is passed by value: binding it as an argument increfs every array
in it, at every call (for the field's ~20-array containers that was half of its time). A
StructRef is one reference. Each container is a :class:`StructRefProxy` subclass with a type
class derived from :class:`StructType`, registered with ``structref.define_proxy``.
"""

from __future__ import annotations

from numba import types

__all__ = ["StructType"]


class StructType(types.StructRef):
    """numba's type of a container: its fields typed as their values (no literal types)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)
