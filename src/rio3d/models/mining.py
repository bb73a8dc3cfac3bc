"""Training data for the patch networks (paper, section 4.3): from static to dynamic.

- Static pairs: the RGB-D sequence of a scan is cut into two sets of frames that do not
  overlap, each fused into its own TSDF volume; Harris 3D keypoints of the first are refined
  on the second (the strongest response within a small radius), and the pairs whose refined
  response clears a threshold are kept.
- Dynamic pairs: keypoints on each moved object of a reference scan, carried into the rescan
  by the ground-truth transform and refined there.
- Negatives: patches from other scenes' scans and from removed objects; and, per pair, a
  near negative: a patch of the positive's own scan 0.1 to 0.5 m from the positive
  (:data:`NEAR_NEGATIVES`), the look-alike neighbour that re-localization must tell apart
  (the training uses a share of them, ``TrainConfig.near_share``); and, per rescan, a room
  pool (:func:`room_patches`), among which training mines the look-alikes elsewhere in the
  room (``TrainConfig.room_share``). Every pair keeps where it was sampled.

Patches are sampled once for every patch kind the networks use (0.6 m and 1.2 m at 32^3 for
RIO, 0.3 m at 30^3 for 3DMatch), with a random turn about the vertical (and a small tilt) on
the positive side as rotation augmentation, and stored as 8-bit TSDF in a cache file keyed
on the data and the settings, so that it is never silently stale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rio3d.dataset.ply import LabelledMesh
from rio3d.dataset.records import Rescan
from rio3d.dataset.root import Dataset
from rio3d.errors import UsageError
from rio3d.geometry.rotations import axis_angle_matrix, rotation_z, yaw_rad
from rio3d.geometry.transforms import apply_transform
from rio3d.models.networks import VOXEL_OF_SCALE
from rio3d.models.patchset import kind_name, quantize
from rio3d.utils.config import check_choice, config_to_dict
from rio3d.volumes.fusion import fuse_sequence
from rio3d.volumes.keypoints import (
    HarrisConfig,
    detect_keypoints,
    harris_response,
    object_keypoints,
    refine_keypoints,
    uniform_keypoints,
)
from rio3d.volumes.patches import PatchSampler, lattice_points
from rio3d.volumes.scene import GeometryConfig, SceneGeometry
from rio3d.volumes.tsdf import TSDFVolume

DYNAMIC_KEYPOINTS = ("harris", "uniform")
"""How the dynamic stage picks its keypoint pairs (:class:`PairConfig`)."""

ROOM_PER_SCAN = 64
"""The room pool's patches per rescan that ``rio3d train --room-share`` asks for."""

NEAR_NEGATIVES = (0.1, 0.5)
"""How far a near negative lies from its positive (metres), in training and in Table 2's
``near`` protocol."""


def near_points(candidates: np.ndarray, centres: np.ndarray, rng: np.random.Generator,
                near: tuple[float, float] = NEAR_NEGATIVES) -> np.ndarray:
    """One of ``candidates`` per centre, drawn among those between ``near[0]`` and
    ``near[1]`` from it; a centre with none there takes the nearest candidate beyond
    ``near[0]`` (or any candidate, where none is that far)."""
    from scipy.spatial import cKDTree

    cand = np.asarray(candidates, np.float64)
    tree = cKDTree(cand)
    out = np.empty((len(centres), 3))
    for i, c in enumerate(np.asarray(centres, np.float64)):
        rows = np.asarray(tree.query_ball_point(c, near[1]), np.int64)
        d = np.linalg.norm(cand[rows] - c, axis=1) if len(rows) else np.zeros(0)
        rows = rows[d >= near[0]]
        if len(rows):
            out[i] = cand[rows[rng.integers(len(rows))]]
            continue
        d_all = np.linalg.norm(cand - c, axis=1)
        beyond = np.flatnonzero(d_all >= near[0])
        out[i] = cand[beyond[np.argmin(d_all[beyond])]] if len(beyond) else \
            cand[rng.integers(len(cand))]
    return out


