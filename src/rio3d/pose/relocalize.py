"""Re-localizing the objects of a segmented reference scan in a rescan (paper, section 4.4).

For a (reference, rescan) pair: Harris keypoints and descriptors of the whole rescan once;
then, for each object of the reference, keypoints on its labelled vertices, their
descriptors, k-nearest-neighbour matches into the rescan's, RANSAC and Kabsch on the
inliers. The result is the object's reference-to-rescan transform, the quantity the
benchmark scores.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from rio3d.descriptors.base import Descriptor
from rio3d.errors import UsageError
from rio3d.geometry.icp import icp_refine
from rio3d.geometry.transforms import apply_transform
from rio3d.pose.matching import match_features
from rio3d.pose.ransac import RansacConfig, ransac_rigid
from rio3d.utils.config import check_choice
from rio3d.utils.timing import Timer
from rio3d.volumes.keypoints import detect_keypoints, object_keypoints, uniform_keypoints
from rio3d.volumes.scene import GeometryConfig, SceneGeometry


@dataclass
class KeypointConfig:
    """Where descriptors are computed.

    Attributes:
        method: ``uniform`` (one point per cell of a grid over the surface; repeatable by
            construction) or ``harris`` (Harris 3D maxima on the TSDF, as in the paper).
        source_spacing, target_spacing: grid spacing of ``uniform`` (metres).
        max_source, max_target: caps per object and per rescan.
    """

    method: Literal["uniform", "harris"] = "uniform"
    source_spacing: float = 0.04
    target_spacing: float = 0.05
    max_source: int = 400
    max_target: int = 20000

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes and counts out of range (:class:`~rio3d.errors.UsageError`)."""
        check_choice("KeypointConfig", "method", self.method, ("uniform", "harris"))
        for name in ("source_spacing", "target_spacing", "max_source", "max_target"):
            if not getattr(self, name) > 0:
                raise UsageError(f"KeypointConfig.{name} must be above 0")


