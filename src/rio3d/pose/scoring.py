"""The verifier's geometric score of any poses of one object.

:func:`verifier_scores` gives what :meth:`rio3d.pose.relocalize.Relocalizer.estimate_pose`
ranks its hypotheses by, for poses given from outside: a diagnosis compares the ground
truth's score with the chosen pose's (:mod:`rio3d.benchmark.diagnostics`). It reads no
ground truth itself. :func:`pose_scorer` prepares one object's points once for many calls.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rio3d.geometry.icp import icp_refine_many
from rio3d.pose.changes import SceneChanges
from rio3d.pose.config import RelocalizerConfig
from rio3d.pose.verify import hypothesis_terms
from rio3d.volumes.keypoints import uniform_keypoints
from rio3d.volumes.scene import SceneGeometry


def pose_scorer(cfg: RelocalizerConfig, source: SceneGeometry, object_points: np.ndarray,
                geometry: SceneGeometry, changes: SceneChanges | None = None,
                instance: int = 0) -> Callable[..., np.ndarray]:
    """:func:`verifier_scores` of one object in one rescan, as ``score(transforms,
    refine=False)``: the object's down-sampled points, their normals and colours and its
    change mask are made once, for every call (the arguments as there)."""
    vc = cfg.verify
    obj = uniform_keypoints(np.asarray(object_points, np.float64).reshape(-1, 3),
                            cfg.geometry.cloud_voxel)
    pts, nrm = geometry.cloud()
    tree = geometry.cloud_tree()
    obj_n = source.normals_at(obj) if vc.score == "free-space" and len(obj) else None
    allowed = None if changes is None else changes.allowed_cloud(int(instance))
    colors = target_colors = None
    if vc.color_angle is not None and len(obj):
        colors, target_colors = source.colors_at(obj), geometry.cloud_colors()
    thr = vc.distance or cfg.ransac.threshold

    def score(transforms: np.ndarray, refine: bool = False) -> np.ndarray:
        Ts = np.asarray(transforms, np.float64).reshape(-1, 4, 4)
        if len(Ts) == 0 or len(obj) == 0:
            return np.zeros(len(Ts))
        if refine and cfg.refine == "icp":
            Ts = np.stack([T for T, _ in icp_refine_many(
                obj, pts, nrm, list(Ts), cfg.icp_distance, tree=tree, pivot=cfg.icp_pivot,
                hold=cfg.icp_hold)])
        on, free = hypothesis_terms(Ts, obj, obj_n, pts, nrm, thr, vc, tree, allowed, colors,
                                    target_colors)
        return on - vc.free_weight * free

    return score


def verifier_scores(cfg: RelocalizerConfig, source: SceneGeometry, object_points: np.ndarray,
                    geometry: SceneGeometry, transforms: np.ndarray,
                    changes: SceneChanges | None = None, instance: int = 0,
                    refine: bool = False) -> np.ndarray:
    """The verifier's geometric score of given poses of one object: what
    :meth:`Relocalizer.estimate_pose` ranks its hypotheses by (the share of the object's
    points on the rescan's surface less ``cfg.verify.free_weight`` times the share in space
    the rescan saw empty, with the change masks and the colour rule of ``cfg.verify``), for
    any poses, such as the ground truth a diagnosis compares the chosen pose with. No
    hypothesis search and no ground truth are involved.

    Args:
        cfg: the pose stage's settings (the verifier's score, distance and colours; the
            cloud's voxel; ICP's settings).
        source: the reference's geometry (the object's normals and colours).
        object_points: the object's labelled reference points ``(N, 3)``.
        geometry: the rescan's geometry.
        transforms: ``(H, 4, 4)`` reference-to-rescan poses.
        changes: the pair's change masks (the object counts as on the rescan's surface only
            where no other, unmoved instance explains it); None: everywhere.
        instance: the object's instance id (for the masks).
        refine: refine each pose first by the pose stage's ICP (where ``cfg.refine`` is
            ``icp``), as the verifier scores its refined poses.

    Returns:
        ``(H,)`` scores, higher is better.
    """
    return pose_scorer(cfg, source, object_points, geometry, changes, instance)(
        transforms, refine)
