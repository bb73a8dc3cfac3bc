"""Checking a dataset folder (``rio3d validate``): every problem, each with its path."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rio3d.dataset.meta import SPLIT_FILES, Scene
from rio3d.dataset.ply import LABEL_PROPERTIES
from rio3d.dataset.root import META_FILE, Dataset
from rio3d.dataset.scan import LABELS_FILE, MESH_FILE, SEMSEG_FILE, Scan
from rio3d.errors import DatasetError
from rio3d.geometry.transforms import is_rigid


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a dataset."""

    path: Path
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


def _check_meta(ds: Dataset) -> list[Problem]:
    out = []
    meta = ds.root / META_FILE
    for sc in ds.scenes:
        for r in sc.scans:
            if r.transform is not None and not is_rigid(r.transform):
                out.append(Problem(meta, f"rescan {r.scan_id}: transform is not rigid"))
            for e in r.rigid:
                if e.transform is not None and not is_rigid(e.transform):
                    out.append(Problem(meta, f"rescan {r.scan_id}: rigid transform of instance "
                                             f"{e.instance_reference} is not rigid"))
            both = sorted({e.instance_reference for e in r.rigid} &
                          (set(r.nonrigid) | set(r.removed)))
            if both:
                out.append(Problem(meta, f"rescan {r.scan_id}: instances {both} are rigid "
                                         "changes and also non-rigid or removed"))
    try:
        files = ds.split_files
    except DatasetError as exc:
        return [*out, Problem(exc.path or ds.root, exc.problem)]
    by_ref = {s.reference: s for s in ds.scenes}
    for split, ids in files.items():
        path = ds.root / "splits" / SPLIT_FILES[split]
        for sid in ids:
            sc = by_ref.get(sid)
            if sc is None:
                out.append(Problem(path, f"{sid} is not a reference scan of {META_FILE}"))
            elif sc.split != split:
                out.append(Problem(path, f"{sid} is a {sc.split} scene in {META_FILE}"))
    try:
        ds.objects  # noqa: B018  (parse check)
    except DatasetError as exc:
        out.append(Problem(exc.path or ds.root, exc.problem))
    return out


def _ids_needed(sc: Scene) -> dict[str, set[int]]:
    """Instance ids each scan's labels must contain, by scan id."""
    need: dict[str, set[int]] = {sc.reference: set()}
    for g in sc.ambiguity:
        for p in g:
            need[sc.reference] |= {p.instance_source, p.instance_target}
    for r in sc.scans:
        need.setdefault(r.scan_id, set())
        for e in r.rigid:
            need[sc.reference].add(e.instance_reference)
            need[r.scan_id].add(e.instance_rescan)
        need[sc.reference] |= set(r.removed) | set(r.nonrigid)
    return need


def check_scan(scan: Scan, needed_ids: Iterable[int] = ()) -> list[Problem]:
    """Check one scan folder: files present and parseable, PLY and OBJ agree, ids present."""
    out: list[Problem] = []
    p = scan.path

    def load(name: str, fn: Callable[[], object]) -> object | None:
        if not (p / name).is_file():
            out.append(Problem(p / name, "file missing"))
            return None
        try:
            return fn()
        except DatasetError as exc:
            out.append(Problem(exc.path or p / name, exc.problem))
            return None

    mesh = load(MESH_FILE, lambda: scan.mesh)
    labels = load(LABELS_FILE, lambda: scan.labels)
    semseg = load(SEMSEG_FILE, lambda: scan.semseg)
    if labels is not None:
        missing = [n for n, _ in LABEL_PROPERTIES if n not in labels.properties]
        if missing:
            out.append(Problem(p / LABELS_FILE, f"vertex properties missing: {missing}"))
    if mesh is not None and labels is not None and len(mesh.vertices) != len(labels.vertices):
        out.append(Problem(p / LABELS_FILE, f"{len(labels.vertices)} vertices, but {MESH_FILE} "
                                            f"has {len(mesh.vertices)}"))
    if mesh is not None and labels is not None and len(mesh.vertices) == len(labels.vertices):
        err = np.abs(mesh.vertices - labels.vertices).max(initial=0)
        if err > 1e-3:
            out.append(Problem(p / LABELS_FILE, f"vertex positions differ from {MESH_FILE} by "
                                                f"up to {err:.3g} m"))
    if labels is not None:
        present = set(int(i) for i in labels.instance_ids())
        missing_ids = sorted(set(needed_ids) - present)
        if missing_ids:
            out.append(Problem(p / LABELS_FILE, f"instance ids listed in {META_FILE} have no "
                                                f"labelled vertex: {missing_ids}"))
        if semseg is not None:
            extra = sorted({g.object_id for g in semseg.groups} - present)
            if extra:
                out.append(Problem(p / SEMSEG_FILE, f"segGroups objectIds without labelled "
                                                    f"vertices: {extra}"))
    if scan.has_sequence:
        try:
            with scan.sequence() as seq:
                if not seq.frame_ids:
                    out.append(Problem(seq.source, "sequence has no frames"))
                else:
                    if seq.info.num_frames and seq.info.num_frames != len(seq.frame_ids):
                        out.append(Problem(seq.source, f"_info.txt says {seq.info.num_frames} "
                                                       f"frames, found {len(seq.frame_ids)}"))
                    for fr in {seq.frame_ids[0], seq.frame_ids[-1]}:
                        d = seq.depth(fr)
                        if d.shape != (seq.info.depth_height, seq.info.depth_width):
                            out.append(Problem(seq.source, f"frame {fr}: depth is {d.shape}, "
                                                           "_info.txt says "
                                                           f"{seq.info.depth_height}x"
                                                           f"{seq.info.depth_width}"))
                        seq.color(fr)
                        seq.pose(fr)
        except DatasetError as exc:
            out.append(Problem(exc.path or p, exc.problem))
    return out


def validate_dataset(root: str | Path, progress: bool = False) -> list[Problem]:
    """Every problem found in a dataset root. Scan folders that are absent are skipped."""
    try:
        ds = Dataset(root)
    except DatasetError as exc:
        return [Problem(exc.path or Path(root), exc.problem)]
    problems = _check_meta(ds)
    jobs = []
    for sc in ds.scenes:
        need = _ids_needed(sc)
        for sid in sc.scan_ids:
            scan = ds.scan(sid)
            if scan.exists:
                jobs.append((scan, need.get(sid, set())))
    it: Iterable = jobs
    if progress:
        from tqdm import tqdm

        it = tqdm(jobs, desc="validate", unit="scan")
    for scan, need in it:
        problems.extend(check_scan(scan, need))
    return problems
