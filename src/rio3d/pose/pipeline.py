"""Re-localizing the changed objects of one (reference, rescan) pair from a dataset."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import Dataset
from rio3d.dataset.scan import LABELS_FILE
from rio3d.descriptors.base import Descriptor, has_turned_views
from rio3d.descriptors.fpfh import FPFH_IMPLEMENTATION
from rio3d.descriptors.store import FeatureStore
from rio3d.errors import DatasetError
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import quarter_residual_rad, rotation_z, yaw_rad
from rio3d.pose.changes import ChangeConfig, SceneChanges, detect_changes, reference_side
from rio3d.pose.relocalize import ObjectPose, Relocalizer, RelocalizerConfig, TargetIndex
from rio3d.pose.search import SearchConfig
from rio3d.utils.threads import one_blas_thread, tree_query
from rio3d.utils.timing import Timer
from rio3d.volumes.scene import SceneGeometry


@dataclass
class PairResult:
    """The poses found for one pair, as predictions."""

    reference: str
    rescan: str
    poses: list[ObjectPose]
    changes: SceneChanges | None = None
    """The pair's change masks, where the pipeline used them (for diagnostics)."""

    def predictions(self) -> list[Prediction]:
        return [Prediction(self.reference, self.rescan, p.instance, p.transform, p.score)
                for p in self.poses]


def default_instances(ds: Dataset, rescan_id: str) -> list[int]:
    """The instances to re-localize in a rescan: its rigid entries (transforms need not be
    known: a stripped test split still names them)."""
    return [e.instance_reference for e in ds.rescan(rescan_id).rigid]


