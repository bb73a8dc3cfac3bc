"""The user's cache folder: ``$RIO3D_CACHE``, else ``~/.cache/rio3d``.

It holds what rio3d keeps between runs outside a run folder: the demo's dataset and the
models that ``rio3d train --install`` installs (``models/<method>.pt``). Nothing is ever
written into the installed package.
"""

from __future__ import annotations

import os
from pathlib import Path


def user_cache() -> Path:
    """``$RIO3D_CACHE`` when set, else ``~/.cache/rio3d`` (not created here)."""
    env = os.environ.get("RIO3D_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "rio3d"


def installed_model_path(method: str) -> Path:
    """Where ``rio3d train --install`` puts a method's model: ``models/<method>.pt`` in the
    user cache (it may not exist)."""
    return user_cache() / "models" / f"{method}.pt"
