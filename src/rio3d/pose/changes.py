"""What stayed put between a reference scan and its rescan, found from the scans alone.

Most of a rescanned room is where it was: walls, floor and most furniture. Once the rescan
is aligned to the reference, every rescan surface that the reference already had at the same
place, with the same orientation, is explained by the reference; the instance of the
reference that explains it is known from the reference's segmentation. A moved object can
only be found where the rescan shows surface that the reference did not have, or where the
object itself was (a nudge). A hypothesis that lays it onto another, unmoved object (a second
cushion of the same design, the shelf it used to stand beside) is wrong however well the
shapes agree, and its matches there are distractors.

:func:`detect_changes` finds the alignment without any ground truth: FPFH on both scans'
clouds at a coarse voxel, nearest neighbours, gravity-aware RANSAC (a turn about the
vertical and a translation; rooms are gravity aligned), the best of its hypotheses after
point-to-plane ICP (which allows the small tilt between scans). The test split of 3RScan
strips the rescans' alignment, so it must be estimated. Where the alignment explains too
little of the reference (``min_fitness``), nothing is masked.

The re-localizer uses it in two places (``RelocalizerConfig.changes``): each object is
matched only to rescan keypoints not explained by another reference instance, and the
verifier counts an object point as on the rescan's surface only where that surface is not
explained by another instance. Every descriptor gets the same masks: this is part of the
shared pose stage.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from rio3d.descriptors.fpfh import fpfh_features
from rio3d.errors import UsageError
from rio3d.geometry.icp import icp_refine, icp_refine_many
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.transforms import apply_transform, invert_transform
from rio3d.pose.matching import match_features
from rio3d.pose.ransac import RansacConfig, ransac_rigid
from rio3d.utils.config import check_choice
from rio3d.utils.threads import tree_query
from rio3d.volumes.keypoints import capped_rows, uniform_keypoints
from rio3d.volumes.scene import voxel_down

UNEXPLAINED = -1
"""The label of a rescan point that no reference surface explains (new or moved surface)."""


@dataclass
class ChangeConfig:
    """Settings of the change masks.

    Attributes:
        mode: ``mask`` (align the scans and mask what the reference explains) or ``off``.
        voxel: the clouds' voxel for the alignment's features (metres).
        feature_radius: FPFH's radius at that voxel (metres).
        ransac_threshold: the alignment's RANSAC inlier distance (metres).
        distance: a rescan point within this distance of the aligned reference surface...
        normal_cos: ...with normals agreeing to this cosine is explained by it.
        min_fitness: the least share of the reference's points the alignment must explain;
            below it nothing is masked.
        mutual: keep only mutual nearest neighbours among the alignment's matches (one
            way is enough in a room that mostly stayed, and costs less).
        max_matches: the alignment matches at most this many of the reference's coarse
            points (a seeded random choice), and RANSAC fits only their matches: a room
            that mostly stayed needs far fewer, and the cost of matching and of scoring
            each hypothesis grows with them. 0: every point.
        coarse_spacing: the first fine ICP round (at three times ``distance``) fits the
            reference's points on this grid (metres); the last one, at ``distance``, fits
            them on the 5 cm grid.
        merge: RANSAC's candidates are refined on the coarse clouds together, and one that
            comes within this distance (metres, at every point) of a better-ranked one
            stops there and shares its end (``merge`` of
            :func:`~rio3d.geometry.icp.icp_refine_many`; 0: each refined to its own end).
            In a room that mostly stayed they all reach one pose.
        icp_tolerance: the fine ICP rounds stop once a step moves less than this (metres,
            and radians).
        seed: the alignment's RANSAC seed (and that of the choice of points).
    """

    mode: Literal["off", "mask"] = "mask"
    voxel: float = 0.1
    feature_radius: float = 0.5
    ransac_threshold: float = 0.2
    distance: float = 0.04
    normal_cos: float = 0.5
    min_fitness: float = 0.4
    mutual: bool = False
    max_matches: int = 2000
    coarse_spacing: float = 0.1
    merge: float = 0.005
    icp_tolerance: float = 1e-5
    seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes and values out of range (:class:`~rio3d.errors.UsageError`)."""
        check_choice("ChangeConfig", "mode", self.mode, ("off", "mask"))
        for name in ("voxel", "feature_radius", "ransac_threshold", "distance",
                     "coarse_spacing", "icp_tolerance"):
            if not getattr(self, name) > 0:
                raise UsageError(f"ChangeConfig.{name} must be above 0")
        if self.max_matches < 0:
            raise UsageError("ChangeConfig.max_matches must not be negative (0: all)")
        if self.merge < 0:
            raise UsageError("ChangeConfig.merge must not be negative (0: off)")
        if not 0 <= self.min_fitness <= 1 or not -1 <= self.normal_cos <= 1:
            raise UsageError("ChangeConfig.min_fitness must lie in [0, 1] and .normal_cos in "
                             "[-1, 1]")


