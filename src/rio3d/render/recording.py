"""Rerun recordings (``.rrd``) of a re-localization, for the Rerun viewer.

Needs the optional extra ``rio3d[viz]`` (rerun-sdk, pinned to :data:`RERUN_VERSIONS`:
recordings do not carry across Rerun versions). Everything is logged in the rescan's frame:

- ``world/rescan``: the rescan's vertices in their colours;
- ``world/reference``: the reference scan's vertices moved by the scan alignment (where it
  is known), in a neutral grey;
- ``world/objects/<id>-<label>/predicted``: the object's points at the predicted pose, green
  where correct (at 20 cm, 20 deg), red where wrong, in the instance colour where unknown;
- ``world/objects/<id>-<label>/true``: the same points at the true pose, blue;
- ``world/matches/<id>``: on request, for one object, its keypoint matches as segments from
  the object keypoint at the chosen RANSAC pose to its rescan keypoint: the RANSAC inliers
  green, the other matches grey.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from rio3d.dataset.colors import instance_color
from rio3d.dataset.conventions import instance_pose_in_rescan, reference_to_rescan
from rio3d.errors import UsageError
from rio3d.geometry.transforms import apply_transform

RERUN_VERSIONS = ">=0.29,<0.30"
"""The rerun-sdk releases whose recordings rio3d writes (``pip install 'rio3d[viz]'``)."""

GREEN, RED, BLUE, GREY = (40, 180, 60), (220, 50, 40), (60, 110, 230), (150, 150, 150)


def require_rerun():
    """The ``rerun`` module, or a one-line error saying how to install it."""
    try:
        import rerun
    except ImportError:
        raise UsageError("a Rerun recording needs rerun-sdk: pip install 'rio3d[viz]' "
                         f"(rerun-sdk{RERUN_VERSIONS})") from None
    return rerun


def record_pair(ds, reference: str, rescan: str, poses: Mapping[int, np.ndarray],
                out: str | Path, correct: Mapping[int, bool] | None = None,
                matches: Mapping[int, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
                ) -> Path:
    """Write a recording of one pair's predictions (see the module's docstring).

    Args:
        poses: instance -> predicted reference-to-rescan transform.
        correct: instance -> whether the prediction is right (where known).
        matches: instance -> ``(object keypoints, rescan keypoints, inlier mask)``, the object
            keypoints already at the pose they are drawn from.
    """
    rr = require_rerun()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    rec = rr.RecordingStream(application_id="rio3d")
    rec.save(str(tmp))
    res = ds.scan(rescan).labels
    rec.log("world/rescan", rr.Points3D(res.vertices, colors=res.colors[:, :3], radii=0.004),
            static=True)
    meta = ds.rescan(rescan)
    ref = ds.scan(reference)
    to_rescan = reference_to_rescan(meta)
    if to_rescan is not None:
        rec.log("world/reference", rr.Points3D(apply_transform(to_rescan, ref.labels.vertices),
                                               colors=GREY, radii=0.003), static=True)
    names = ref.instance_labels()
    for inst, T in sorted(poses.items()):
        pts = ref.instance_points(inst)
        if len(pts) == 0:
            continue
        base = f"world/objects/{inst}-{names.get(inst, 'object').replace(' ', '_')}"
        ok = None if correct is None else correct.get(inst)
        colour = instance_color(inst) if ok is None else (GREEN if ok else RED)
        rec.log(f"{base}/predicted", rr.Points3D(apply_transform(T, pts), colors=colour,
                                                 radii=0.006), static=True)
        truth = instance_pose_in_rescan(meta, inst)
        if truth is not None:
            rec.log(f"{base}/true", rr.Points3D(apply_transform(truth, pts), colors=BLUE,
                                                radii=0.006), static=True)
    for inst, (src, tgt, inlier) in (matches or {}).items():
        strips = np.stack([src, tgt], axis=1)
        colours = np.where(np.asarray(inlier, bool)[:, None], GREEN, GREY).astype(np.uint8)
        rec.log(f"world/matches/{inst}", rr.LineStrips3D(strips, colors=colours, radii=0.002),
                static=True)
    rec.flush()
    del rec  # closes the file
    tmp.replace(out)
    return out
