"""Which weights a learned method loads, and where they came from.

In order of precedence:

1. ``--weights METHOD=PATH`` on the command line (``overrides`` here);
2. the model ``rio3d train --install`` put in the user cache,
   ``$RIO3D_CACHE/models/<method>.pt`` (default ``~/.cache/rio3d``);
3. the weights that ship with the package (``rio3d/data/<method>.pt``).

A run records the choice (:func:`weights_record`) with the file's SHA-256, and the benchmark's
resume stamps use that digest, so that results made with other weights are never reused.
This module imports no torch.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

from rio3d.errors import UsageError
from rio3d.utils.cache import installed_model_path

LEARNED_METHODS = ("rio", "rio-static", "rio-60", "rio-120", "3dmatch")
"""``rio`` is the multi-scale network after dynamic fine-tuning, ``rio-static`` the same after
the static stage only; ``rio-60`` and ``rio-120`` its single-scale variants (static)."""

WeightsSource = Literal["--weights", "installed", "shipped"]


@dataclass(frozen=True)
class Weights:
    """The weights file a learned method loads."""

    method: str
    path: Path
    source: WeightsSource


def shipped_weights(method: str) -> Path | None:
    """The weights that ship with the package for a method, if any."""
    try:
        ref = resources.files("rio3d").joinpath(f"data/{method}.pt")
    except (ModuleNotFoundError, FileNotFoundError):
        return None
    return Path(str(ref)) if ref.is_file() else None


def resolve_weights(method: str, overrides: Mapping[str, str | Path] | None = None
                    ) -> Weights | None:
    """The weights a learned method loads (None for a method with none anywhere).

    Raises:
        UsageError: ``method`` is not a learned method.
    """
    if method not in LEARNED_METHODS:
        raise UsageError(f"{method!r} is not a learned method (those with weights: "
                         f"{', '.join(LEARNED_METHODS)})")
    if overrides and method in overrides:
        return Weights(method, Path(overrides[method]), "--weights")
    installed = installed_model_path(method)
    if installed.is_file():
        return Weights(method, installed, "installed")
    shipped = shipped_weights(method)
    return None if shipped is None else Weights(method, shipped, "shipped")


_DIGESTS: dict[tuple[str, int, int], str] = {}


def file_digest(path: Path) -> str:
    """The SHA-256 of a file (remembered per path, size and modification time)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return _DIGESTS[key]


def weights_record(method: str, overrides: Mapping[str, str | Path] | None = None
                   ) -> dict | None:
    """What a run records of a learned method's weights: ``source``, ``path``, ``sha256``
    (None for a method that is not learned)."""
    if method not in LEARNED_METHODS:
        return None
    w = resolve_weights(method, overrides)
    if w is None or not w.path.is_file():
        return {"source": None if w is None else w.source,
                "path": None if w is None else str(w.path), "sha256": None}
    return {"source": w.source, "path": str(w.path), "sha256": file_digest(w.path)}


def parse_weights_options(items: list[str] | None) -> dict[str, Path]:
    """``--weights METHOD=PATH`` options as a mapping.

    Raises:
        UsageError: an item is not ``METHOD=PATH``, names a method without weights, names
            one twice, or names a file that does not exist.
    """
    out: dict[str, Path] = {}
    for item in items or []:
        method, sep, path = item.partition("=")
        method = method.strip()
        if not sep or not method or not path:
            raise UsageError(f"--weights {item!r}: expected METHOD=PATH, for example "
                             "rio=runs/rio-dynamic/model.pt")
        if method not in LEARNED_METHODS:
            raise UsageError(f"--weights {item!r}: {method!r} is not a learned method "
                             f"({', '.join(LEARNED_METHODS)})")
        if method in out:
            raise UsageError(f"--weights names {method!r} twice")
        p = Path(path)
        if not p.is_file():
            raise UsageError(f"--weights {item!r}: {p} is not a file")
        out[method] = p
    return out
