"""Refining a coarse pose by ICP of the object's points against the rescan (Open3D)."""

from __future__ import annotations

import numpy as np
import open3d as o3d


def icp_refine(source_points: np.ndarray, target_points: np.ndarray,
               target_normals: np.ndarray, init: np.ndarray, max_distance: float = 0.05,
               iterations: int = 30) -> tuple[np.ndarray, float]:
    """Point-to-plane ICP from ``init``; returns ``(transform, fitness)`` where fitness is the
    share of source points with a target point within ``max_distance`` at the end."""
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(source_points, float)))
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(target_points, float)))
    tgt.normals = o3d.utility.Vector3dVector(np.asarray(target_normals, float))
    res = o3d.pipelines.registration.registration_icp(
        src, tgt, max_distance, np.asarray(init, dtype=np.float64),
        o3d.pipelines.registration.TransformationEstimationPointToPlane(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iterations))
    return np.asarray(res.transformation), float(res.fitness)
