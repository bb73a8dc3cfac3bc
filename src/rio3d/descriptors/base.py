"""The descriptor interface: points of a scan in, one feature vector per point out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from rio3d.errors import UsageError
from rio3d.geometry.nearest import NearestTree
from rio3d.volumes.scene import SceneGeometry, voxel_down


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


def has_turned_views(descriptor: object) -> bool:
    """Whether a descriptor describes turned views of its patches (``compute_turned``: the
    learned ones, which are not invariant to turns; FPFH's and SHOT's would be the same)."""
    return hasattr(descriptor, "compute_turned")


def descriptor_cloud(scene: SceneGeometry, voxel: float | None
                     ) -> tuple[np.ndarray, np.ndarray, NearestTree]:
    """The cloud a hand-crafted descriptor is computed on: ``(points, normals, KD-tree)``.

    ``voxel`` None gives the scan's down-sampled cloud (``GeometryConfig.cloud_voxel``, the
    one the pose stage fits to, and its shared tree); a voxel gives the scan's vertices
    down-sampled at it, built once per scan and voxel and kept on the scene."""
    if voxel is None:
        return (*scene.cloud(), scene.cloud_tree())
    key = ("descriptor-cloud", float(voxel))
    if key not in scene.cache:
        pts, nrm = voxel_down(scene.vertices, scene.vertex_normals(), voxel)
        scene.cache[key] = (pts, nrm, NearestTree(pts))
    return scene.cache[key]


def check_voxel(setting: str, voxel: float | None) -> None:
    """Refuse a descriptor cloud voxel that is not above 0 (None is the scan's cloud),
    naming the ``setting`` (``FPFH.voxel``)."""
    if voxel is not None and not voxel > 0:
        raise UsageError(f"{setting} must be above 0 (or None: the scan's cloud), "
                         f"not {voxel}")


def check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {p.shape}")
    return p
