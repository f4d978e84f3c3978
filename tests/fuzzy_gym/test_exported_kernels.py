"""Every compiled function a module exports can be called from Python.

A numba function compiled with ``no_cpython_wrapper=True`` has no entry from Python: calling
it ends the process. Only the kernels that compiled code alone calls may drop the wrapper.
"""

from __future__ import annotations

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import fuzzy_gym


def _modules():
    for info in pkgutil.walk_packages(fuzzy_gym.__path__, "fuzzy_gym."):
        yield importlib.import_module(info.name)


def test_no_exported_kernel_drops_its_python_entry():
    exported, closed = 0, []
    for module in _modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            if isinstance(obj, CPUDispatcher):
                exported += 1
                if obj.targetoptions.get("no_cpython_wrapper"):
                    closed.append(f"{module.__name__}.{name}")
    assert exported >= 10  # the field's, the follower's and the safety's public kernels
    assert closed == []


def test_an_exported_kernel_answers_from_python():
    from fuzzy_gym.fuzzy.guide import progress_floor

    assert progress_floor(1.0, 0.0, 1.0, 0.0, 0.1) == (1.0, 0.0, 0.0)
