"""Writing a complete synthetic 3RScan-format dataset (``rio3d synth``).

Each scene is drawn from ``(seed, scene index)`` alone, so scenes are independent: they are
generated in parallel, each scan folder appears atomically when it is complete, a finished
scene is recorded under ``OUT/.synth/``, and a rerun skips finished scenes. The dataset-level
files (``3RScan.json``, ``objects.json``, ``splits/``) are rewritten after every scene, so
an interrupted run leaves a valid dataset of the scenes it finished.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np
import open3d as o3d

from rio3d.dataset.colors import hex_color, instance_color, instance_colors
from rio3d.dataset.conventions import matrix_to_json
from rio3d.dataset.labels import label_table
from rio3d.dataset.meta import ObjectInfo, parse_scenes, write_objects, write_scenes, write_splits
from rio3d.dataset.obj import Mesh, write_obj
from rio3d.dataset.ply import LabelledMesh, write_labels_ply
from rio3d.dataset.scan import LABELS_FILE, MESH_FILE, SEMSEG_FILE
from rio3d.dataset.semseg import OrientedBox, SegGroup, SemSeg, write_semseg
from rio3d.dataset.sequence import SequenceInfo, write_frame, write_info
from rio3d.errors import RioError
from rio3d.geometry.rotations import axis_angle_matrix, rotation_z
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform
from rio3d.synth import GENERATOR_VERSION
from rio3d.synth import real_stats as rs
from rio3d.synth.annotate import FusedScan, annotate_rescan
from rio3d.synth.changes import SceneChanger
from rio3d.synth.config import SynthConfig
from rio3d.synth.layout import build_scene
from rio3d.synth.scanner import (
    COLOR_H,
    COLOR_W,
    DEPTH_H,
    DEPTH_W,
    Renderer,
    SceneMesh,
    depth_intrinsics,
    drift,
    trajectory,
    upsample_color,
)
from rio3d.synth.scene import Instance, SceneState
from rio3d.utils.config import config_from_dict as _from_dict
from rio3d.utils.io import (
    atomic_dir,
    read_json_or_none,
    remove_stale_temporaries,
    write_json_atomic,
)
from rio3d.utils.parallel import parallel_map
from rio3d.volumes.fusion import Fusion, FusionConfig

STATE_DIR = ".synth"
LABEL_DISTANCE = 0.06
"""A mesh vertex takes the instance of the nearest true surface within this distance."""


def _scan_id(rng: np.random.Generator) -> str:
    return str(uuid.UUID(bytes=rng.bytes(16), version=4))


def scene_splits(cfg: SynthConfig) -> list[str]:
    """The split of every scene: a seeded permutation cut by the configured shares (every
    split that has a share gets at least one scene once there are enough scenes)."""
    n = cfg.scenes
    perm = np.random.default_rng(np.random.SeedSequence([cfg.seed, 99991])).permutation(n)
    tr, va, te = cfg.split
    total = tr + va + te
    n_test = int(round(n * te / total))
    n_val = int(round(n * va / total))
    if n >= 3:
        n_test = max(n_test, 1 if te > 0 else 0)
        n_val = max(n_val, 1 if va > 0 else 0)
    if tr > 0 and n_test + n_val >= n:
        n_val = max(0, n - n_test - 1)
    out = ["train"] * n
    for k, i in enumerate(perm):
        out[i] = "test" if k < n_test else "validation" if k < n_test + n_val else "train"
    return out


def _scan_frame(rng: np.random.Generator, start_xy: np.ndarray) -> np.ndarray:
    """The reference scan's coordinates: gravity aligned, origin under where the scan began."""
    return make_transform(rotation_z(rng.uniform(0, 2 * np.pi)), [start_xy[0], start_xy[1], 0.0])


def _rescan_transform(rng: np.random.Generator) -> np.ndarray:
    """A rescan-to-reference transform drawn from the real distribution."""
    ang = np.radians(rs.sample_quantiles(rng, rs.SCAN_ROTATION_DEG)) * rng.choice([-1, 1])
    tilt = np.radians(rs.sample_quantiles(rng, rs.SCAN_TILT_DEG))
    a = rng.uniform(0, 2 * np.pi)
    R = axis_angle_matrix([np.cos(a), np.sin(a), 0], tilt) @ rotation_z(ang)
    d = rs.sample_quantiles(rng, rs.SCAN_TRANSLATION_M)
    b = rng.uniform(0, 2 * np.pi)
    return make_transform(R, [d * np.cos(b), d * np.sin(b), rng.normal(0, 0.02)])