@dataclass
class RelocalizerConfig:
    """Settings of the re-localization pipeline.

    Attributes:
        geometry: volumes, clouds and the Harris detector.
        keypoints: keypoint selection.
        k: target neighbours per source keypoint in descriptor space.
        mutual: keep only mutual nearest neighbours.
        ransac: RANSAC settings (its seed is combined with the instance id; its number of
            candidates is ``candidates``).
        candidates: RANSAC returns this many of its best distinct hypotheses and the one that
            puts the most of the object's points onto the rescan's surface (within the RANSAC
            threshold) wins, as in Open3D's registration; 1 keeps RANSAC's own choice (the
            most correspondence inliers).
        refine: ``icp`` refines the RANSAC pose by point-to-plane ICP of the object's points
            against the rescan; ``none`` keeps the paper's RANSAC + Kabsch pose.
        icp_distance: ICP correspondence distance (metres).
    """

    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    keypoints: KeypointConfig = field(default_factory=KeypointConfig)
    k: int = 3
    mutual: bool = False
    ransac: RansacConfig = field(default_factory=RansacConfig)
    candidates: int = 10
    refine: Literal["icp", "none"] = "icp"
    icp_distance: float = 0.05

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes, counts out of range, and a RANSAC candidate count set in
        the wrong place (:class:`~rio3d.errors.UsageError`). Also run by the re-localizer,
        so that a config changed after it was made is checked too."""
        check_choice("RelocalizerConfig", "refine", self.refine, ("icp", "none"))
        if self.k < 1 or self.candidates < 1:
            raise UsageError("RelocalizerConfig.k and .candidates must be at least 1")
        if self.ransac.candidates not in (1, self.candidates):
            raise UsageError("set the number of RANSAC hypotheses as RelocalizerConfig."
                             f"candidates ({self.candidates}), not RansacConfig.candidates "
                             f"({self.ransac.candidates})")
        self.keypoints.validate()
        self.geometry.validate()
        self.ransac.validate()


@dataclass
class ObjectPose:
    """The estimated pose of one object."""

    instance: int
    transform: np.ndarray
    inliers: int
    matches: int
    keypoints: int
    fitness: float = 0.0
    """ICP fitness (share of the object's points near the rescan), 0 without ICP."""
    coarse_transform: np.ndarray | None = field(default=None, repr=False)
    """The pose before refinement (the chosen RANSAC hypothesis); None where not recorded."""
    correspondences: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    """The putative matches RANSAC saw: ``(object keypoints, rescan keypoints)``, each
    ``(matches, 3)``, row for row; for diagnostics (see :mod:`rio3d.benchmark.diagnostics`)."""

    @property
    def score(self) -> float:
        """Confidence: the number of RANSAC inliers (plus the ICP fitness, in [0, 1])."""
        return float(self.inliers) + self.fitness


@dataclass
class TargetIndex:
    """The rescan's keypoints and their features, computed once per rescan, with the
    geometry they came from (what refinement and re-ranking fit against)."""

    keypoints: np.ndarray
    features: np.ndarray
    geometry: SceneGeometry


class Relocalizer:
    """The pipeline for one descriptor.

    Example:
        >>> reloc = Relocalizer(make_descriptor("fpfh"))          # doctest: +SKIP
        >>> target = reloc.index_target(rescan_geometry)           # doctest: +SKIP
        >>> pose = reloc.localize(reference_geometry, points, target, instance=7)  # +SKIP
    """

    def __init__(self, descriptor: Descriptor, cfg: RelocalizerConfig | None = None,
                 timer: Timer | None = None) -> None:
        self.descriptor = descriptor
        self.cfg = cfg or RelocalizerConfig()
        self.cfg.validate()
        self.timer = timer or Timer()

    def index_target(self, target: SceneGeometry) -> TargetIndex:
        """Keypoints and features of a whole rescan."""
        kc = self.cfg.keypoints
        with self.timer("keypoints"):
            if kc.method == "uniform":
                kp = uniform_keypoints(target.vertices, kc.target_spacing, kc.max_target)
            else:
                kp = detect_keypoints(target.keypoint_volume(), target.response(),
                                      self.cfg.geometry.harris, max_points=kc.max_target)
        t = time.perf_counter()
        feats = self.descriptor.compute(target, kp)
        self.timer.add("descriptors", time.perf_counter() - t, len(kp))
        return TargetIndex(kp, feats, target)

    def object_keypoints(self, source: SceneGeometry, object_points: np.ndarray) -> np.ndarray:
        """Keypoints of one object, from its labelled points."""
        kc = self.cfg.keypoints
        with self.timer("keypoints"):
            if kc.method == "uniform":
                return uniform_keypoints(object_points, kc.source_spacing, kc.max_source)
            return object_keypoints(source.keypoint_volume(), source.response(), object_points,
                                    self.cfg.geometry.harris)

    def localize(self, source: SceneGeometry, object_points: np.ndarray, target: TargetIndex,
                 instance: int = 0) -> ObjectPose:
        """The pose of one object of ``source`` (given by its points) in the indexed target."""
        kp = self.object_keypoints(source, object_points)
        t = time.perf_counter()
        feats = self.descriptor.compute(source, kp)
        self.timer.add("descriptors", time.perf_counter() - t, len(kp))
        with self.timer("matching"):
            si, ti, _ = match_features(feats, target.features, self.cfg.k, self.cfg.mutual)
        with self.timer("ransac"):
            rc = RansacConfig(**{**self.cfg.ransac.__dict__,
                                 "seed": self.cfg.ransac.seed * 100003 + int(instance),
                                 "candidates": self.cfg.candidates})
            res = ransac_rigid(kp[si], target.keypoints[ti], rc)
        T, inliers = res.transform, res.num_inliers
        obj = uniform_keypoints(object_points, self.cfg.geometry.cloud_voxel)
        if len(res.candidates) > 1:
            with self.timer("ransac"):
                T, mask = self._best_on_surface(target.geometry, obj, res.candidates,
                                                rc.threshold)
                inliers = int(mask.sum())
        fitness = 0.0
        coarse = T.copy()
        if self.cfg.refine == "icp" and res.success:
            with self.timer("refine"):
                pts, nrm = target.geometry.cloud()
                T, fitness = icp_refine(obj, pts, nrm, T, self.cfg.icp_distance,
                                        tree=target.geometry.cloud_tree())
        return ObjectPose(instance, T, inliers, len(si), len(kp), fitness, coarse,
                          (kp[si], target.keypoints[ti]))

    @staticmethod
    def _best_on_surface(target: SceneGeometry, obj: np.ndarray, candidates: list,
                         threshold: float) -> tuple[np.ndarray, np.ndarray]:
        """The hypothesis that puts the largest share of ``obj`` within ``threshold`` of the
        rescan's points (the first among equals)."""
        tree = target.cloud_tree()
        shares = []
        for T, _ in candidates:
            d, _ = tree.query(apply_transform(T, obj), distance_upper_bound=threshold)
            shares.append(float(np.mean(d < threshold)))
        return candidates[int(np.argmax(shares))]
