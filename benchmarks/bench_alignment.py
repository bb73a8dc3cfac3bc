"""The change masks' scan alignment with its default settings against the full one.

For every (reference, rescan) pair of the datasets given, aligns the pair's down-sampled
clouds twice with :func:`rio3d.pose.changes.align_scans`: with ``ChangeConfig()`` and with
every coarse point matched and the first fine ICP round on the 5 cm grid
(``max_matches=0, coarse_spacing=0.05``, the settings before the defaults). Prints each
pair's fitness and the difference of the two transforms, then the seconds per pair of each
and the largest differences::

    python benchmarks/bench_alignment.py data/dev10-v5 data/dev10b-v5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.geometry.rotations import rotation_angle_deg
from rio3d.pose.changes import ChangeConfig, align_scans
from rio3d.volumes.scene import SceneGeometry

SETTINGS = {"full": ChangeConfig(max_matches=0, coarse_spacing=0.05),
            "default": ChangeConfig()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", type=Path, nargs="+", help="dataset roots")
    args = ap.parse_args(argv)
    seconds = dict.fromkeys(SETTINGS, 0.0)
    worst_deg = worst_m = 0.0
    n = 0
    for root in args.roots:
        ds = Dataset(root)
        for scene in ds.scenes_in("all"):
            ref = SceneGeometry.from_scan(ds.scan(scene.reference))
            ref_pts, ref_nrm = ref.cloud()
            for r in scene.scans:
                res = SceneGeometry.from_scan(ds.scan(r.scan_id))
                res_pts, res_nrm = res.cloud()
                tree = res.cloud_tree()
                found = {}
                for name, cfg in SETTINGS.items():
                    t = time.perf_counter()
                    found[name] = align_scans(ref_pts, ref_nrm, res_pts, res_nrm, cfg, tree)
                    seconds[name] += time.perf_counter() - t
                (A, fa), (B, fb) = found["full"], found["default"]
                deg = float(rotation_angle_deg(A[:3, :3] @ B[:3, :3].T))
                m = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
                worst_deg, worst_m = max(worst_deg, deg), max(worst_m, m)
                n += 1
                print(f"{r.scan_id}: fitness {fa:.4f} (full) {fb:.4f} (default), "
                      f"{deg:.2e} deg, {m:.2e} m apart", flush=True)
    k = max(n, 1)
    print(f"{n} pairs; seconds per pair: full {seconds['full'] / k:.2f}, default "
          f"{seconds['default'] / k:.2f}; largest difference {worst_deg:.2e} deg, "
          f"{worst_m:.2e} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
