"""Training data for the patch networks (paper, section 4.3): from static to dynamic.

- Static pairs: the RGB-D sequence of a scan is cut into two sets of frames that do not
  overlap, each fused into its own TSDF volume; Harris 3D keypoints of the first are refined
  on the second (the strongest response within a small radius), and the pairs whose refined
  response clears a threshold are kept.
- Dynamic pairs: keypoints on each moved object of a reference scan, carried into the rescan
  by the ground-truth transform and refined there.
- Negatives: patches from other scenes' scans and from removed objects.

Patches are sampled once for every patch kind the networks use (0.6 m and 1.2 m at 32^3 for
RIO, 0.3 m at 30^3 for 3DMatch), with a random turn about the vertical (and a small tilt) on
the positive side as rotation augmentation, and stored as 8-bit TSDF in a cache file keyed
on the data and the settings, so that it is never silently stale.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.descriptors.learned import VOXEL_OF_SCALE
from rio3d.geometry.rotations import axis_angle_matrix, rotation_z
from rio3d.geometry.transforms import apply_transform
from rio3d.utils.io import atomic_open
from rio3d.volumes.fusion import fuse_sequence
from rio3d.volumes.keypoints import (
    HarrisConfig,
    detect_keypoints,
    harris_response,
    object_keypoints,
    refine_keypoints,
    uniform_keypoints,
)
from rio3d.volumes.patches import PatchSampler
from rio3d.volumes.scene import GeometryConfig, SceneGeometry
from rio3d.volumes.tsdf import TSDFVolume

CACHE_VERSION = 2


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
    seed: int = 0

    def __post_init__(self) -> None:
        if self.harris is None:
            self.harris = HarrisConfig(nms_radius=0.05, max_scene=2000, max_object=60,
                                       min_object=20)

    def key(self) -> dict:
        d = asdict(self)
        d["patches"] = [list(p) for p in self.patches]
        return d


def kind_name(size: float, resolution: int) -> str:
    """The name of a patch kind in a :class:`PatchSet` (``0.6m32``)."""
    return f"{size:g}m{resolution}"


@dataclass
class PatchSet:
    """Patches of keypoint pairs, per patch kind: ``anchor[kind]`` and ``positive[kind]``
    ``(N, R, R, R)`` uint8 (TSDF quantised to [-1, 1] by 127.5), and a pool of
    ``negatives[kind]``, with the scene of every anchor and negative."""

    anchor: dict[str, np.ndarray]
    positive: dict[str, np.ndarray]
    anchor_scene: np.ndarray
    negatives: dict[str, np.ndarray]
    negative_scene: np.ndarray
    kind: np.ndarray
    """0 static, 1 dynamic, per pair."""

    def __len__(self) -> int:
        return len(self.anchor_scene)

    def save(self, path: Path) -> None:
        arrays = {"anchor_scene": self.anchor_scene, "negative_scene": self.negative_scene,
                  "kind": self.kind}
        for name in ("anchor", "positive", "negatives"):
            for k, v in getattr(self, name).items():
                arrays[f"{name}/{k}"] = v
        with atomic_open(path, "wb") as f:
            np.savez(f, **arrays)

    @staticmethod
    def load(path: Path) -> PatchSet:
        z = np.load(path)
        parts: dict[str, dict[str, np.ndarray]] = {"anchor": {}, "positive": {},
                                                   "negatives": {}}
        for key in z.files:
            if "/" in key:
                name, k = key.split("/", 1)
                parts[name][k] = z[key]
        return PatchSet(parts["anchor"], parts["positive"], z["anchor_scene"],
                        parts["negatives"], z["negative_scene"], z["kind"])


def quantize(p) -> np.ndarray:
    return np.clip(np.rint((np.asarray(p) + 1.0) * 127.5), 0, 255).astype(np.uint8)


def dequantize(q: np.ndarray) -> np.ndarray:
    return q.astype(np.float32) / 127.5 - 1.0


def _patches(vols: dict[float, TSDFVolume], cfg: PairConfig, points: np.ndarray,
             rotations: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Patches of every kind at the points; ``vols`` maps voxel size to volume."""
    out = {}
    for size, res in cfg.patches:
        sampler = PatchSampler(vols[VOXEL_OF_SCALE[size]], size, res)
        arr = np.empty((len(points), res, res, res), np.uint8)
        for i in range(0, len(points), 512):
            R = None if rotations is None else rotations[i:i + 512]
            arr[i:i + 512] = quantize(sampler(points[i:i + 512], R).numpy())
        out[kind_name(size, res)] = arr
    return out


