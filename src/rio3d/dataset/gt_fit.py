"""How well a dataset's ground truth fits its scans.

A pose annotation is only as good as its fit to the reconstructions: where point-to-plane
ICP started at the ground truth moves an object, the benchmark's 10 cm threshold is partly
spent on the annotation's own error. For every rescan this module runs that ICP, for each
object, from its ground-truth pose against the whole rescan mesh (the re-localizer's
refinement does the same with a predicted pose), and reports how far the object's centre
moves:

- static objects: every instance annotated in both scans that did not change, structure
  (walls, floor, ceiling, doors, windows) excluded;
- moved objects: every rigid entry with a transform.

It reads the scans' labels PLY and mesh only, so it applies to real data as to generated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from rio3d.dataset.conventions import instance_pose_in_rescan
from rio3d.dataset.labels import label_table
from rio3d.dataset.root import Dataset
from rio3d.geometry.icp import icp_refine, vertex_normals
from rio3d.geometry.transforms import apply_transform

STRUCTURE_LABELS = frozenset({"wall", "floor", "ceiling", "door", "window", "doorframe"})


@dataclass
class RescanFit:
    """ICP displacements of one rescan's objects from their ground-truth poses (metres)."""

    rescan: str
    static: dict[int, float] = field(default_factory=dict)
    moved: dict[int, float] = field(default_factory=dict)

    @property
    def static_median(self) -> float | None:
        return float(np.median(list(self.static.values()))) if self.static else None


def _is_structure(label: str | None) -> bool:
    if label is None:
        return False
    info = label_table().get(label)
    return label in STRUCTURE_LABELS or (info is not None and info.rio7 == "structure")


def icp_displacement(points: np.ndarray, T: np.ndarray, tree: cKDTree, target: np.ndarray,
                     normals: np.ndarray, max_distance: float = 0.05,
                     iterations: int = 30) -> float:
    """How far point-to-plane ICP from ``T`` moves the centre of ``points``."""
    T_icp, _ = icp_refine(points, target, normals, T, max_distance, iterations, tree=tree)
    c = np.asarray(points, np.float64).mean(axis=0, keepdims=True)
    return float(np.linalg.norm(apply_transform(T_icp, c) - apply_transform(T, c)))


def rescan_fit(ds: Dataset, rescan_id: str, max_distance: float = 0.05,
               min_points: int = 30) -> RescanFit:
    """ICP displacements of the static and the moved objects of one rescan."""
    scene = ds.scene_of(rescan_id)
    rescan = ds.rescan(rescan_id)
    ref, res = ds.scan(scene.reference), ds.scan(rescan_id)
    mesh = res.mesh
    target = np.asarray(mesh.vertices, np.float64)
    normals = vertex_normals(target, mesh.faces)
    tree = cKDTree(target)
    res_ids = set(np.unique(res.labels.object_id).tolist())
    changed = ({e.instance_reference for e in rescan.rigid} | set(rescan.removed)
               | set(rescan.nonrigid))
    moved = {e.instance_reference for e in rescan.rigid if e.transform is not None}
    out = RescanFit(rescan_id)
    lab = ref.labels
    for inst in np.unique(lab.object_id).tolist():
        if inst == 0:
            continue
        pts = lab.instance_points(inst)
        if len(pts) < min_points:
            continue
        if inst in moved:
            bucket = out.moved
        elif (inst in changed or inst not in res_ids
              or _is_structure(ds.instance_label(scene.reference, inst))):
            continue
        else:
            bucket = out.static
        T = instance_pose_in_rescan(rescan, inst)
        if T is None:
            continue
        bucket[int(inst)] = icp_displacement(pts, T, tree, target, normals, max_distance)
    return out


def dataset_fit(ds: Dataset, split: str | None = None) -> list[RescanFit]:
    """:func:`rescan_fit` for every rescan with a transform."""
    return [rescan_fit(ds, r.scan_id) for _, r in ds.pairs(split) if r.transform is not None]


def fit_summary(fits: list[RescanFit]) -> dict:
    """Median and 90th percentile of the per-rescan median static displacement, and of the
    moved objects' displacements (metres)."""
    st = [f.static_median for f in fits if f.static_median is not None]
    mv = [d for f in fits for d in f.moved.values()]

    def q(x: list[float]) -> dict:
        if not x:
            return {"n": 0, "median": None, "p90": None}
        return {"n": len(x), "median": float(np.median(x)), "p90": float(np.percentile(x, 90))}

    return {"rescans": len(fits), "static_per_rescan": q(st), "moved": q(mv)}
