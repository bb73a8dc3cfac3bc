"""The one home of the 3RScan transform conventions.

- Matrices in JSON files are 16 numbers in COLUMN-MAJOR order (translation at 12, 13, 14).
- ``scans[i].transform`` maps rescan coordinates into the reference scan's coordinates.
- ``rigid[j].transform`` maps an instance as it lies in the reference scan to where it lies
  in the rescan, in the rescan's own coordinates. For an object that did not move it equals
  ``inv(scans[i].transform)``. This is what the re-localization benchmark predicts.
- ``symmetry`` codes: see :class:`rio3d.geometry.Symmetry` (0 none, 1 C2, 2 C4, 3 C-inf).
- ``ambiguity`` groups list interchangeable instances of the reference scan; each entry's
  ``transform`` maps ``instance_source`` onto ``instance_target`` in reference coordinates.
  Putting an object where its interchangeable twin lies in the rescan is also correct.
- Camera poses (``frame-*.pose.txt``) are ROW-major 4x4 text, camera to world, OpenCV axes.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rio3d.errors import DatasetError
from rio3d.geometry.transforms import invert_transform

if TYPE_CHECKING:
    from pathlib import Path

    from rio3d.dataset.records import Rescan, Scene


def matrix_from_json(values: object, *, path: str | Path | None = None,
                     where: str = "transform") -> np.ndarray:
    """Read 16 column-major numbers (as stored in 3RScan.json) into a 4x4 float64 array.

    Raises:
        DatasetError: when ``values`` is not a list of 16 finite numbers.
    """
    if not isinstance(values, list | tuple) or len(values) != 16:
        n = len(values) if isinstance(values, list | tuple) else type(values).__name__
        raise DatasetError(path, f"{where}: expected a list of 16 numbers, got {n}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise DatasetError(path, f"{where}: {v!r} is not a finite number")
        out.append(float(v))
    return np.asarray(out, dtype=np.float64).reshape(4, 4, order="F")


def matrix_to_json(T: np.ndarray) -> list[float]:
    """Write a 4x4 array as 16 column-major numbers (the inverse of :func:`matrix_from_json`)."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {T.shape}")
    return [float(x) for x in T.reshape(16, order="F")]


def pose_from_text(text: str, *, path: str | Path | None = None) -> np.ndarray:
    """Parse a row-major 4x4 camera pose (``frame-*.pose.txt``)."""
    try:
        vals = [float(x) for x in text.split()]
    except ValueError as exc:
        raise DatasetError(path, f"camera pose: {exc}") from None
    if len(vals) != 16 or not all(math.isfinite(v) for v in vals):
        raise DatasetError(path, f"camera pose: expected 16 finite numbers, got {len(vals)}")
    return np.asarray(vals, dtype=np.float64).reshape(4, 4)


def pose_to_text(T: np.ndarray) -> str:
    """Format a camera pose as the row-major text of ``frame-*.pose.txt``."""
    T = np.asarray(T, dtype=np.float64)
    return "\n".join(" ".join(f"{v:.9g}" for v in row) for row in T) + "\n"


def rescan_to_reference(rescan: Rescan) -> np.ndarray | None:
    """The 4x4 map from a rescan's coordinates to its reference scan's (None when stripped)."""
    return None if rescan.transform is None else np.array(rescan.transform)


def reference_to_rescan(rescan: Rescan) -> np.ndarray | None:
    """The pose of every unmoved object: the inverse of the scan transform (None if stripped)."""
    T = rescan_to_reference(rescan)
    return None if T is None else invert_transform(T)


def instance_pose_in_rescan(rescan: Rescan, instance: int) -> np.ndarray | None:
    """Reference-to-rescan transform of one instance: its rigid entry, else the unmoved pose.

    Returns None when the instance was removed, changed non-rigidly, or the needed transform
    is not stored (test split).
    """
    if instance in rescan.removed or instance in rescan.nonrigid:
        return None
    for entry in rescan.rigid:
        if entry.instance_reference == instance:
            return None if entry.transform is None else np.array(entry.transform)
    return reference_to_rescan(rescan)


def ambiguity_twins(scene: Scene, instance: int) -> dict[int, np.ndarray]:
    """Every interchangeable twin of ``instance`` with the transform mapping it onto the twin.

    The ambiguity entries are edges of a graph; transforms compose along paths, so a group
    given as one source with many targets also relates the targets to one another. The
    transforms are in reference coordinates.
    """
    edges: dict[int, list[tuple[int, np.ndarray]]] = {}
    for group in scene.ambiguity:
        for pair in group:
            if pair.transform is None:
                continue
            edges.setdefault(pair.instance_source, []).append((pair.instance_target,
                                                               pair.transform))
            edges.setdefault(pair.instance_target, []).append((pair.instance_source,
                                                               invert_transform(pair.transform)))
    found: dict[int, np.ndarray] = {instance: np.eye(4)}
    queue = deque([instance])
    while queue:
        a = queue.popleft()
        for b, T_ab in edges.get(a, []):
            if b not in found:
                found[b] = T_ab @ found[a]
                queue.append(b)
    found.pop(instance)
    return found


@dataclass(frozen=True)
class GroundTruthPose:
    """One valid ground-truth pose of an instance in a rescan.

    Attributes:
        transform: reference-to-rescan 4x4 transform of the instance.
        via: the instance whose rescan location this pose uses: the instance itself, or an
            interchangeable twin of its ambiguity group.
    """

    transform: np.ndarray
    via: int


def valid_ground_truth_poses(scene: Scene, rescan: Rescan, instance: int
                             ) -> list[GroundTruthPose]:
    """Every valid ground-truth pose of a reference instance in one of its rescans.

    The first is the instance's own (its rigid transform, or the inverse scan transform when
    it did not move); then one per interchangeable twin still present in the rescan: the twin's
    rescan pose composed with the map from the instance onto the twin. Empty when nothing is
    known (a removed instance, or stripped test-split transforms).
    """
    poses: list[GroundTruthPose] = []
    own = instance_pose_in_rescan(rescan, instance)
    if own is not None:
        poses.append(GroundTruthPose(own, instance))
    for twin, T_to_twin in sorted(ambiguity_twins(scene, instance).items()):
        T_twin = instance_pose_in_rescan(rescan, twin)
        if T_twin is not None:
            poses.append(GroundTruthPose(T_twin @ T_to_twin, twin))
    return poses

