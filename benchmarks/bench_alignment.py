"""The change masks' scan alignment with its default settings against fuller ones.

For every (reference, rescan) pair of the datasets given, aligns the pair's down-sampled
clouds with :func:`rio3d.pose.changes.align_scans` three ways: with every coarse point
matched, the first fine ICP round on the 5 cm grid, every candidate refined to its own end
and the fine rounds to a step of 1e-6 (``full``: the settings before the defaults); with
only the candidates unmerged and the 1e-6 step (``unmerged``); and with ``ChangeConfig()``
(``default``). Prints each pair's fitness and the difference of each transform from the
full one, then the seconds per pair of each and the largest differences::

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

SETTINGS = {"full": ChangeConfig(max_matches=0, coarse_spacing=0.05, merge=0.0,
                                 icp_tolerance=1e-6),
            "unmerged": ChangeConfig(merge=0.0, icp_tolerance=1e-6),
            "default": ChangeConfig()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", type=Path, nargs="+", help="dataset roots")
    args = ap.parse_args(argv)
    seconds = dict.fromkeys(SETTINGS, 0.0)
    worst = {name: [0.0, 0.0] for name in SETTINGS}  # degrees, metres from the full one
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
                A, _ = found["full"]
                parts = []
                for name, (B, fit) in found.items():
                    deg = float(rotation_angle_deg(A[:3, :3] @ B[:3, :3].T))
                    m = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
                    worst[name] = [max(worst[name][0], deg), max(worst[name][1], m)]
                    parts.append(f"{name} fitness {fit:.4f}, {deg:.2e} deg, {m:.2e} m")
                n += 1
                print(f"{r.scan_id}: " + "; ".join(parts), flush=True)
    k = max(n, 1)
    print(f"{n} pairs; seconds per pair and largest difference from full:")
    for name in SETTINGS:
        print(f"  {name:>9}: {seconds[name] / k:.2f} s, {worst[name][0]:.2e} deg, "
              f"{worst[name][1]:.2e} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