@dataclass
class PairConfig:
    """How training pairs are made.

    Attributes:
        patches: the patch kinds sampled, ``(side in metres, voxels per side)``; each network
            uses some of them.
        keypoint_voxel: grid of the Harris response.
        harris: detector settings (denser than for re-localization: more pairs).
        refine_radius: search radius of the refinement (metres).
        min_response: refined responses below this share of the scan's median keypoint
            response are dropped.
        static_per_scan, dynamic_per_object, negatives_per_scan: caps.
        augment_deg: the positive patch turns by up to this about the vertical...
        tilt_deg: ...and tilts by up to this.
        near_negatives: also sample each pair's near negative (:func:`near_points`, on the
            positive's scan, turned as the positive is).
        dynamic_keypoints: how the dynamic stage picks its pairs: ``harris`` (the paper's:
            Harris 3D keypoints on the moved object, refined in the rescan) or ``uniform``
            (the pipeline's own keypoints, :func:`uniform_object_pairs`: object keypoints
            on a grid of ``uniform_spacing[0]``, each paired with the rescan keypoint, on a
            grid of ``uniform_spacing[1]``, nearest where the ground truth carries it).
        uniform_spacing: the grids of ``uniform`` pairs (metres; the defaults of
            re-localization's keypoints, ``rio3d.pose.config.KeypointConfig``).
        room_per_scan: the dynamic stage's room pool: patches at this many of each rescan's
            keypoints (:func:`room_patches`; 0, the default, for none; ``rio3d train
            --room-share`` asks for :data:`ROOM_PER_SCAN`), drawn from a stream of their own
            so that the pairs do not depend on it.
        lattice: centre every patch at the nearest point of the 3.75 cm lattice
            (:func:`rio3d.volumes.patches.lattice_points`), where dense evaluation
            (``--learned-evaluation dense``) describes each keypoint, so that the network
            learns the patches it will be given there.
        anchor_context: what the dynamic stage's anchor patches hold: ``scene`` (the
            reference as scanned, the default) or ``object`` (each moved object's own
            labelled surface alone, :meth:`SceneGeometry.part`: the patches re-localization
            describes with ``learned_context="object"``); the positives and negatives keep
            the rescan as scanned.
        seed: sampling seed.
    """

    patches: tuple[tuple[float, int], ...] = ((0.6, 32), (1.2, 32), (0.3, 30))
    keypoint_voxel: float = 0.0375
    harris: HarrisConfig = None  # type: ignore[assignment]
    refine_radius: float = 0.06
    min_response: float = 0.2
    static_per_scan: int = 250
    dynamic_per_object: int = 40
    negatives_per_scan: int = 120
    augment_deg: float = 180.0
    tilt_deg: float = 8.0
    near_negatives: bool = True
    dynamic_keypoints: str = "harris"
    uniform_spacing: tuple[float, float] = (0.04, 0.05)
    room_per_scan: int = 0
    lattice: bool = False
    anchor_context: str = "scene"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.harris is None:
            self.harris = HarrisConfig(nms_radius=0.05, max_scene=2000, max_object=60,
                                       min_object=20)
        check_choice("PairConfig", "dynamic_keypoints", self.dynamic_keypoints,
                     DYNAMIC_KEYPOINTS)
        check_choice("PairConfig", "anchor_context", self.anchor_context, ("scene", "object"))
        self.uniform_spacing = tuple(float(x) for x in self.uniform_spacing)
        if len(self.uniform_spacing) != 2 or min(self.uniform_spacing) <= 0:
            raise UsageError("PairConfig.uniform_spacing must be two spacings above 0")
        if self.room_per_scan < 0:
            raise UsageError("PairConfig.room_per_scan must be 0 or more")

    def key(self) -> dict:
        """Plain JSON data of the settings (what the cache key hashes; ``anchor_context``
        only where it is not the default, so that the caches made before it stay valid)."""
        out = config_to_dict(self)
        if out.get("anchor_context") == "scene":
            del out["anchor_context"]
        return out