def model_box(instance: Instance, scan_from_world: np.ndarray) -> OrientedBox:
    """An instance's annotated box, as an annotator would draw it: the box of its whole
    model (seen or not) at its true pose, in the scan's coordinates. A symmetric model turns
    about its local vertical through the origin, which is the centre of its box, so the
    box's centroid lies on the symmetry axis."""
    lo, hi = instance.model.bounds()
    T = scan_from_world @ instance.pose
    return OrientedBox(apply_transform(T, ((lo + hi) / 2)[None])[0], hi - lo, T[:3, :3].copy())


class _ScanResult:
    def __init__(self, scan_id: str, counts: dict[int, int], labels: dict[int, str],
                 fused: FusedScan) -> None:
        self.scan_id = scan_id
        self.counts = counts  # instance -> labelled vertices
        self.labels = labels
        self.fused = fused  # the written mesh and the instance of each vertex


def _write_scan(folder: Path, scan_id: str, state: SceneState, W: np.ndarray,
                poses_world: np.ndarray, rng: np.random.Generator, cfg: SynthConfig,
                preview_dir: Path | None) -> _ScanResult:
    """Render, fuse and write one scan into ``folder`` (a temporary folder)."""
    gt = SceneMesh.from_state(state)
    Kd, Kc = depth_intrinsics(rng)
    renderer = Renderer(gt, Kd, cfg.sensor)
    est_world = drift(poses_world, rng, cfg.sensor)
    W_inv = invert_transform(W)
    poses = W_inv[None] @ est_world  # what the scan reports, in its own coordinates
    fusion = Fusion(FusionConfig(cfg.voxel_size, cfg.truncation, cfg.sensor.max_range))
    seq_dir = folder / "sequence"
    for i, pose_w in enumerate(poses_world):
        fr = renderer.render(pose_w, rng)
        fusion.integrate(fr.depth, Kd, poses[i], fr.color)
        if cfg.sequence:
            write_frame(seq_dir, i, upsample_color(fr.color), fr.depth, poses[i])
    if cfg.sequence:
        Kc4, Kd4 = np.eye(4), np.eye(4)
        Kc4[:3, :3], Kd4[:3, :3] = Kc, Kd
        write_info(seq_dir, SequenceInfo(COLOR_W, COLOR_H, DEPTH_W, DEPTH_H, 1000.0, Kc4, Kd4,
                                         num_frames=len(poses_world),
                                         extra={"m_versionNumber": "4",
                                                "m_sensorName": "rio3d synthetic Tango"}))
    v, f, c = fusion.mesh(cfg.min_weight)
    # labels from the nearest true surface
    scene = gt.raycaster()
    ans = scene.compute_closest_points(o3d.core.Tensor(apply_transform(W, v).astype(np.float32)))
    prim = ans["primitive_ids"].numpy().astype(np.int64)
    dist = np.linalg.norm(ans["points"].numpy() - apply_transform(W, v), axis=1)
    oid = np.where(dist < LABEL_DISTANCE, gt.instance[prim], 0).astype(np.int64)
    ids, counts = np.unique(oid[oid > 0], return_counts=True)
    small = ids[counts < cfg.min_vertices]
    oid[np.isin(oid, small)] = 0
    present = {int(i): int(n) for i, n in zip(ids, counts, strict=True) if n >= cfg.min_vertices}
    table = label_table()
    labels = {i: state.instances[i].model.label for i in present}
    info = [table[labels[i]] if i in labels else None for i in range(max(present, default=0) + 1)]

    def per_vertex(attr: str) -> np.ndarray:
        lut = np.array([getattr(x, attr) if x is not None else 0 for x in info], np.int64)
        return lut[oid]

    write_obj(folder / MESH_FILE, Mesh(v, f, c))
    write_labels_ply(folder / LABELS_FILE, LabelledMesh(
        v.astype(np.float32), instance_colors(oid), f, oid, per_vertex("global_id"),
        per_vertex("nyu40_id"), per_vertex("eigen13_id"), per_vertex("rio27_id")))
    groups = [SegGroup(i, i, labels[i], [i], model_box(state.instances[i], W_inv))
              for i in sorted(present)]
    write_semseg(folder / SEMSEG_FILE, SemSeg(scan_id, groups))
    if preview_dir is not None:
        from rio3d.render.palette import display_colors
        from rio3d.render.raycast import Camera, render_layers, save_png

        img = render_layers([(v, f, display_colors(oid, per_vertex("rio27_id")))],
                            Camera("top", 640, 480))
        save_png(preview_dir / f"{scan_id}.png", img)
    return _ScanResult(scan_id, present, labels, FusedScan(v, f, oid))