@dataclass
class SceneChanges:
    """The estimated alignment of a pair and, for rescan points, which reference instance
    explains each (:data:`UNEXPLAINED` where none does; 0 for reference surface without an
    instance)."""

    alignment: np.ndarray
    """Reference-to-rescan 4x4 transform (the pose of an object that did not move)."""
    fitness: float
    """The share of the reference's cloud that the aligned rescan explains."""
    keypoint_labels: np.ndarray = field(repr=False)
    """Per rescan keypoint (of the target index)."""
    cloud_labels: np.ndarray = field(repr=False)
    """Per point of the rescan's down-sampled cloud."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fields as named arrays (for a file; :meth:`from_arrays` reads them back)."""
        return {"alignment": self.alignment, "fitness": np.array(self.fitness),
                "keypoint_labels": self.keypoint_labels, "cloud_labels": self.cloud_labels}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SceneChanges:
        """The masks from the arrays of :meth:`to_arrays`."""
        return cls(np.asarray(arrays["alignment"], np.float64), float(arrays["fitness"]),
                   np.asarray(arrays["keypoint_labels"]), np.asarray(arrays["cloud_labels"]))

    def allowed_keypoints(self, instance: int) -> np.ndarray:
        """Rescan keypoints where ``instance`` may lie: not explained by another instance."""
        return allowed(self.keypoint_labels, instance)

    def allowed_rows(self, instances: Sequence[int]) -> np.ndarray:
        """The sorted rows of the rescan keypoints where any of ``instances`` may lie: all
        that their matching reads, so the only ones a descriptor need describe."""
        mask = np.zeros(len(self.keypoint_labels), bool)
        for inst in instances:
            mask |= self.allowed_keypoints(inst)
        return np.flatnonzero(mask)

    def allowed_cloud(self, instance: int) -> np.ndarray:
        """The same for the points of the rescan's cloud."""
        return allowed(self.cloud_labels, instance)


def allowed(labels: np.ndarray, instance: int) -> np.ndarray:
    """Where ``instance`` may lie among points with these labels: where nothing, or the
    instance itself, explains them."""
    return (labels == UNEXPLAINED) | (labels == instance)


