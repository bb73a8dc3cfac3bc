"""Importing Open3D quickly.

``import open3d`` also imports Open3D-ML's dataset readers, which pull in scikit-learn and
cost over a second at every start of the command line and of every worker process. rio3d
needs none of them, so before Open3D is imported that one submodule is replaced by a lazy
stand-in, which imports the real module the first time anything is asked of it.

Questions about the module itself (its ``__file__``, ``__wrapped__`` and other dunder
names) are answered "none" without that import: ``inspect.getmodule``, which PyTorch's own
import calls, asks every module in ``sys.modules`` for its ``__file__``, and would otherwise
import Open3D and Open3D-ML in full whenever PyTorch is imported after the stand-in.
"""

from __future__ import annotations

import importlib
import sys
import types

_LAZY = "open3d.ml.datasets"
_REAL_DUNDERS = frozenset({"__path__", "__all__"})
"""Dunder names that only the real module can answer (a submodule's import, ``import *``)."""


class _LazyModule(types.ModuleType):
    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__") and name not in _REAL_DUNDERS:
            raise AttributeError(name)  # a question about the stand-in, not the module's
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