def generate_scene(root: Path, cfg: SynthConfig, index: int, preview: bool = False,
                   on_scan: Callable[[str], None] | None = None) -> dict:
    """Generate scene ``index`` of a dataset and write its scan folders; return its record
    (the scene's ``3RScan.json`` entry and ``objects.json`` entries)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, index]))
    seed = int(rng.integers(1 << 30))
    ref, _, room_type = build_scene(rng, seed, cfg.layout)
    if cfg.rescans is not None:
        n_rescans = cfg.rescans
    else:
        n_rescans = min(rs.sample_count(rng, rs.RESCANS_PER_SCENE), cfg.max_rescans)
    states: list[SceneState] = [ref]
    changes = []
    for k in range(n_rescans):
        st, ch = SceneChanger(ref, rng, seed + 1000 * (k + 1), cfg.layout.wall_gap,
                              cfg.large_furniture_weight, cfg.move_destinations).draw()
        states.append(st)
        changes.append(ch)
    ids = [_scan_id(rng) for _ in states]
    trajs = [trajectory(st, rng, cfg.frames, cfg.sensor) for st in states]
    W0 = _scan_frame(rng, trajs[0][0, :2, 3])
    M = [np.eye(4)] + [_rescan_transform(rng) for _ in range(n_rescans)]
    Ws = [W0 @ m for m in M]
    preview_dir = root / "previews" if preview else None
    results = []
    for s, (st, sid) in enumerate(zip(states, ids, strict=True)):
        scan_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, index, s, 7]))
        with atomic_dir(root / sid) as tmp:
            results.append(_write_scan(tmp, sid, st, Ws[s], trajs[s], scan_rng, cfg,
                                       preview_dir))
        if on_scan is not None:
            on_scan(sid)
    ref_present = results[0].counts
    W0_inv = invert_transform(W0)
    scans = []
    for k in range(n_rescans):
        st, res, ch = states[k + 1], results[k + 1], changes[k]
        Wi_inv = invert_transform(Ws[k + 1])
        exact = {i: Wi_inv @ st.instances[i].pose @ invert_transform(ref.instances[i].pose) @ W0
                 for i in sorted(set(ch.moved)) if i in ref_present and i in res.counts}
        changed = set(ch.moved) | set(ch.removed) | set(ch.nonrigid) | set(ch.added)
        static = sorted(i for i in ref_present if i in res.counts and i not in changed)
        ann_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, index, k, 13]))
        M_k, fitted = annotate_rescan(results[0].fused, res.fused, M[k + 1], exact, static,
                                      ann_rng, cfg.annotation)
        rigid = [{"instance_reference": i, "instance_rescan": i,
                  "symmetry": int(ref.instances[i].model.symmetry),
                  "transform": matrix_to_json(T)} for i, T in fitted.items()]
        scans.append({"reference": ids[k + 1], "transform": matrix_to_json(M_k),
                      "rigid": rigid,
                      "nonrigid": [i for i in ch.nonrigid if i in ref_present],
                      "removed": [i for i in ch.removed if i in ref_present]})
    groups: dict[int, list[int]] = {}
    for inst in ref.instances.values():
        if inst.twin_group is not None and inst.id in ref_present:
            groups.setdefault(inst.twin_group, []).append(inst.id)
    ambiguity = []
    for members in groups.values():
        if len(members) < 2:
            continue
        src = members[0]
        P_s = ref.instances[src].pose
        ambiguity.append([{"instance_source": src, "instance_target": t,
                           "transform": matrix_to_json(W0_inv @ ref.instances[t].pose @
                                                       invert_transform(P_s) @ W0)}
                          for t in members[1:]])
    table = label_table()
    objects = {}
    for res in results:
        objects[res.scan_id] = [
            {"id": str(i), "global_id": str(table[lab].global_id), "label": lab,
             "ply_color": hex_color(instance_color(i)), "attributes": {},
             "nyu40": str(table[lab].nyu40_id), "eigen13": str(table[lab].eigen13_id),
             "rio27": str(table[lab].rio27_id)}
            for i, lab in sorted(res.labels.items())]
    return {"index": index, "room_type": room_type,
            "scene": {"reference": ids[0], "type": "train", "scans": scans,
                      "ambiguity": ambiguity},
            "objects": objects}


def _config_path(root: Path) -> Path:
    return root / STATE_DIR / "config.json"


def _record_path(root: Path, index: int) -> Path:
    return root / STATE_DIR / "scenes" / f"scene-{index:05d}.json"


def _finished(root: Path, index: int) -> dict | None:
    rec = read_json_or_none(_record_path(root, index))
    if not isinstance(rec, dict):
        return None
    sc = rec["scene"]
    ids = [sc["reference"]] + [r["reference"] for r in sc["scans"]]
    return rec if all((root / i).is_dir() for i in ids) else None


def write_metadata(root: Path, records: list[dict], cfg: SynthConfig) -> None:
    """Write ``3RScan.json``, ``objects.json`` and ``splits/`` for the finished scenes."""
    splits = scene_splits(cfg)
    entries = []
    objects: dict[str, list[ObjectInfo]] = {}
    for rec in sorted(records, key=lambda r: r["index"]):
        sc = dict(rec["scene"])
        sc["type"] = splits[rec["index"]]
        entries.append(sc)
        for sid, objs in rec["objects"].items():
            objects[sid] = [ObjectInfo(int(o["id"]), int(o["global_id"]), o["label"],
                                       o["ply_color"], o["attributes"],
                                       {k: o[k] for k in ("nyu40", "eigen13", "rio27")})
                            for o in objs]
    scenes = parse_scenes(entries, root / "3RScan.json")
    write_scenes(root / "3RScan.json", scenes)
    write_objects(root / "objects.json", objects)
    write_splits(root / "splits", scenes)


def _worker(args: tuple[str, dict, int, bool]) -> dict:
    root, cfg_dict, index, preview = args
    cfg = config_from_dict(cfg_dict)
    return generate_scene(Path(root), cfg, index, preview)


def config_from_dict(d: dict) -> SynthConfig:
    """The :class:`SynthConfig` of :meth:`SynthConfig.to_dict`'s data."""
    return _from_dict(SynthConfig, d)