def coarse_features(points: np.ndarray, normals: np.ndarray, cfg: ChangeConfig | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A scan's cloud at the alignment's voxel and its FPFH there: ``(points, normals,
    features)``, what :func:`align_scans` matches."""
    cfg = cfg or ChangeConfig()
    a, an = voxel_down(points, normals, cfg.voxel)
    return a, an, fpfh_features(a, an, cfg.feature_radius)


FINE_SPACING = 0.05
"""The grid (metres) of the reference points that the alignment's last ICP round fits and
its fitness counts."""


@dataclass
class ReferenceSide:
    """What :func:`align_scans` and :func:`explaining_instance` read of a reference beyond
    its cloud, computed once for all its rescans (:func:`reference_side`)."""

    coarse: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False)
    """:func:`coarse_features` of the reference's cloud."""
    coarse_grid: np.ndarray = field(repr=False)
    """The cloud's points on the ``coarse_spacing`` grid (the first fine ICP round's)."""
    fine_grid: np.ndarray = field(repr=False)
    """The cloud's points on the :data:`FINE_SPACING` grid (the last round's)."""
    tree: NearestTree = field(repr=False)
    """A KD-tree of the cloud's points: rescan points are labelled in the reference's frame."""


def reference_side(points: np.ndarray, normals: np.ndarray, cfg: ChangeConfig | None = None,
                   tree: NearestTree | None = None) -> ReferenceSide:
    """The :class:`ReferenceSide` of a reference's cloud (``tree``: its KD-tree, where one
    was built already)."""
    cfg = cfg or ChangeConfig()
    return ReferenceSide(coarse_features(points, normals, cfg),
                         uniform_keypoints(points, cfg.coarse_spacing),
                         uniform_keypoints(points, FINE_SPACING),
                         tree if tree is not None else NearestTree(points))


def align_scans(ref_points: np.ndarray, ref_normals: np.ndarray, res_points: np.ndarray,
                res_normals: np.ndarray, cfg: ChangeConfig | None = None,
                res_tree: NearestTree | None = None, reference: ReferenceSide | None = None
                ) -> tuple[np.ndarray, float]:
    """The reference-to-rescan transform of a pair of scans of one room, and its fitness
    (the share of the reference points on the :data:`FINE_SPACING` grid within
    ``cfg.distance`` of a rescan point). ``reference``: the reference's
    :func:`reference_side` with the same ``cfg``, when already computed (the same result,
    less time)."""
    cfg = cfg or ChangeConfig()
    reference = reference or reference_side(ref_points, ref_normals, cfg)
    a, _, fa = reference.coarse
    b, bn, fb = coarse_features(res_points, res_normals, cfg)
    if len(a) < 3 or len(b) < 3:
        return np.eye(4), 0.0
    # one match per point one way, so choosing points is choosing matches; mutual matches
    # are chosen after matching, since they depend on every point
    rows = capped_rows(len(a), cfg.max_matches or None, cfg.seed)
    if cfg.mutual:
        si, ti, _ = match_features(fa, fb, k=1, mutual=True)
        keep = np.isin(si, rows)
        si, ti = si[keep], ti[keep]
    else:  # the nearest rescan feature of each, by a KD-tree of the rescan's features
        # (exact, in float64; at a room's 10,000 coarse points it takes half the time of
        # match_features' distance matrix, and the alignment came out the same to 1e-14 m
        # on the 37 development pairs)
        si = rows
        _, ti = tree_query(NearestTree(fb), fa[rows])
    r = ransac_rigid(a[si], b[ti], RansacConfig(dof=4, threshold=cfg.ransac_threshold,
                                                candidates=5, seed=cfg.seed))
    if not r.success:
        return np.eye(4), 0.0
    # each hypothesis refined on the coarse clouds; the best one then on the fine ones
    coarse_tree = NearestTree(b)
    best, best_fit = np.eye(4), -1.0
    for T, fit in icp_refine_many(a, b, bn, [T for T, _ in r.candidates], 1.5 * cfg.voxel, 15,
                                  tree=coarse_tree, merge=cfg.merge):
        if fit > best_fit:
            best, best_fit = T, fit
    tree = res_tree if res_tree is not None else NearestTree(res_points)
    T, _ = icp_refine(reference.coarse_grid, res_points, res_normals, best, 3 * cfg.distance,
                      15, tree=tree, tolerance=cfg.icp_tolerance)
    # its fitness: the share of those points within the distance of the rescan
    return icp_refine(reference.fine_grid, res_points, res_normals, T, cfg.distance, 15, tree=tree,
                      tolerance=cfg.icp_tolerance)


def explaining_instance(points: np.ndarray, normals: np.ndarray, alignment: np.ndarray,
                        ref_points: np.ndarray, ref_normals: np.ndarray,
                        ref_instances: np.ndarray, cfg: ChangeConfig | None = None,
                        ref_tree: NearestTree | None = None) -> np.ndarray:
    """For rescan ``points`` (with unit ``normals``): the instance of the reference point
    that explains each (the nearest aligned reference point within ``cfg.distance`` whose
    normal agrees), or :data:`UNEXPLAINED`. The rescan points are carried into the
    reference's frame (a rigid motion keeps distances and angles), so that ``ref_tree``, a
    KD-tree of ``ref_points`` built once for all the reference's rescans, serves them."""
    cfg = cfg or ChangeConfig()
    inverse = invert_transform(alignment)
    back = apply_transform(inverse, np.asarray(points, np.float64))
    tree = ref_tree if ref_tree is not None else NearestTree(ref_points)
    d, j = tree_query(tree, back, distance_upper_bound=cfg.distance)
    found = np.isfinite(d)
    jj = np.where(found, j, 0)
    back_n = np.asarray(normals) @ inverse[:3, :3].T
    agree = np.einsum("ij,ij->i", back_n, np.asarray(ref_normals)[jj]) >= cfg.normal_cos
    return np.where(found & agree, np.asarray(ref_instances, np.int64)[jj], UNEXPLAINED)


def detect_changes(ref_points: np.ndarray, ref_normals: np.ndarray, ref_instances: np.ndarray,
                   res_points: np.ndarray, res_normals: np.ndarray, keypoints: np.ndarray,
                   keypoint_normals: np.ndarray, cfg: ChangeConfig | None = None,
                   res_tree: NearestTree | None = None, reference: ReferenceSide | None = None
                   ) -> SceneChanges | None:
    """Align the scans and label the rescan's cloud points and keypoints by the reference
    instance that explains them; None where the alignment explains less than
    ``cfg.min_fitness`` of the reference.

    Args:
        ref_points, ref_normals, ref_instances: the reference's down-sampled cloud and the
            instance of each of its points (0 for none).
        res_points, res_normals: the rescan's down-sampled cloud.
        keypoints, keypoint_normals: the rescan keypoints that objects are matched to.
        reference: the reference's :func:`reference_side`, when already computed.
    """
    cfg = cfg or ChangeConfig()
    reference = reference or reference_side(ref_points, ref_normals, cfg)
    T, fit = align_scans(ref_points, ref_normals, res_points, res_normals, cfg, res_tree,
                         reference)
    if fit < cfg.min_fitness:
        return None
    # both point sets in one query of one tree of the aligned reference
    labels = explaining_instance(np.concatenate([keypoints, res_points]),
                                 np.concatenate([keypoint_normals, res_normals]), T,
                                 ref_points, ref_normals, ref_instances, cfg, reference.tree)
    return SceneChanges(T, fit, labels[:len(keypoints)], labels[len(keypoints):])
