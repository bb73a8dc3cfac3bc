"""Content digests of arrays, for cache keys that change whenever the data does."""

from __future__ import annotations

import hashlib

import numpy as np


def array_digest(*arrays: np.ndarray | None) -> str:
    """The SHA-256 of arrays' dtypes, shapes and bytes, in order (None counts as absent)."""
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none;")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()
