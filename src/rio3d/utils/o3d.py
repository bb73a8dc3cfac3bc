"""Importing Open3D quickly.

``import open3d`` also imports Open3D-ML's dataset readers, which pull in scikit-learn and
cost over a second at every start of the command line and of every worker process. rio3d
needs none of them, so before Open3D is imported that one submodule is replaced by a lazy
stand-in, which imports the real module the first time anything is asked of it.
"""

from __future__ import annotations

import importlib
import sys
import types

_LAZY = "open3d.ml.datasets"


class _LazyModule(types.ModuleType):
    def __getattr__(self, name: str):
        if sys.modules.get(_LAZY) is self:
            del sys.modules[_LAZY]
        real = importlib.import_module(_LAZY)
        parent = sys.modules.get("open3d.ml")
        if parent is not None:
            parent.datasets = real
        return getattr(real, name)


def install_lazy_open3d_ml() -> None:
    """Make a later ``import open3d`` skip the eager Open3D-ML dataset imports (called by the
    ``rio3d`` command and in its worker processes, never on ``import rio3d``; does nothing if
    Open3D was imported already)."""
    if "open3d" not in sys.modules and _LAZY not in sys.modules:
        sys.modules[_LAZY] = _LazyModule(_LAZY)
