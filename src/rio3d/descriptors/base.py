"""The descriptor interface: points of a scan in, one feature vector per point out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from rio3d.volumes.scene import SceneGeometry


@runtime_checkable
class Descriptor(Protocol):
    """A local 3D descriptor.

    Attributes:
        name: the method name used on the command line (``fpfh``, ``shot``, ``rio``...).
        dim: the feature length.
    """

    name: str
    dim: int

    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        """``(N, dim)`` float32 features of ``points (N, 3)`` in the scan ``scene``."""
        ...


def check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {p.shape}")
    return p
