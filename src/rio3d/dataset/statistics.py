"""Distributions of a dataset's scene changes, as measured on the real 3RScan.

The keys match :data:`rio3d.synth.real_stats.REAL_SUMMARY`, so a synthetic dataset and the
real figures can be put side by side (``benchmarks/synth_statistics.py``).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.geometry.rotations import rotation_angle_deg, tilt_angle_deg


def _q(x: list[float], qs: dict[str, float]) -> dict[str, float | None]:
    if not x:
        return {k: None for k in qs}
    return {k: float(np.percentile(x, 100 * q)) for k, q in qs.items()}


def change_statistics(ds: Dataset) -> dict:
    """Rescans per scene, changes per rescan, object motions (expressed in the reference
    frame: ``scan transform @ rigid transform``), symmetry shares and scan-to-scan transforms,
    over every rescan with transforms."""
    rescans = Counter(len(s.scans) for s in ds.scenes)
    rigid, removed, nonrigid = [], [], []
    angles, tilts = [], []
    scan_rot, scan_tilt, scan_t = [], [], []
    sym = Counter()
    for scene in ds.scenes:
        for r in scene.scans:
            if r.transform is None:
                continue
            rigid.append(len(r.rigid))
            removed.append(len(r.removed))
            nonrigid.append(len(r.nonrigid))
            scan_rot.append(rotation_angle_deg(r.transform[:3, :3]))
            scan_tilt.append(tilt_angle_deg(r.transform[:3, :3]))
            scan_t.append(float(np.linalg.norm(r.transform[:3, 3])))
            for e in r.rigid:
                if e.transform is None:
                    continue
                motion = r.transform @ e.transform  # reference frame to reference frame
                angles.append(rotation_angle_deg(motion[:3, :3]))
                tilts.append(tilt_angle_deg(motion[:3, :3]))
                sym[e.symmetry.short_name] += 1
    n_sym = sum(sym.values())
    return {
        "rescans_per_scene": dict(sorted(rescans.items())),
        "rigid_per_rescan": {**_q(rigid, {"p10": 0.1, "median": 0.5, "p90": 0.9}),
                             "max": max(rigid, default=None)},
        "removed_per_rescan": {**_q(removed, {"median": 0.5, "p90": 0.9}),
                               "max": max(removed, default=None)},
        "nonrigid_per_rescan": {**_q(nonrigid, {"median": 0.5, "p90": 0.9}),
                                "max": max(nonrigid, default=None)},
        "rotation_deg": _q(angles, {"p10": 0.1, "p25": 0.25, "median": 0.5, "p75": 0.75,
                                    "p90": 0.9, "p99": 0.99}),
        "tilt_deg": _q(tilts, {"median": 0.5, "p90": 0.9, "p95": 0.95, "p99": 0.99}),
        "scan_rotation_deg": _q(scan_rot, {"p10": 0.1, "median": 0.5, "p90": 0.9}),
        "scan_tilt_deg": _q(scan_tilt, {"median": 0.5, "p99": 0.99}),
        "scan_translation_m": _q(scan_t, {"p10": 0.1, "median": 0.5, "p90": 0.9}),
        "symmetry_share": {k: (sym[k] / n_sym if n_sym else None)
                           for k in ("none", "C2", "C4", "Cinf")},
        "counts": {"scenes": len(ds.scenes), "rescans": len(rigid), "rigid": len(angles)},
    }
