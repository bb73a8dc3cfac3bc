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
from rio3d.utils.io import atomic_open, file_signature
from rio3d.utils.parallel import parallel_map
from rio3d.volumes.scene import GeometryConfig

CACHE_VERSION = 8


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


def _scene_arrays(rec: dict) -> dict[str, np.ndarray]:
    """One scene's record (:func:`_scene_patches`) as named arrays, for its file."""
    out = {"index": np.array(rec["index"])}
    for k, v in rec["negatives"].items():
        out[f"negatives/{k}"] = v
    for n, ((anchors, positives, near, where), kind, j, room) in enumerate(rec["pairs"]):
        out[f"pair{n}/meta"] = np.array([kind, j])
        for name, part in (("anchor", anchors), ("positive", positives), ("near", near),
                           ("where", where)):
            for k, v in (part or {}).items():
                out[f"pair{n}/{name}/{k}"] = v
        if near is None:
            out[f"pair{n}/no_near"] = np.array(True)
        if room is not None:
            for k, v in room[0].items():
                out[f"pair{n}/room/{k}"] = v
            out[f"pair{n}/room_pos"] = room[1]
    return out


def _scene_record(arrays: dict[str, np.ndarray]) -> dict:
    """:func:`_scene_arrays` read back (the arrays of its file)."""
    parts: dict[int, dict[str, dict]] = {}
    negatives = {}
    for key in arrays:
        head, _, rest = key.partition("/")
        if head == "negatives":
            negatives[rest] = arrays[key]
        elif head.startswith("pair"):
            name, _, k = rest.partition("/")
            parts.setdefault(int(head[4:]), {}).setdefault(name, {})[k] = arrays[key]
    pairs = []
    for n in sorted(parts):
        got = parts[n]
        kind, j = (int(x) for x in got["meta"][""])
        near = None if "no_near" in got else got.get("near", {})
        room = (got["room"], got["room_pos"][""]) if "room_pos" in got else None
        pairs.append(((got["anchor"], got["positive"], near, got["where"]), kind, j, room))
    return {"index": int(arrays["index"]), "pairs": pairs, "negatives": negatives}


def build_patch_set(ds: Dataset, stage: str, cfg: PairConfig, split: str = "train",
                    cache_dir: Path | None = None, progress: bool = True,
                    workers: int = 1) -> PatchSet:
    """The training patches of a stage (``static`` or ``dynamic``) from one split, from the
    cache when it holds them for exactly these data and settings.

    ``workers`` processes build scenes in parallel; each scene draws from its own seeded
    stream, so the set is the same for any number of workers. With a ``cache_dir``, the
    cache is a folder under the set's key (``<stage>-<key>/``) with one file per scene,
    each written as soon as its scene is built: an interrupted build resumes with the
    scenes it had not finished, and a complete folder is the set, joined from its files
    (so the patches are on disk once, not twice).
    """
    if stage not in ("static", "dynamic"):
        raise UsageError(f"stage must be static or dynamic, not {stage!r}")
    parts_dir = None
    if cache_dir is not None:
        parts_dir = Path(cache_dir) / f"{stage}-{cache_key(ds, split, stage, cfg)}"
    kinds = [kind_name(s, r) for s, r in cfg.patches]
    scenes = ds.scenes_in(split)
    results: dict[int, dict] = {}

    def part(si: int) -> Path:
        return parts_dir / f"scene-{si:05d}.npz"

    todo = [si for si in range(len(scenes)) if parts_dir is None or not part(si).is_file()]
    jobs = [(str(ds.root), stage, cfg.key(), si, split) for si in todo]
    for rec in parallel_map(_scene_worker, jobs, workers, progress=progress,
                            desc=f"{stage} pairs", unit="scene", total=len(scenes),
                            initial=len(scenes) - len(todo)):
        if parts_dir is None:
            results[rec["index"]] = rec
        else:  # on disk at once, and not held: the set is joined from the files
            with atomic_open(part(rec["index"]), "wb") as f:
                np.savez(f, **_scene_arrays(rec),
                         sizes=np.array(json.dumps(_piece_sizes(rec, kinds))))

    def record(si: int) -> dict:
        """Scene ``si``'s record, read from its file (one scene at a time in memory)."""
        if parts_dir is None:
            return results.pop(si)
        with np.load(part(si)) as z:
            return _scene_record({k: z[k] for k in z.files if k != "sizes"})

    def sizes_of(si: int) -> dict[str, list]:
        """Scene ``si``'s :func:`_piece_sizes`, read alone from its file."""
        if parts_dir is None:
            return _piece_sizes(results[si], kinds)
        with np.load(part(si)) as z:
            return json.loads(str(z["sizes"]))

    sizes: dict[tuple, list] = {}  # a part of the set -> [rows, row shape, dtype]
    for si in range(len(scenes)):  # first the sizes, then each part filled in place
        for name, (n, shape, dtype) in sizes_of(si).items():
            got = sizes.setdefault(tuple(name.split("/")), [0, tuple(shape), np.dtype(dtype)])
            got[0] += n
    if ("scene",) not in sizes:
        raise DatasetError(ds.root, f"no {stage} training pairs in its {split} split "
                         "(static pairs need RGB-D sequences; dynamic pairs need moved "
                         "objects)")
    full = {key: np.empty((n, *shape), dtype) for key, (n, shape, dtype) in sizes.items()}
    at = dict.fromkeys(full, 0)
    numbers: dict[tuple[int, int], int] = {}
    for si in range(len(scenes)):
        for key, v in _pieces(record(si), si, kinds, numbers):
            full[key][at[key]:at[key] + len(v)] = v
            at[key] += len(v)

    def part_of(name: str) -> dict[str, np.ndarray]:
        return {k: full[name, k] for k in kinds if (name, k) in full}

    return PatchSet(part_of("anchor"), part_of("positive"), full["scene",],
                    part_of("negatives"), full["negative_scene",], full["kind",],
                    part_of("near"), anchor_pos=full["anchor_pos",],
                    positive_pos=full["positive_pos",], near_pos=full.get(("near_pos",)),
                    positive_turn=full["positive_turn",],
                    pair_scan=full["pair_scan",], room=part_of("room"),
                    room_pos=full.get(("room_pos",)), room_scan=full.get(("room_scan",)))