def _random_rotations(rng: np.random.Generator, n: int, cfg: PairConfig) -> np.ndarray:
    out = np.empty((n, 3, 3))
    for i in range(n):
        yaw = np.radians(rng.uniform(-cfg.augment_deg, cfg.augment_deg))
        a = rng.uniform(0, 2 * np.pi)
        tilt = np.radians(rng.uniform(0, cfg.tilt_deg))
        out[i] = axis_angle_matrix([np.cos(a), np.sin(a), 0], tilt) @ rotation_z(yaw)
    return out


def _voxels(cfg: PairConfig) -> list[float]:
    return sorted({VOXEL_OF_SCALE[s] for s, _ in cfg.patches})


def _volumes_of(geometry: SceneGeometry, cfg: PairConfig) -> dict[float, TSDFVolume]:
    return {v: geometry.volume(v) for v in _voxels(cfg)}


def static_pairs(scan, cfg: PairConfig, rng: np.random.Generator
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]] | None:
    """Anchor and positive patches of one scan's sequence, or None without a sequence."""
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
    positives = _patches({v: vols["b", v] for v in _voxels(cfg)}, cfg, ref, R)
    return anchors, positives


def dynamic_pairs(ds: Dataset, scene, rescan, cfg: PairConfig, geoms: dict,
                  gcfg: GeometryConfig
                  ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]] | None:
    """Anchor patches on the moved objects of a reference scan and positives in the rescan."""
    for sid in (scene.reference, rescan.scan_id):
        if sid not in geoms:
            geoms[sid] = SceneGeometry.from_scan(ds.scan(sid), gcfg)
    G0, G1 = geoms[scene.reference], geoms[rescan.scan_id]
    v0, v1 = G0.volume(cfg.keypoint_voxel), G1.volume(cfg.keypoint_voxel)
    r0 = harris_response(v0, cfg.harris)
    r1 = harris_response(v1, cfg.harris)
    labels = ds.scan(scene.reference).labels
    A, B = [], []
    for e in rescan.rigid:
        if e.transform is None:
            continue
        pts = labels.vertices[labels.object_id == e.instance_reference].astype(np.float64)
        if len(pts) < 10:
            continue
        kp = object_keypoints(v0, r0, pts, cfg.harris)[: cfg.dynamic_per_object]
        carried = apply_transform(e.transform, kp)
        ref, _ = refine_keypoints(v1, r1, carried, cfg.refine_radius)
        # keep refinements that stay on the object's true location
        ok = np.linalg.norm(ref - carried, axis=1) <= cfg.refine_radius
        A.append(kp[ok])
        B.append(ref[ok])
    if not A or sum(len(a) for a in A) == 0:
        return None
    kp, ref = np.concatenate(A), np.concatenate(B)
    return _patches(_volumes_of(G0, cfg), cfg, kp), _patches(_volumes_of(G1, cfg), cfg, ref)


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


def cache_key(ds: Dataset, split: str, stage: str, cfg: PairConfig) -> str:
    """A key over the dataset's metadata, the scans used and the settings."""
    meta = (ds.root / "3RScan.json").read_bytes()
    scenes = [s.reference for s in ds.scenes_in(split)]
    h = hashlib.sha256()
    h.update(meta)
    h.update(json.dumps([CACHE_VERSION, split, stage, scenes, cfg.key()],
                        sort_keys=True).encode())
    return h.hexdigest()[:16]