def generate_dataset(root: str | Path, cfg: SynthConfig, workers: int = 1,
                     preview: bool = False, progress: bool = True) -> list[dict]:
    """Generate (or finish) a dataset in ``root``.

    Raises:
        RioError: ``root`` holds a dataset made with other settings.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    cfg_path = _config_path(root)
    settings = cfg.to_dict()
    want = {**settings, "generator_version": GENERATOR_VERSION}
    if cfg_path.is_file():
        have = json.loads(cfg_path.read_text())
        if have.get("generator_version") != GENERATOR_VERSION:
            raise RioError(f"{root} holds a dataset made by generator version "
                           f"{have.get('generator_version', 'before 4')}, and this is version "
                           f"{GENERATOR_VERSION}; generate into another folder (or delete "
                           "this one) to start afresh")
        if have != want:
            diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
            raise RioError(f"{root} holds a dataset generated with other settings "
                           f"({', '.join(diff)} differ); use another folder or the same "
                           "options to resume")
        # a run killed mid-write leaves its temporaries beside the files it was replacing
        for folder in (root, root / "splits", cfg_path.parent, _record_path(root, 0).parent):
            remove_stale_temporaries(folder)
    elif any(p for p in root.iterdir() if not p.name.startswith(".")):
        raise RioError(f"{root} is not empty and is not a rio3d synthetic dataset")
    write_json_atomic(cfg_path, want, keep_unchanged=True)
    records = {}
    todo = []
    for i in range(cfg.scenes):
        rec = _finished(root, i)
        if rec is not None:
            records[i] = rec
        else:
            todo.append(i)
    if records and not todo:
        write_metadata(root, list(records.values()), cfg)
    jobs = [(str(root), settings, i, preview) for i in todo]
    for rec in parallel_map(_worker, jobs, workers, progress=progress, desc="synth",
                            unit="scene", total=cfg.scenes, initial=len(records)):
        write_json_atomic(_record_path(root, rec["index"]), rec, indent=None)
        records[rec["index"]] = rec
        write_metadata(root, list(records.values()), cfg)
    return [records[i] for i in sorted(records)]