def change_inputs(ref_scan, G_ref: SceneGeometry, G_res: SceneGeometry,
                  keypoints: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`rio3d.pose.changes.detect_changes` reads of a pair: the reference's cloud
    (points, normals) labelled by its segmentation (each cloud point takes the instance of
    the nearest labelled vertex; kept on ``G_ref``), the rescan's cloud, and the rescan
    keypoints ``keypoints`` with their normals."""
    ref_pts, ref_nrm = G_ref.cloud()
    key = ("cloud-instances", str(ref_scan.path))  # once per reference, for all its rescans
    if key not in G_ref.cache:
        labels = ref_scan.labels
        _, j = tree_query(NearestTree(labels.vertices), ref_pts)
        G_ref.cache[key] = np.asarray(labels.object_id[j], np.int64)
    res_pts, res_nrm = G_res.cloud()
    kp = np.asarray(keypoints, np.float64)
    return (ref_pts, ref_nrm, G_ref.cache[key], res_pts, res_nrm, kp, G_res.normals_at(kp))


def scene_changes(ref_scan, G_ref: SceneGeometry, G_res: SceneGeometry, keypoints: np.ndarray,
                  cfg: ChangeConfig, store: FeatureStore | None = None
                  ) -> tuple[SceneChanges | None, bool]:
    """The change masks of a pair (:func:`rio3d.pose.changes.detect_changes` on
    :func:`change_inputs`), and whether they were read from ``store``: with a store, masks
    of the same inputs and settings are computed once and read back in later runs."""
    from rio3d.utils.config import config_to_dict

    inputs = change_inputs(ref_scan, G_ref, G_res, keypoints)

    def detect() -> SceneChanges | None:
        # the reference's coarse cloud and features, grids and tree, once for all its rescans
        key = ("changes-reference", cfg.voxel, cfg.feature_radius, cfg.coarse_spacing)
        if key not in G_ref.cache:
            G_ref.cache[key] = reference_side(inputs[0], inputs[1], cfg, G_ref.cloud_tree())
        return detect_changes(*inputs, cfg, G_res.cloud_tree(), G_ref.cache[key])

    if store is None:
        return detect(), False

    def compute() -> dict[str, np.ndarray]:
        found = detect()
        return {"found": np.array(found is not None),
                **({} if found is None else found.to_arrays())}

    # the alignment's features come from FPFH: its implementation is part of the key
    settings = {"changes": config_to_dict(cfg), "fpfh": FPFH_IMPLEMENTATION}
    arrays, read = store.arrays("changes", settings, inputs, compute)
    return (SceneChanges.from_arrays(arrays) if bool(arrays["found"]) else None), read


def _pair_changes(ref_scan, G_ref: SceneGeometry, G_res: SceneGeometry, keypoints: np.ndarray,
                  cfg: ChangeConfig, store: FeatureStore | None = None
                  ) -> tuple[SceneChanges | None, float, bool]:
    """:func:`scene_changes`, computed once per (reference, rescan geometry, settings,
    keypoints) and kept on the rescan's geometry, so that the methods of a benchmark share it;
    with the seconds it took, which each method is charged (what it would pay alone), and
    whether it was read from ``store``."""
    import time

    from rio3d.utils.config import config_to_dict
    from rio3d.utils.digest import array_digest

    key = ("changes", G_ref.name, G_ref.content_digest(), repr(config_to_dict(cfg)),
           array_digest(np.asarray(keypoints, np.float64)))
    if key not in G_res.cache:
        t = time.perf_counter()
        found, read = scene_changes(ref_scan, G_ref, G_res, keypoints, cfg, store)
        G_res.cache[key] = (found, time.perf_counter() - t, read)
    return G_res.cache[key]


def index_rescan(reloc: Relocalizer, ref_scan, G_ref: SceneGeometry, G_res: SceneGeometry,
                 instances: Sequence[int]) -> TargetIndex:
    """The rescan's keypoints and features as the pipeline indexes them. With the change
    masks (``reloc.cfg.changes``), the masks come first (timed as ``changes``, or as
    ``feature_cache`` where read from the re-localizer's store), and only the keypoints
    where some of ``instances`` may lie are described, at most ``max_target`` of them; the
    cap applies to those, not to the rescan's keypoints."""
    masked = reloc.cfg.changes.mode == "mask"
    keypoints = reloc.target_keypoints(G_res, capped=not masked)
    changes = rows = None
    if masked:
        changes, seconds, read = _pair_changes(ref_scan, G_ref, G_res, keypoints,
                                               reloc.cfg.changes, reloc.store)
        reloc.timer.add("feature_cache" if read else "changes", seconds)
        rows = np.arange(len(keypoints)) if changes is None else \
            changes.allowed_rows(instances)
    target = reloc.index_target(G_res, keypoints, rows)
    target.changes = changes
    return target


def aligned_source(G_ref: SceneGeometry, changes: SceneChanges | None,
                   object_points: Sequence[np.ndarray]
                   ) -> tuple[SceneGeometry, np.ndarray] | None:
    """The reference turned by the pair's room turn (the turn about the vertical of the
    change masks' alignment) less its nearest quarter turn, with its volumes only around the
    objects' points, and that turn's 3x3 rotation (``RelocalizerConfig.learned_align``).
    None without an alignment, without objects, or for volumes fused from a sequence."""
    if changes is None or G_ref.sequence is not None or len(object_points) == 0:
        return None
    angle = quarter_residual_rad(yaw_rad(changes.alignment[:3, :3]))
    R = rotation_z(angle)
    G = G_ref.turned(angle)
    G.restrict_volumes(np.concatenate(object_points) @ R.T)
    return G, R


@one_blas_thread()
def relocalize_pair(ds: Dataset, reference: str, rescan: str,
                    descriptor: Descriptor | Sequence[Descriptor],
                    cfg: RelocalizerConfig | None = None, instances: list[int] | None = None,
                    geometries: dict[str, SceneGeometry] | None = None,
                    timer: Timer | None = None, search: SearchConfig | None = None,
                    volume_points: np.ndarray | None = None,
                    store: FeatureStore | None = None) -> PairResult:
    """Find the poses of reference instances in a rescan.

    numpy's BLAS runs on one thread meanwhile (:func:`one_blas_thread`): OpenBLAS's products
    differ in their last bits between thread counts, and the poses must not.

    Args:
        ds: the dataset.
        reference, rescan: scan ids (the rescan must belong to the reference's scene).
        descriptor: the method: one descriptor, or the descriptors of a combination (none
            for the search alone).
        instances: reference instance ids (default: the rescan's rigid entries).
        geometries: a cache of :class:`SceneGeometry` by scan id, shared between methods and
            pairs of a scene (filled as needed).
        timer: collects seconds per stage (``geometry``, ``keypoints``, ``descriptors``,
            ``feature_cache``, ``changes``, ``matching``, ``ransac``, ``search``,
            ``refine``).
        search: the correspondence-free search's settings, for a method that has it
            (:func:`rio3d.pose.methods.method_components`).
        volume_points: reference points that its volumes must reach (default: the
            instances' points). The reference's volumes are built only around them
            (:meth:`SceneGeometry.restrict_volumes`); a caller that shares ``geometries``
            between pairs passes the points of all of them, so that the volumes are built
            once.
        store: where features are read from and kept between runs (None: computed).

    Raises:
        DatasetError: unknown ids, a rescan of another scene, an instance without labelled
            vertices in the reference.
    """
    cfg = cfg or RelocalizerConfig()
    timer = timer or Timer()
    scene = ds.scene_of(rescan)
    ds.rescan(rescan)
    if scene.reference != reference:
        raise DatasetError(ds.root / "3RScan.json",
                           f"{rescan} is a rescan of {scene.reference}, not of {reference}")
    if instances is None:
        instances = default_instances(ds, rescan)
    geometries = {} if geometries is None else geometries
    ref_scan = ds.scan(reference)
    with timer("geometry"):
        for sid in (reference, rescan):
            if sid not in geometries:
                geometries[sid] = SceneGeometry.from_scan(ds.scan(sid), cfg.geometry)
        G_ref, G_res = geometries[reference], geometries[rescan]
        for G in (G_ref, G_res):  # build what the pipeline needs up front, so it is timed
            G.cloud()
            if cfg.keypoints.method == "harris":
                G.response()
        points = {}  # (reading the reference's labels PLY, the first time)
        for inst in instances:
            points[inst] = ref_scan.instance_points(inst)
            if len(points[inst]) == 0:
                raise DatasetError(ref_scan.path / LABELS_FILE,
                                   f"instance {inst} has no labelled vertex")
    if volume_points is None and points:
        volume_points = np.concatenate(list(points.values()))
    if volume_points is not None:
        G_ref.restrict_volumes(volume_points)
    reloc = Relocalizer(descriptor, cfg, timer, search, store)
    target = index_rescan(reloc, ref_scan, G_ref, G_res, instances)
    if cfg.learned_align == "room" and any(map(has_turned_views, reloc.descriptors)):
        target.aligned = aligned_source(G_ref, target.changes, list(points.values()))
    poses = [reloc.localize(G_ref, points[inst], target, inst) for inst in instances]
    return PairResult(reference, rescan, poses, target.changes)