def _patches(vols: dict[float, TSDFVolume], cfg: PairConfig, points: np.ndarray,
             rotations: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Patches of every kind at the points (at their lattice points with ``cfg.lattice``);
    ``vols`` maps voxel size to volume."""
    if cfg.lattice:
        points = lattice_points(points)
    out = {}
    for size, res in cfg.patches:
        sampler = PatchSampler(vols[VOXEL_OF_SCALE[size]], size, res)
        arr = np.empty((len(points), res, res, res), np.uint8)
        for i in range(0, len(points), 512):
            R = None if rotations is None else rotations[i:i + 512]
            arr[i:i + 512] = quantize(sampler(points[i:i + 512], R).numpy())
        out[kind_name(size, res)] = arr
    return out


def object_patches(geometry: SceneGeometry, labels: LabelledMesh, points: np.ndarray,
                   cfg: PairConfig) -> dict[str, np.ndarray]:
    """Patches of every kind at ``points`` on a scan's objects, each from the volumes of
    the object it lies on alone (the instance of its nearest labelled vertex;
    :meth:`SceneGeometry.part` of that instance's vertices; the whole scan where they are
    not the mesh's vertices)."""
    from scipy.spatial import cKDTree

    p = np.asarray(points, np.float64).reshape(-1, 3)
    out = {kind_name(s, r): np.empty((len(p), r, r, r), np.uint8) for s, r in cfg.patches}
    if len(p) == 0:
        return out
    _, j = cKDTree(labels.vertices).query(p)
    inst = labels.object_id[j]
    for i in np.unique(inst):
        rows = np.flatnonzero(inst == i)
        part = geometry.part(labels.instance_points(int(i)))
        for k, v in _patches(_volumes_of(part or geometry, cfg), cfg, p[rows]).items():
            out[k][rows] = v
    return out


def _random_rotations(rng: np.random.Generator, n: int, cfg: PairConfig) -> np.ndarray:
    out = np.empty((n, 3, 3))
    for i in range(n):
        yaw = np.radians(rng.uniform(-cfg.augment_deg, cfg.augment_deg))
        a = rng.uniform(0, 2 * np.pi)
        tilt = np.radians(rng.uniform(0, cfg.tilt_deg))
        out[i] = axis_angle_matrix([np.cos(a), np.sin(a), 0], tilt) @ rotation_z(yaw)
    return out


def _places(anchors: np.ndarray, positives: np.ndarray, near: np.ndarray | None,
            turns: np.ndarray) -> dict[str, np.ndarray]:
    """Where a scan's pairs were sampled: ``anchor`` (in the anchor's scan), ``positive``
    and ``near`` (in the positive's scan), ``(N, 3)`` float32 metres (``near`` absent
    without near negatives); the lattice snap of :func:`_patches` is not applied. And
    ``turn`` ``(N,)`` float32 radians: the turn about the vertical that carries each
    anchor's surroundings onto its positive's patch (and its near negative's), as
    ``TrainConfig.pair_turns`` reads it."""
    out = {"anchor": np.asarray(anchors, np.float32).reshape(-1, 3),
           "positive": np.asarray(positives, np.float32).reshape(-1, 3),
           "turn": np.asarray(turns, np.float32).reshape(-1)}
    if near is not None:
        out["near"] = np.asarray(near, np.float32).reshape(-1, 3)
    return out


def _voxels(cfg: PairConfig) -> list[float]:
    return sorted({VOXEL_OF_SCALE[s] for s, _ in cfg.patches})


def _volumes_of(geometry: SceneGeometry, cfg: PairConfig) -> dict[float, TSDFVolume]:
    return {v: geometry.volume(v) for v in _voxels(cfg)}


def static_pairs(scan, cfg: PairConfig, rng: np.random.Generator
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                            dict[str, np.ndarray] | None, dict[str, np.ndarray]] | None:
    """Anchor, positive and near-negative patches of one scan's sequence (the near ones None
    without ``cfg.near_negatives``) and where they were sampled (:func:`_places`), or None
    without a sequence."""
    if not scan.has_sequence:
        return None
    with scan.sequence() as seq:
        ids = seq.frame_ids
        if len(ids) < 8:
            return None
        # two sets that do not overlap: alternating blocks of consecutive frames
        block = max(2, len(ids) // 10)
        blocks = [ids[i:i + block] for i in range(0, len(ids), block)]
        set_a = [f for b in blocks[0::2] for f in b]
        set_b = [f for b in blocks[1::2] for f in b]
        lo = scan.mesh.vertices.min(axis=0) - 0.1
        hi = scan.mesh.vertices.max(axis=0) + 0.1
        vols = {}
        for name, frames in (("a", set_a), ("b", set_b)):
            for v in sorted(set(_voxels(cfg)) | {cfg.keypoint_voxel}):
                vols[name, v] = fuse_sequence(seq, v, 3 * v, (lo, hi), frames=frames)
    va, vb = vols["a", cfg.keypoint_voxel], vols["b", cfg.keypoint_voxel]
    ra, rb = harris_response(va, cfg.harris), harris_response(vb, cfg.harris)
    kp = detect_keypoints(va, ra, cfg.harris, max_points=cfg.static_per_scan * 2)
    if len(kp) == 0:
        return None
    ref, score = refine_keypoints(vb, rb, kp, cfg.refine_radius)
    pos_scores = rb[rb > 0]
    thr = cfg.min_response * (np.median(pos_scores) if len(pos_scores) else 0.0)
    keep = score > thr
    kp, ref = kp[keep][: cfg.static_per_scan], ref[keep][: cfg.static_per_scan]
    if len(kp) == 0:
        return None
    anchors = _patches({v: vols["a", v] for v in _voxels(cfg)}, cfg, kp)
    # the positive is seen turned: the network must not care about the yaw
    R = _random_rotations(rng, len(kp), cfg)
    # a patch sampled along axes turned by R shows its surroundings turned by R's inverse
    turns = np.array([-yaw_rad(r) for r in R])
    vb_all = {v: vols["b", v] for v in _voxels(cfg)}
    positives = _patches(vb_all, cfg, ref, R)
    if not cfg.near_negatives:
        return anchors, positives, None, _places(kp, ref, None, turns)
    near = near_points(uniform_keypoints(scan.mesh.vertices.astype(np.float64), 0.05), ref,
                       rng)
    return anchors, positives, _patches(vb_all, cfg, near, R), _places(kp, ref, near, turns)


def _moved_objects(labels: LabelledMesh, rescan: Rescan, min_points: int):
    """The rigid entries of a rescan that have a transform and at least ``min_points``
    labelled reference points, each with those points."""
    for e in rescan.rigid:
        if e.transform is None:
            continue
        pts = labels.instance_points(e.instance_reference)
        if len(pts) >= min_points:
            yield e, pts


def moved_object_pairs(v0: TSDFVolume, r0: np.ndarray, v1: TSDFVolume, r1: np.ndarray,
                       labels: LabelledMesh, rescan: Rescan, harris: HarrisConfig,
                       per_object: int, refine_radius: float, max_shift: float | None = None,
                       min_points: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Keypoint pairs on the moved objects of a rescan: the one miner of dynamic pairs, used
    by training (:func:`dynamic_pairs`) and by Table 2 (:mod:`rio3d.benchmark.match_eval`).

    Harris keypoints on each moved object of the reference (at most ``per_object``), carried
    into the rescan by the ground truth and refined there to the strongest response within
    ``refine_radius`` (on the voxel grid, so a refined point may lie up to about one voxel
    more away). With ``max_shift``, refinements that leave the object's true location by
    more than that are dropped (training does; Table 2 keeps every pair, as the paper's
    protocol balances each positive with one negative).

    Args:
        v0, r0: the reference's keypoint volume and its Harris response.
        v1, r1: the same for the rescan.
        labels: the reference's labels (the objects' vertices).
        rescan: its rigid entries (those without a transform are skipped).

    Returns:
        ``(anchors (N, 3) in the reference, positives (N, 3) in the rescan, turns (N,))``:
        per pair, its object's turn about the vertical by the ground truth (radians,
        :func:`~rio3d.geometry.rotations.yaw_rad`).
    """
    A, B, T = [], [], []
    for e, pts in _moved_objects(labels, rescan, min_points):
        kp = object_keypoints(v0, r0, pts, harris)[:per_object]
        carried = apply_transform(e.transform, kp)
        ref, _ = refine_keypoints(v1, r1, carried, refine_radius)
        if max_shift is not None:
            ok = np.linalg.norm(ref - carried, axis=1) <= max_shift
            kp, ref = kp[ok], ref[ok]
        A.append(kp)
        B.append(ref)
        T.append(np.full(len(kp), yaw_rad(e.transform[:3, :3])))
    return _joined(A, B, T)


def _joined(A: list, B: list, T: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not A:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    return np.concatenate(A), np.concatenate(B), np.concatenate(T)


def uniform_object_pairs(labels: LabelledMesh, rescan: Rescan, target_keypoints: np.ndarray,
                         per_object: int, radius: float, rng: np.random.Generator,
                         spacing: float = 0.04, min_points: int = 10
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Keypoint pairs on the moved objects of a rescan as re-localization sees them.

    Each moved object's keypoints are its labelled points on a grid of ``spacing`` (at most
    ``per_object``, drawn with ``rng``); each is carried into the rescan by the ground truth
    and paired with the nearest of ``target_keypoints`` (the rescan's own keypoints), kept
    when that lies within ``radius``: the true matches that the pipeline's descriptors must
    find. Objects without a transform, or with fewer than ``min_points`` points, are
    skipped.

    Returns:
        ``(anchors (N, 3) in the reference, positives (N, 3) in the rescan, turns (N,))``,
        the turns as :func:`moved_object_pairs` gives them.
    """
    from scipy.spatial import cKDTree

    target = np.asarray(target_keypoints, np.float64).reshape(-1, 3)
    if len(target) == 0:
        return _joined([], [], [])
    tree = cKDTree(target)
    A, B, T = [], [], []
    for e, pts in _moved_objects(labels, rescan, min_points):
        kp = uniform_keypoints(pts.astype(np.float64), spacing)
        if len(kp) > per_object:
            kp = kp[np.sort(rng.choice(len(kp), per_object, replace=False))]
        d, j = tree.query(apply_transform(e.transform, kp))
        ok = d <= radius
        A.append(kp[ok])
        B.append(target[j[ok]])
        T.append(np.full(int(ok.sum()), yaw_rad(e.transform[:3, :3])))
    return _joined(A, B, T)


def dynamic_pairs(ds: Dataset, scene, rescan, cfg: PairConfig, geoms: dict,
                  gcfg: GeometryConfig, rng: np.random.Generator | None = None
                  ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                             dict[str, np.ndarray] | None, dict[str, np.ndarray]] | None:
    """Anchor patches on the moved objects of a reference scan, positives in the rescan,
    near negatives in the rescan (None without ``cfg.near_negatives``; drawn with
    ``rng``), and where they were sampled (:func:`_places`)."""
    for sid in (scene.reference, rescan.scan_id):
        if sid not in geoms:
            geoms[sid] = SceneGeometry.from_scan(ds.scan(sid), gcfg)
    G0, G1 = geoms[scene.reference], geoms[rescan.scan_id]
    rng = rng if rng is not None else np.random.default_rng(cfg.seed)
    labels = ds.scan(scene.reference).labels
    grids: dict[float, np.ndarray] = {}  # the rescan's keypoint grids, each made once

    def grid(spacing: float) -> np.ndarray:
        if spacing not in grids:
            grids[spacing] = uniform_keypoints(G1.vertices, spacing)
        return grids[spacing]

    if cfg.dynamic_keypoints == "uniform":
        kp, ref, turns = uniform_object_pairs(labels, rescan, grid(cfg.uniform_spacing[1]),
                                              cfg.dynamic_per_object, cfg.refine_radius,
                                              rng, cfg.uniform_spacing[0])
    else:
        v0, v1 = G0.volume(cfg.keypoint_voxel), G1.volume(cfg.keypoint_voxel)
        r0 = harris_response(v0, cfg.harris)
        r1 = harris_response(v1, cfg.harris)
        kp, ref, turns = moved_object_pairs(v0, r0, v1, r1, labels, rescan, cfg.harris,
                                            cfg.dynamic_per_object, cfg.refine_radius,
                                            max_shift=cfg.refine_radius)
    if len(kp) == 0:
        return None
    v1s = _volumes_of(G1, cfg)
    near = near_at = None
    if cfg.near_negatives:
        near_at = near_points(grid(0.05), ref, rng)
        near = _patches(v1s, cfg, near_at)
    anchors = object_patches(G0, labels, kp, cfg) if cfg.anchor_context == "object" else \
        _patches(_volumes_of(G0, cfg), cfg, kp)
    return anchors, _patches(v1s, cfg, ref), near, _places(kp, ref, near_at, turns)


def room_patches(ds: Dataset, scan_id: str, cfg: PairConfig, rng: np.random.Generator,
                 geoms: dict, gcfg: GeometryConfig
                 ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The room pool of a rescan: patches at ``cfg.room_per_scan`` of its keypoints on the
    5 cm grid that re-localization describes (drawn with ``rng``), and their places
    ``(M, 3)`` float32; the look-alike surfaces elsewhere in the room among which training
    with ``room_share`` mines each pair's hardest negative."""
    if scan_id not in geoms:
        geoms[scan_id] = SceneGeometry.from_scan(ds.scan(scan_id), gcfg)
    G = geoms[scan_id]
    pts = uniform_keypoints(G.vertices, 0.05)
    n = min(cfg.room_per_scan, len(pts))
    pts = pts[np.sort(rng.choice(len(pts), n, replace=False))]
    return _patches(_volumes_of(G, cfg), cfg, pts), pts.astype(np.float32).reshape(-1, 3)


def negative_patches(ds: Dataset, scene, cfg: PairConfig, rng: np.random.Generator,
                     geoms: dict, gcfg: GeometryConfig) -> dict[str, np.ndarray]:
    """Patches anywhere on the reference scan and on the objects its rescans removed."""
    sid = scene.reference
    if sid not in geoms:
        geoms[sid] = SceneGeometry.from_scan(ds.scan(sid), gcfg)
    G = geoms[sid]
    pts = uniform_keypoints(G.vertices, 0.1)
    labels = ds.scan(sid).labels
    removed = {i for r in scene.scans for i in r.removed}
    rem = labels.vertices[np.isin(labels.object_id, list(removed))].astype(np.float64)
    if len(rem):
        pts = np.concatenate([uniform_keypoints(rem, 0.06), pts])
    n = min(cfg.negatives_per_scan, len(pts))
    sel = np.sort(rng.choice(len(pts), n, replace=False))
    return _patches(_volumes_of(G, cfg), cfg, pts[sel])
