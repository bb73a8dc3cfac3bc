"""Scoring predictions against a dataset's ground truth (``rio3d evaluate``)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from rio3d.benchmark.metrics import (
    PoseError,
    TranslationMode,
    best_pose_error,
    summarize,
)
from rio3d.dataset.conventions import GroundTruthPose, valid_ground_truth_poses
from rio3d.dataset.labels import label_table
from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import META_FILE, Dataset
from rio3d.dataset.semseg import OrientedBox
from rio3d.errors import DatasetError
from rio3d.geometry.symmetry import Symmetry


@dataclass
class InstanceResult:
    """The outcome for one scored instance."""

    reference: str
    rescan: str
    instance: int
    label: str | None
    rio7: str | None
    symmetry: Symmetry
    error: PoseError | None
    """None when the predictions file has no pose for this instance (a failure)."""
    ground_truth: list[GroundTruthPose] = field(default_factory=list, repr=False)
    """The valid ground-truth poses the error was taken against."""
    centre: np.ndarray | None = field(default=None, repr=False)
    """The point whose displacement is the translation error (reference coordinates)."""
    mode: TranslationMode = "centre"

    def error_of(self, transform: np.ndarray) -> PoseError:
        """The error another pose of this instance would have, scored exactly as this one."""
        return best_pose_error(transform, self.ground_truth, self.symmetry, self.centre,
                               self.mode)


@dataclass
class Evaluation:
    """Per-instance results and their summary (the ``--json`` output)."""

    results: list[InstanceResult] = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def instance_centre(scan, instance: int, symmetry: Symmetry) -> np.ndarray:
    """The point of an instance whose displacement is its translation error.

    Without symmetry: the mean of its labelled vertices in the reference scan. For a C2, C4
    or C-infinity object that point is moved onto the symmetry axis, since any point off the
    axis moves under the symmetry and a pose turned about the true axis would otherwise show
    a translation error. The axis is the vertical through the centroid of the object's
    annotated box (``semseg.v2.json``, ``segGroups[].obb.centroid``); only where the
    annotation has no box is it the vertical through the centre of the labelled vertices'
    gravity-aligned box, which a partly scanned object can shift by centimetres.
    """
    c = scan.instance_centre(instance)
    if Symmetry.parse(int(symmetry)) is not Symmetry.NONE:
        c = c.copy()
        box = scan.instance_box(instance)
        if box is None:
            box = OrientedBox.from_points(scan.instance_points(instance))
        c[:2] = box.centroid[:2]
    return c


def select_predictions(predictions: Iterable[Prediction]) -> dict[tuple[str, int], Prediction]:
    """One prediction per (rescan, instance): the highest score, else the first."""
    chosen: dict[tuple[str, int], Prediction] = {}
    for p in predictions:
        key = (p.rescan, p.instance)
        old = chosen.get(key)
        if old is None or (p.score is not None and (old.score is None or p.score > old.score)):
            chosen[key] = p
    return chosen


def evaluate(ds: Dataset, predictions: list[Prediction],
             translation_error: TranslationMode = "centre",
             rescans: Iterable[str] | None = None) -> Evaluation:
    """Score predictions.

    The instances scored are every rigid entry with a transform, in every rescan the
    predictions name (or in ``rescans`` when given); an instance without a prediction counts
    as a failure. Predictions for instances that are not rigid entries are ignored.

    Raises:
        DatasetError: a prediction names an unknown rescan or the wrong reference, or a
            reference scan needed for an instance centre is missing or malformed.
    """
    meta = ds.root / META_FILE
    names = list(dict.fromkeys(p.rescan for p in predictions)) if rescans is None else list(
        dict.fromkeys(rescans))
    for p in predictions:
        if p.rescan not in ds or ds.is_reference(p.rescan):
            raise DatasetError(meta, f"prediction names {p.rescan!r}, which is not a rescan")
        sc = ds.scene_of(p.rescan)
        if p.reference != sc.reference:
            raise DatasetError(meta, f"prediction for rescan {p.rescan} names reference "
                                     f"{p.reference}, but its reference is {sc.reference}")
    chosen = select_predictions(predictions)
    table = label_table()
    out = Evaluation()
    scans: dict[str, object] = {}
    for rid in names:
        rescan = ds.rescan(rid)
        scene = ds.scene_of(rid)
        ref = scans.setdefault(scene.reference, ds.scan(scene.reference))
        for entry in rescan.rigid:
            if entry.transform is None:
                continue
            inst = entry.instance_reference
            gts = valid_ground_truth_poses(scene, rescan, inst)
            if not gts:  # a rigid entry that the rescan also lists as non-rigid or removed
                raise DatasetError(meta, f"rescan {rid}: instance {inst} has a rigid "
                                         "transform but is also listed as non-rigid or "
                                         "removed (rio3d validate lists every such entry)")
            label = ds.instance_label(scene.reference, inst)
            rio7 = table.rio7(label) if label else None
            pred = chosen.get((rid, inst))
            centre = instance_centre(ref, inst, entry.symmetry)
            res = InstanceResult(scene.reference, rid, inst, label, rio7, entry.symmetry, None,
                                 gts, centre, translation_error)
            if pred is not None:
                res.error = res.error_of(pred.transform)
            out.results.append(res)
    out.summary = summarize([r.error for r in out.results], [r.rio7 for r in out.results])
    return out
