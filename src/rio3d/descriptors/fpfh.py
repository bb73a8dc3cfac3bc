"""FPFH (Rusu et al. 2009) through Open3D."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from rio3d.descriptors.base import check_points, check_voxel, descriptor_cloud
from rio3d.geometry.nearest import NearestTree
from rio3d.utils.threads import tree_query
from rio3d.volumes.scene import SceneGeometry

FPFH_IMPLEMENTATION = "open3d.t"
"""Which implementation computes the features (part of their cache key, so that features of
another one are never read back)."""


@dataclass
class FPFH:
    """Fast point feature histograms (33 values) from Open3D.

    Computed on the scan's down-sampled cloud (or on a cloud of its own, ``voxel``); a
    keypoint takes the feature of its nearest cloud point. Open3D computes FPFH for whole
    clouds; when the keypoints do not cover the scan (the changed objects of a reference
    scan, or the rescan keypoints that the change masks leave to match), only the cloud
    within twice the radius of them is given to it (when that is under nine tenths of the
    cloud; else the whole cloud's features are computed once and kept). This gives the same
    features, since a point's FPFH depends only on the neighbours of its neighbours, all
    within that distance, and costs a fraction of the whole room.

    Attributes:
        radius: the feature's support radius in metres.
        max_nn: neighbours considered at most.
        voxel: the voxel of the cloud the features are computed on (metres); None: the
            scan's down-sampled cloud (``GeometryConfig.cloud_voxel``, which the pose stage
            also fits to). A coarser cloud has fewer points, each with fewer neighbours
            within the radius, so its features cost less.
    """

    radius: float = 0.15
    max_nn: int = 100
    voxel: float | None = None
    name: str = "fpfh"
    dim: int = 33

    def __post_init__(self) -> None:
        check_voxel("FPFH.voxel", self.voxel)

    def identity(self) -> list:
        """What the features depend on, beside the scan and the points (a cache key)."""
        ident = ["fpfh", self.radius, self.max_nn, self.dim, FPFH_IMPLEMENTATION]
        return ident if self.voxel is None else [*ident, ["voxel", self.voxel]]

    @property
    def _cache_key(self) -> tuple:
        return ("fpfh", self.radius, self.max_nn, self.voxel)

    def cloud_features(self, scene: SceneGeometry) -> tuple[np.ndarray, np.ndarray]:
        """FPFH of every point of its cloud (cached on the scene)."""
        if self._cache_key not in scene.cache:
            pts, nrm, _ = descriptor_cloud(scene, self.voxel)
            scene.cache[self._cache_key] = (pts, self._fpfh(pts, nrm))
        return scene.cache[self._cache_key]

    def _fpfh(self, pts: np.ndarray, nrm: np.ndarray) -> np.ndarray:
        return fpfh_features(pts, nrm, self.radius, self.max_nn)

    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        p = check_points(points)
        cpts, cnrm, tree = descriptor_cloud(scene, self.voxel)
        _, idx = tree_query(tree, p)
        if self._cache_key not in scene.cache and len(idx):
            support = support_of(cpts, idx, 2 * self.radius)
            if len(support) < 0.9 * len(cpts):
                feats = self._fpfh(cpts[support], cnrm[support])
                return feats[np.searchsorted(support, idx)]
        return self.cloud_features(scene)[1][idx]


def fpfh_features(points: np.ndarray, normals: np.ndarray, radius: float, max_nn: int = 100
                  ) -> np.ndarray:
    """Open3D's FPFH of every point of a cloud with normals: ``(N, 33)`` float32.

    Computed by Open3D's tensor implementation (``open3d.t.pipelines.registration``), which
    gives the features of the older ``open3d.pipelines.registration.compute_fpfh_feature``
    in about half the time. The two differ only where two neighbours of a point lie at the
    same distance as the last of the ``max_nn`` kept, and they keep different ones of them
    (1 point of 96,230 on a generated room, by 0.02 in a histogram bin). The result does not
    depend on the number of threads."""
    p = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.zeros((0, 33), np.float32)
    pc = o3d.t.geometry.PointCloud(o3d.core.Tensor(p))
    pc.point.normals = o3d.core.Tensor(np.ascontiguousarray(normals, np.float64).reshape(-1, 3))
    f = o3d.t.pipelines.registration.compute_fpfh_feature(pc, max_nn=max_nn, radius=radius)
    return f.numpy().astype(np.float32)


def support_of(points: np.ndarray, rows: np.ndarray, distance: float) -> np.ndarray:
    """Sorted indices of the ``points`` within ``distance`` of any of ``points[rows]``
    (``rows`` included; a hair wider, so that rounding never drops a neighbour)."""
    centres = points[np.unique(np.asarray(rows, np.int64))]
    d, _ = tree_query(NearestTree(centres), points, distance_upper_bound=distance * (1 + 1e-6))
    return np.flatnonzero(np.isfinite(d))
