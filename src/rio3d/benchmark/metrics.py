"""The metric definitions of the re-localization benchmark (paper, sections 3.4 and 5.2).

A prediction is a reference-to-rescan transform of one instance. Its error against the
ground truth is

- rotation: the angle of ``R_pred^-1 R_gt``, minimised over the object's symmetry about its
  up axis (C2, C4, C-infinity) and over every valid ground-truth pose (the instance's own and
  those of its interchangeable twins);
- translation, two definitions:
  ``centre`` (default): the distance between where the prediction and the ground truth put
  the instance's centre (the mean of its labelled reference vertices; for a symmetric object
  that point moved onto its symmetry axis, see :func:`rio3d.benchmark.evaluate.instance_centre`).
  A transform's raw
  translation is about the scan origin, so for an object metres away it mixes the rotation
  error in; the centre distance does not.
  ``literal``: the paper's ``|t_pred - t_gt|``, with ``t_gt`` the translation of the
  ground-truth pose turned by the symmetry that best matches the predicted rotation.

It is correct at a threshold when both errors are within it: 10 cm / 10 degrees and
20 cm / 20 degrees. The reported medians (MRE, MTE) are over the correct predictions at each
threshold, and per-class recall uses the RIO7 classes at 20 cm / 20 degrees.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rio3d.dataset.conventions import GroundTruthPose
from rio3d.dataset.labels import RIO7_CLASSES
from rio3d.geometry.symmetry import (
    Symmetry,
    closest_symmetric_rotation,
    symmetric_rotation_error_deg,
)
from rio3d.geometry.transforms import apply_transform

TranslationMode = Literal["centre", "literal"]
THRESHOLDS: tuple[tuple[float, float], ...] = ((0.10, 10.0), (0.20, 20.0))
"""(translation in metres, rotation in degrees) thresholds, tightest first."""
THRESHOLD_KEYS = ("at_10cm_10deg", "at_20cm_20deg")
CLASS_THRESHOLD = 1
"""Index into THRESHOLDS of the threshold the per-class recall uses (20 cm / 20 deg)."""


@dataclass(frozen=True)
class PoseError:
    """The error of one prediction against its best-matching valid ground-truth pose."""

    rotation_deg: float
    translation_m: float
    via: int
    """The instance whose rescan location matched (the instance itself, or a twin)."""

    def correct(self, threshold: tuple[float, float]) -> bool:
        t_max, r_max = threshold
        return self.translation_m <= t_max and self.rotation_deg <= r_max

    @property
    def score(self) -> float:
        """Error relative to the tightest threshold; the best valid pose minimises it."""
        t_max, r_max = THRESHOLDS[0]
        return max(self.rotation_deg / r_max, self.translation_m / t_max)


def pose_error(T_pred: np.ndarray, T_gt: np.ndarray, symmetry: Symmetry | int,
               centre: np.ndarray, mode: TranslationMode = "centre") -> tuple[float, float]:
    """(rotation error in degrees, translation error in metres) against one ground-truth pose.

    Args:
        T_pred, T_gt: reference-to-rescan 4x4 transforms.
        symmetry: the instance's symmetry code about the reference +z axis.
        centre: the instance's centre in reference coordinates (the symmetry axis passes
            through it).
        mode: ``centre`` or ``literal`` translation error (see the module docstring).
    """
    T_pred = np.asarray(T_pred, dtype=np.float64)
    T_gt = np.asarray(T_gt, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    rot = symmetric_rotation_error_deg(T_pred[:3, :3], T_gt[:3, :3], symmetry)
    if mode == "centre":
        d = apply_transform(T_pred, c[None]) - apply_transform(T_gt, c[None])
        return rot, float(np.linalg.norm(d))
    if mode != "literal":
        raise ValueError(f"unknown translation error mode {mode!r}")
    R_best = closest_symmetric_rotation(T_pred[:3, :3], T_gt[:3, :3], symmetry)
    Rz = T_gt[:3, :3].T @ R_best  # the symmetry turn, about the vertical through the centre
    t_sym = T_gt[:3, :3] @ (c - Rz @ c) + T_gt[:3, 3]
    return rot, float(np.linalg.norm(T_pred[:3, 3] - t_sym))


def best_pose_error(T_pred: np.ndarray, ground_truth: Sequence[GroundTruthPose],
                    symmetry: Symmetry | int, centre: np.ndarray,
                    mode: TranslationMode = "centre") -> PoseError:
    """The error against the valid ground-truth pose that fits the prediction best.

    "Best" minimises ``max(rot / 10 deg, trans / 10 cm)``; because the two thresholds keep the
    same ratio, a prediction is correct at a threshold exactly when this pose is within it.
    """
    if not ground_truth:
        raise ValueError("no ground-truth pose to compare with")
    best: PoseError | None = None
    for g in ground_truth:
        r, t = pose_error(T_pred, g.transform, symmetry, centre, mode)
        e = PoseError(r, t, g.via)
        if best is None or e.score < best.score:
            best = e
    assert best is not None
    return best


def _median(xs: list[float]) -> float | None:
    return float(np.median(xs)) if xs else None


def summarize(errors: Sequence[PoseError | None], classes: Sequence[str | None]
              ) -> dict:
    """The benchmark summary (the ``--json`` output of ``rio3d evaluate``).

    Args:
        errors: one per scored instance; None for a missing prediction (a failure).
        classes: the RIO7 class of each instance (None for none).
    """
    if len(errors) != len(classes):
        raise ValueError("errors and classes must have one entry per instance")
    n = len(errors)
    out: dict = {"instances": n}
    for key, thr in zip(THRESHOLD_KEYS, THRESHOLDS, strict=True):
        ok = [e for e in errors if e is not None and e.correct(thr)]
        out[key] = {
            "recall": 100.0 * len(ok) / n if n else 0.0,
            "mre_deg": _median([e.rotation_deg for e in ok]),
            "mte_m": _median([e.translation_m for e in ok]),
        }
    thr = THRESHOLDS[CLASS_THRESHOLD]
    per: dict[str, float | None] = {}
    for cls in RIO7_CLASSES:
        idx = [i for i, c in enumerate(classes) if c == cls]
        if not idx:
            per[cls] = None
            continue
        hits = sum(1 for i in idx if errors[i] is not None and errors[i].correct(thr))
        per[cls] = 100.0 * hits / len(idx)
    present = [v for v in per.values() if v is not None]
    per["average"] = float(np.mean(present)) if present else 0.0
    out["per_class_at_20cm_20deg"] = per
    return out
