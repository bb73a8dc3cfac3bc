"""The re-localizer's settings: where keypoints are taken, and every stage's configuration
(:class:`RelocalizerConfig`), which the command line, the benchmark and the re-localizer
share."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from rio3d.descriptors.base import check_voxel
from rio3d.errors import UsageError
from rio3d.geometry.icp import check_icp_settings
from rio3d.pose.changes import ChangeConfig
from rio3d.pose.matching import MatchColorConfig
from rio3d.pose.ransac import RansacConfig
from rio3d.pose.verify import VerifyConfig
from rio3d.utils.config import check_choice
from rio3d.utils.device import DEVICES, PRECISIONS
from rio3d.volumes.scene import GeometryConfig


@dataclass
class KeypointConfig:
    """Where descriptors are computed.

    Attributes:
        method: ``uniform`` (one point per cell of a grid over the surface; repeatable by
            construction) or ``harris`` (Harris 3D maxima on the TSDF, as in the paper).
        source_spacing, target_spacing: grid spacing of ``uniform`` (metres).
        max_source, max_target: caps per object and on the rescan keypoints described (with
            the change masks, among those where some object may lie; without them, on the
            rescan's keypoints).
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
        k: target neighbours per source keypoint in descriptor space (5; the first waves
            used 3, and 5 finds more of the objects' true partners on the development
            sets for every descriptor: docs/benchmarks.md).
        mutual: keep only mutual nearest neighbours.
        match_hubs: > 0 also matches every set of an object's features a second time,
            ranking each object keypoint's neighbours by their squared descriptor distance
            less this many times the rescan feature's hub score (its mean squared distance
            to its 10 nearest among the set's features: small where one rescan feature lies
            near many of the object's; the hub penalty of CSLS, whose own weight is 0.5,
            :func:`~rio3d.pose.matching.match_features`), as a set of its own with its own
            RANSAC. A learned descriptor maps some rescan places near whole objects, which
            then take every nearest-neighbour match; the second set keeps their partners.
            1 (the default, chosen on the development sets: docs/benchmarks.md, "Matches
            ranked with the hub penalty"); 0: one set.
        match_spread: > 0 keeps, of each object keypoint's descriptor neighbours (the
            ``match_color.neighbours`` nearest, after the colour gate), the first ``k``
            that lie at least this far apart in the rescan (metres), so that its matches
            name ``k`` places rather than one place ``k`` times
            (:func:`~rio3d.pose.matching.spread_per_source`); 0: the ``k`` nearest.
        ransac: RANSAC settings (its seed is combined with the instance id; its number of
            candidates is ``candidates``). By default gravity-aware: ``dof=4`` fits a turn
            about the vertical from 2-point samples, and ICP then allows the small tilts of
            real objects (6-DoF RANSAC, ``dof=6``, is the paper's).
        candidates: RANSAC returns this many of its best distinct hypotheses and the one that
            ``verify`` scores best wins (by default the one that puts the most of the
            object's points onto the rescan's surface, as in Open3D's registration); 1 keeps
            RANSAC's own choice (the most correspondence inliers).
        verify: how the hypotheses are scored (see :mod:`rio3d.pose.verify`); by default
            the free-space score; the 3 best hypotheses, each also at its three other
            quarter turns about the vertical, refined by ICP and scored again; the shipped
            ranker (:mod:`rio3d.pose.ranker`) then chooses among those 12 refined poses
            (``ranker="off"``: the best score wins, and ``tie_margin`` can give near ties
            to the pose that turns the object least against the pair's alignment).
        refine: ``icp`` refines the RANSAC pose by point-to-plane ICP of the object's points
            against the rescan; ``none`` keeps the paper's RANSAC + Kabsch pose.
        icp_distance: ICP correspondence distance (metres).
        icp_pivot: the point ICP's small rotations are taken about: ``centroid`` (the
            default: the object's points, with damped steps, so that an object whose fit
            leaves a turn free, a vase, is not carried off) or ``origin`` (the scan's frame,
            the first waves'; :func:`~rio3d.geometry.icp.icp_refine`).
        icp_hold: with ``icp_pivot="centroid"``, > 0 holds each refined pose to its
            hypothesis along the motions the fit leaves free (this weight per paired point,
            in place of the step damping; :func:`~rio3d.geometry.icp.icp_refine`); 0: off.
        combine: for a combination of descriptors, ``hypotheses`` (RANSAC on each
            descriptor's matches, the verification chooses among all their hypotheses) or
            ``matches`` (one RANSAC on the union of the matches).
        learned_evaluation: how the learned descriptors are computed: ``patch`` (one patch
            per keypoint, at the keypoint), ``dense`` (the RIO networks' early layers once
            over each scan, keypoints moved to a 3.75 cm lattice: several times faster for
            keypoints dense in the volume, :mod:`rio3d.descriptors.dense`) or ``auto`` (the
            default: ``dense`` for weights trained on lattice-centred patches, ``patch`` for
            others;
            :func:`rio3d.descriptors.learned.evaluation_for`).
        device: where the learned descriptors' networks run: ``cpu`` (the default; the
            only one with byte-identical results for any thread count), ``cuda`` or
            ``auto`` (:mod:`rio3d.utils.device`). The rest of the pipeline runs on the CPU.
        learned_precision: the number format of the learned networks: ``fp32`` (the
            default) or ``bf16`` (bfloat16: faster on CPUs with AMX or AVX512-BF16, refused
            on others; features that agree with fp32's closely, not to the bit;
            :class:`~rio3d.descriptors.learned.LearnedDescriptor`).
        match_color: colour-gated matching (:class:`MatchColorConfig`): by default an object
            keypoint is matched only to rescan keypoints of its colour.
        changes: the change masks (:mod:`rio3d.pose.changes`): with ``mode="mask"`` (the
            default) the pair's scans are aligned, each object is matched only to rescan
            keypoints that no other reference instance explains, and the verifier counts
            only such surface.
        fpfh_voxel: the voxel of the cloud FPFH is computed on (metres, ``FPFH.voxel``):
            5 cm by default, where FPFH costs about a seventh of its time on the scan's 2.5 cm
            cloud, with the same recall on the development sets within the RANSAC seeds'
            spread (docs/benchmarks.md, "FPFH on a cloud of its own"); None: the scan's
            down-sampled cloud (``geometry.cloud_voxel``, the one the pose stage fits to).
        learned_turns: with 2 or 4 (the default), each object's keypoints are also
            described by the learned descriptors with their patches turned about the
            vertical by every multiple of 360/N degrees (exact quarter turns of the patch
            grid), each turn is matched on its own, RANSAC runs on each turn's matches, and
            the verifier chooses among all their hypotheses, as for a combination of
            descriptors. The networks are not invariant to turns (FPFH and SHOT are, by
            construction); on the development sets the gain came mostly where the object
            had turned little, so it acts as several views of each patch more than as
            invariance (docs/benchmarks.md, "Learned descriptors on turned patches"). 1:
            described once, unturned (the paper; less time per pair). Descriptors without
            turned features (FPFH, SHOT) are described once whatever it says.
        learned_pool: how the turned views of ``learned_turns`` are used. ``sets`` (the
            default: each view matched and searched on its own, as described above) or
            ``mean`` (the views' features averaged per keypoint,
            :func:`~rio3d.pose.matching.mean_view`, and matched as one set: one RANSAC
            instead of one per view). The shipped rio finds about as many true matches in
            every view of an object whatever its turn, and with ``mean`` finds as many
            objects on the development sets in less time; rio-static and 3dmatch find
            fewer, so it is off (docs/benchmarks.md, "The turned views averaged"). The
            verifier's feature agreement keeps the unturned features either way.
        learned_align: where the learned descriptors' turns start. ``off`` (the default):
            from the reference's own axes. ``room``: from the pair's room turn, the turn
            about the vertical of the change masks' alignment (``changes``; no ground
            truth), less its nearest quarter turn: the turned views are described on the
            reference turned by that remainder (:meth:`SceneGeometry.turned`, volumes of
            its own around the pair's objects), so that an object that did not turn in
            the room sees its patches as the rescan's own axes cut them. Without an
            alignment (masks off, or one that explains too little), or for volumes fused
            from a sequence, the turns start from the reference's axes. The verifier's
            feature agreement keeps the unturned features.
        learned_context: what the learned descriptors' object patches hold. ``scene`` (the
            default): the reference as scanned, the object with what lay around it.
            ``object``: the object's own surface alone (:meth:`SceneGeometry.part` of its
            labelled vertices), since what lay around it is not where it went. ``both``:
            each view of both, matched and searched on its own (twice the match sets). An
            object whose points are not the scan's vertices keeps ``scene``. With
            ``object``, the verifier's feature agreement reads the object's own features.
        match_weights: how RANSAC weighs each match by how distinctive it is
            (:func:`~rio3d.pose.matching.match_weights`: its descriptor distance against the
            farthest of the neighbours its keypoint looked at): ``sample`` (minimal samples
            drawn in proportion), ``score`` (a hypothesis ranked by its inliers' summed
            weights), ``both``, or ``off`` (the default: every match alike). Look-alike
            surfaces (a wall, a flat side) give matches about as near as the crowd, so their
            many inliers weigh little. Not with ``pooled_inliers``.
        pooled_inliers: with several sets of matches (``learned_turns``, or a combination
            with ``combine="hypotheses"``), each set's RANSAC draws its samples from its own
            matches but counts inliers over every set's
            (:func:`~rio3d.pose.ransac.ransac_sets`); False: over its own (the default).
    """

    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    keypoints: KeypointConfig = field(default_factory=KeypointConfig)
    k: int = 5
    mutual: bool = False
    match_hubs: float = 1.0
    match_spread: float = 0.0
    ransac: RansacConfig = field(default_factory=lambda: RansacConfig(dof=4))
    candidates: int = 10
    verify: VerifyConfig = field(default_factory=lambda: VerifyConfig(
        "free-space", refine_top=3, turns=4, ranker="shipped"))
    refine: Literal["icp", "none"] = "icp"
    icp_distance: float = 0.05
    icp_pivot: Literal["origin", "centroid"] = "centroid"
    icp_hold: float = 0.0
    match_color: MatchColorConfig = field(default_factory=MatchColorConfig)
    combine: Literal["hypotheses", "matches"] = "hypotheses"
    learned_evaluation: Literal["auto", "patch", "dense"] = "auto"
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    learned_precision: Literal["fp32", "bf16"] = "fp32"
    changes: ChangeConfig = field(default_factory=ChangeConfig)
    learned_turns: int = 4
    learned_pool: Literal["sets", "mean"] = "sets"
    learned_align: Literal["off", "room"] = "off"
    learned_context: Literal["scene", "object", "both"] = "scene"
    fpfh_voxel: float | None = 0.05
    match_weights: Literal["off", "sample", "score", "both"] = "off"
    pooled_inliers: bool = False

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes, counts out of range, and a RANSAC candidate count set in
        the wrong place (:class:`~rio3d.errors.UsageError`). Also run by the re-localizer,
        so that a config changed after it was made is checked too."""
        check_choice("RelocalizerConfig", "refine", self.refine, ("icp", "none"))
        check_icp_settings("RelocalizerConfig", self.icp_pivot, self.icp_hold,
                           ("icp_pivot", "icp_hold"))
        check_choice("RelocalizerConfig", "combine", self.combine, ("hypotheses", "matches"))
        check_choice("RelocalizerConfig", "learned_evaluation", self.learned_evaluation,
                     ("auto", "patch", "dense"))
        check_choice("RelocalizerConfig", "device", self.device, DEVICES)
        check_choice("RelocalizerConfig", "learned_precision", self.learned_precision,
                     PRECISIONS)
        check_choice("RelocalizerConfig", "learned_turns", self.learned_turns, (1, 2, 4))
        check_choice("RelocalizerConfig", "learned_pool", self.learned_pool, ("sets", "mean"))
        check_choice("RelocalizerConfig", "learned_align", self.learned_align, ("off", "room"))
        check_choice("RelocalizerConfig", "learned_context", self.learned_context,
                     ("scene", "object", "both"))
        check_choice("RelocalizerConfig", "match_weights", self.match_weights,
                     ("off", "sample", "score", "both"))
        if self.match_weights != "off" and self.pooled_inliers:
            raise UsageError("RelocalizerConfig.match_weights needs pooled_inliers off")
        check_voxel("RelocalizerConfig.fpfh_voxel", self.fpfh_voxel)
        if not (self.match_spread >= 0 and self.match_hubs >= 0):
            raise UsageError("RelocalizerConfig.match_spread and .match_hubs must not be "
                             "negative (0: off)")
        if self.k < 1 or self.candidates < 1:
            raise UsageError("RelocalizerConfig.k and .candidates must be at least 1")
        if self.ransac.candidates not in (1, self.candidates):
            raise UsageError("set the number of RANSAC hypotheses as RelocalizerConfig."
                             f"candidates ({self.candidates}), not RansacConfig.candidates "
                             f"({self.ransac.candidates})")
        self.keypoints.validate()
        self.geometry.validate()
        self.ransac.validate()
        self.verify.validate()
        self.changes.validate()
        self.match_color.validate()