def _piece_sizes(rec: dict, kinds: list[str]) -> dict[str, list]:
    """The rows one scene adds to each part of the set (:func:`_pieces`), with the row
    shape and dtype: ``{"name/kind": [rows, shape, dtype]}``, small enough to keep in the
    scene's file, so that the set can be laid out before any patch is read."""
    out: dict[str, list] = {}
    for key, v in _pieces(rec, 0, kinds, {}):
        got = out.setdefault("/".join(key), [0, list(v.shape[1:]), v.dtype.str])
        got[0] += len(v)
    return out


def _pieces(rec: dict, si: int, kinds: list[str], scan_ids: dict[tuple[int, int], int]
            ) -> list[tuple[tuple, np.ndarray]]:
    """One scene's record as the rows it adds to each part of the set, in order: ``(key,
    rows)`` with keys ``(name, kind)`` for patches and ``(name,)`` for the rest. ``scan_ids``
    numbers the pairs' scans ``(scene, scan within it)`` in the order they come (filled as
    they do)."""
    out: list[tuple[tuple, np.ndarray]] = []
    for (anchors, positives, near, where), kind, j, room in rec["pairs"]:
        for k in kinds:
            out.append((("anchor", k), anchors[k]))
            out.append((("positive", k), positives[k]))
            if near is not None:
                out.append((("near", k), near[k]))
        n = len(anchors[kinds[0]])
        out.append((("scene",), np.full(n, si)))
        out.append((("kind",), np.full(n, kind, np.uint8)))
        out.append((("anchor_pos",), where["anchor"]))
        out.append((("positive_pos",), where["positive"]))
        out.append((("positive_turn",), where["turn"]))
        if "near" in where:
            out.append((("near_pos",), where["near"]))
        scan = scan_ids.setdefault((si, j), len(scan_ids))
        out.append((("pair_scan",), np.full(n, scan, np.int32)))
        if room is not None:
            for k in kinds:
                out.append((("room", k), room[0][k]))
            out.append((("room_pos",), room[1]))
            out.append((("room_scan",), np.full(len(room[1]), scan, np.int32)))
    neg = rec["negatives"]
    for k in kinds:
        out.append((("negatives", k), neg[k]))
    out.append((("negative_scene",), np.full(len(neg[kinds[0]]), si)))
    return out
