"""FPFH (Rusu et al. 2009) through Open3D."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from rio3d.descriptors.base import check_points
from rio3d.volumes.scene import SceneGeometry


@dataclass
class FPFH:
    """Fast point feature histograms (33 values) from Open3D.

    Computed on the scan's down-sampled cloud; a keypoint takes the feature of its nearest
    cloud point (Open3D computes FPFH for whole clouds).

    Attributes:
        radius: the feature's support radius in metres.
        max_nn: neighbours considered at most.
    """

    radius: float = 0.15
    max_nn: int = 100
    name: str = "fpfh"
    dim: int = 33

    def cloud_features(self, scene: SceneGeometry) -> tuple[np.ndarray, np.ndarray]:
        """FPFH of every point of the down-sampled cloud (cached on the scene)."""
        key = ("fpfh", self.radius, self.max_nn)
        cache = scene.cache
        if key not in cache:
            pts, nrm = scene.cloud()
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
            pc.normals = o3d.utility.Vector3dVector(nrm)
            f = o3d.pipelines.registration.compute_fpfh_feature(
                pc, o3d.geometry.KDTreeSearchParamHybrid(radius=self.radius, max_nn=self.max_nn))
            cache[key] = (pts, np.asarray(f.data).T.astype(np.float32))
        return cache[key]

    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        p = check_points(points)
        pts, feats = self.cloud_features(scene)
        _, idx = cKDTree(pts).query(p)
        return feats[idx]