def _scene_patches(ds: Dataset, stage: str, cfg: PairConfig, si: int, scene) -> dict:
    """The pairs and negatives of one scene, drawn with the scene's own random stream (the
    result does not depend on how many workers build the set)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, si]))
    gcfg = GeometryConfig()
    geoms: dict = {}
    pairs = []
    if stage == "static":
        for sid in scene.scan_ids:
            out = static_pairs(ds.scan(sid), cfg, rng)
            if out is not None:
                pairs.append((out, 0))
    else:
        for r in scene.scans:
            out = dynamic_pairs(ds, scene, r, cfg, geoms, gcfg)
            if out is not None:
                pairs.append((out, 1))
    return {"index": si, "pairs": pairs,
            "negatives": negative_patches(ds, scene, cfg, rng, geoms, gcfg)}


def _scene_worker(job: tuple) -> dict:
    root, stage, cfg_dict, si, split = job
    ds = Dataset(root)
    cfg = PairConfig(**{**cfg_dict, "harris": HarrisConfig(**cfg_dict["harris"]),
                        "patches": tuple(tuple(p) for p in cfg_dict["patches"])})
    return _scene_patches(ds, stage, cfg, si, ds.scenes_in(split)[si])


def build_patch_set(ds: Dataset, stage: str, cfg: PairConfig, split: str = "train",
                    cache_dir: Path | None = None, progress: bool = True,
                    workers: int = 1) -> PatchSet:
    """The training patches of a stage (``static`` or ``dynamic``) from one split, from the
    cache when it holds them for exactly these data and settings.

    ``workers`` processes build scenes in parallel; each scene draws from its own seeded
    stream, so the set is the same for any number of workers.
    """
    from tqdm import tqdm

    if stage not in ("static", "dynamic"):
        raise ValueError(f"stage must be static or dynamic, not {stage!r}")
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{stage}-{cache_key(ds, split, stage, cfg)}.npz"
        if path.is_file():
            return PatchSet.load(path)
    kinds = [kind_name(s, r) for s, r in cfg.patches]
    scenes = ds.scenes_in(split)
    results: dict[int, dict] = {}
    bar = tqdm(total=len(scenes), desc=f"{stage} pairs", unit="scene", disable=not progress)
    if workers <= 1 or len(scenes) <= 1:
        for si, scene in enumerate(scenes):
            results[si] = _scene_patches(ds, stage, cfg, si, scene)
            bar.update(1)
    else:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        jobs = [(str(ds.root), stage, asdict(cfg), si, split) for si in range(len(scenes))]
        with ctx.Pool(min(workers, len(scenes))) as pool:
            for rec in pool.imap_unordered(_scene_worker, jobs):
                results[rec["index"]] = rec
                bar.update(1)
    bar.close()
    A: dict[str, list] = {k: [] for k in kinds}
    P: dict[str, list] = {k: [] for k in kinds}
    N: dict[str, list] = {k: [] for k in kinds}
    S, K, NS = [], [], []
    for si in sorted(results):
        rec = results[si]
        for (anchors, positives), kind in rec["pairs"]:
            for k in kinds:
                A[k].append(anchors[k])
                P[k].append(positives[k])
            n = len(anchors[kinds[0]])
            S.append(np.full(n, si))
            K.append(np.full(n, kind, np.uint8))
        neg = rec["negatives"]
        for k in kinds:
            N[k].append(neg[k])
        NS.append(np.full(len(neg[kinds[0]]), si))
    if not S:
        raise ValueError(f"no {stage} training pairs in the {split} split of {ds.root} "
                         "(static pairs need RGB-D sequences; dynamic pairs need moved "
                         "objects)")
    ps = PatchSet({k: np.concatenate(v) for k, v in A.items()},
                  {k: np.concatenate(v) for k, v in P.items()}, np.concatenate(S),
                  {k: np.concatenate(v) for k, v in N.items()}, np.concatenate(NS),
                  np.concatenate(K))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        ps.save(path)
    return ps
