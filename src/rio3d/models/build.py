"""Building the training patch set of a split, scene by scene in parallel, with a cache keyed
on the data and the settings, so that it is never silently stale."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.errors import DatasetError, UsageError
from rio3d.models.mining import (
    PairConfig,
    dynamic_pairs,
    negative_patches,
    room_patches,
    static_pairs,
)
from rio3d.models.patchset import PatchSet, kind_name
from rio3d.utils.config import config_from_dict
from rio3d.utils.io import file_signature
from rio3d.utils.parallel import parallel_map
from rio3d.volumes.scene import GeometryConfig

CACHE_VERSION = 5


def cache_key(ds: Dataset, split: str, stage: str, cfg: PairConfig) -> str:
    """A key over the dataset's metadata, the settings and the files of every scan used
    (size and modification time of the mesh, labels, semseg and sequence), so that a
    cache is never reused once any of them changes."""
    from rio3d.dataset.scan import LABELS_FILE, MESH_FILE, SEMSEG_FILE, SEQUENCE_DIR, SEQUENCE_ZIP

    meta = (ds.root / "3RScan.json").read_bytes()
    scenes = [s.reference for s in ds.scenes_in(split)]
    files = [[sid] + [file_signature(ds.root / sid / f) for f in
                      (MESH_FILE, LABELS_FILE, SEMSEG_FILE, SEQUENCE_ZIP,
                       f"{SEQUENCE_DIR}/_info.txt")]
             for s in ds.scenes_in(split) for sid in s.scan_ids]
    h = hashlib.sha256()
    h.update(meta)
    h.update(json.dumps([CACHE_VERSION, split, stage, scenes, cfg.key(), files],
                        sort_keys=True).encode())
    return h.hexdigest()[:16]


def _scene_patches(ds: Dataset, stage: str, cfg: PairConfig, si: int, scene) -> dict:
    """The pairs and negatives of one scene, drawn with the scene's own random stream (the
    result does not depend on how many workers build the set)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, si]))
    gcfg = GeometryConfig()
    geoms: dict = {}
    pairs = []  # (patches, kind, index of the positive's scan within the scene, room pool)
    if stage == "static":
        for j, sid in enumerate(scene.scan_ids):
            out = static_pairs(ds.scan(sid), cfg, rng)
            if out is not None:
                pairs.append((out, 0, j, None))
    else:
        for j, r in enumerate(scene.scans):
            out = dynamic_pairs(ds, scene, r, cfg, geoms, gcfg, rng)
            if out is None:
                continue
            room = None
            if cfg.room_per_scan > 0:  # a stream of its own: the pairs do not depend on it
                room_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, si, 1, j]))
                room = room_patches(ds, r.scan_id, cfg, room_rng, geoms, gcfg)
            pairs.append((out, 1, j, room))
    return {"index": si, "pairs": pairs,
            "negatives": negative_patches(ds, scene, cfg, rng, geoms, gcfg)}


def _scene_worker(job: tuple) -> dict:
    root, stage, cfg_dict, si, split = job
    ds = Dataset(root)
    cfg = config_from_dict(PairConfig, cfg_dict)
    return _scene_patches(ds, stage, cfg, si, ds.scenes_in(split)[si])


def build_patch_set(ds: Dataset, stage: str, cfg: PairConfig, split: str = "train",
                    cache_dir: Path | None = None, progress: bool = True,
                    workers: int = 1) -> PatchSet:
    """The training patches of a stage (``static`` or ``dynamic``) from one split, from the
    cache when it holds them for exactly these data and settings.

    ``workers`` processes build scenes in parallel; each scene draws from its own seeded
    stream, so the set is the same for any number of workers.
    """
    if stage not in ("static", "dynamic"):
        raise UsageError(f"stage must be static or dynamic, not {stage!r}")
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{stage}-{cache_key(ds, split, stage, cfg)}.npz"
        if path.is_file():
            return PatchSet.load(path)
    kinds = [kind_name(s, r) for s, r in cfg.patches]
    scenes = ds.scenes_in(split)
    results: dict[int, dict] = {}
    jobs = [(str(ds.root), stage, cfg.key(), si, split) for si in range(len(scenes))]
    for rec in parallel_map(_scene_worker, jobs, workers, progress=progress,
                            desc=f"{stage} pairs", unit="scene"):
        results[rec["index"]] = rec
    A: dict[str, list] = {k: [] for k in kinds}
    P: dict[str, list] = {k: [] for k in kinds}
    N: dict[str, list] = {k: [] for k in kinds}
    NN: dict[str, list] = {k: [] for k in kinds}
    RM: dict[str, list] = {k: [] for k in kinds}
    S, K, NS = [], [], []
    places: dict[str, list] = {"anchor": [], "positive": [], "near": [], "scan": [],
                               "room": [], "room_scan": []}
    scan_ids: dict[tuple[int, int], int] = {}  # (scene, scan within it) -> number in the set
    for si in sorted(results):
        rec = results[si]
        for (anchors, positives, near, where), kind, j, room in rec["pairs"]:
            for k in kinds:
                A[k].append(anchors[k])
                P[k].append(positives[k])
                if near is not None:
                    NN[k].append(near[k])
            n = len(anchors[kinds[0]])
            S.append(np.full(n, si))
            K.append(np.full(n, kind, np.uint8))
            scan = scan_ids.setdefault((si, j), len(scan_ids))
            places["anchor"].append(where["anchor"])
            places["positive"].append(where["positive"])
            if "near" in where:
                places["near"].append(where["near"])
            places["scan"].append(np.full(n, scan, np.int32))
            if room is not None:
                for k in kinds:
                    RM[k].append(room[0][k])
                places["room"].append(room[1])
                places["room_scan"].append(np.full(len(room[1]), scan, np.int32))
        neg = rec["negatives"]
        for k in kinds:
            N[k].append(neg[k])
        NS.append(np.full(len(neg[kinds[0]]), si))
    if not S:
        raise DatasetError(ds.root, f"no {stage} training pairs in its {split} split "
                         "(static pairs need RGB-D sequences; dynamic pairs need moved "
                         "objects)")
    ps = PatchSet({k: np.concatenate(v) for k, v in A.items()},
                  {k: np.concatenate(v) for k, v in P.items()}, np.concatenate(S),
                  {k: np.concatenate(v) for k, v in N.items()}, np.concatenate(NS),
                  np.concatenate(K), {k: np.concatenate(v) for k, v in NN.items() if v},
                  anchor_pos=np.concatenate(places["anchor"]),
                  positive_pos=np.concatenate(places["positive"]),
                  near_pos=np.concatenate(places["near"]) if places["near"] else None,
                  pair_scan=np.concatenate(places["scan"]),
                  room={k: np.concatenate(v) for k, v in RM.items() if v},
                  room_pos=np.concatenate(places["room"]) if places["room"] else None,
                  room_scan=(np.concatenate(places["room_scan"]) if places["room_scan"]
                             else None))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        ps.save(path)
    return ps
