"""Seconds to build a reference scan's TSDF volumes: over the whole scan, and only around
the objects that its rescans changed (what the benchmark builds).

    python benchmarks/bench_volumes.py ROOT [--pairs 4]

For the references of the first ``--pairs`` pairs of ROOT: both grids (1.875 and 3.75 cm)
over the whole scan, then restricted to the rigid entries' points with
``SceneGeometry.restrict_volumes`` (widened by its margin), each from a fresh
``SceneGeometry``; the restricted volume's share of the whole one's voxels. Also checks that
the restricted volume equals the whole one away from its faces.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset root")
    ap.add_argument("--pairs", type=int, default=4, help="pairs whose references are timed")
    args = ap.parse_args(argv)
    import torch

    from rio3d.dataset.root import Dataset
    from rio3d.pose.pipeline import default_instances
    from rio3d.volumes.scene import SceneGeometry

    torch.set_num_threads(2)
    ds = Dataset(args.root)
    print("| reference | objects | whole (s) | restricted (s) | voxels kept | equal inside |")
    print("|---|---|---|---|---|---|")
    tw = tr = 0.0
    for scene, rescan in ds.pairs()[:args.pairs]:
        ref = ds.scan(scene.reference)
        insts = default_instances(ds, rescan.scan_id)
        pts = np.concatenate([ref.instance_points(i) for i in insts])
        t = time.perf_counter()
        whole = SceneGeometry.from_scan(ref)
        W = [whole.volume(v) for v in (0.01875, 0.0375)]
        dw = time.perf_counter() - t
        t = time.perf_counter()
        part = SceneGeometry.from_scan(ref)
        part.restrict_volumes(pts)
        P = [part.volume(v) for v in (0.01875, 0.0375)]
        dr = time.perf_counter() - t
        equal = True
        for a, b in zip(W, P, strict=True):
            o = np.rint((b.origin - a.origin) / a.voxel_size).astype(int)
            sub = a.tsdf[o[0]:o[0] + b.shape[0], o[1]:o[1] + b.shape[1], o[2]:o[2] + b.shape[2]]
            core = (slice(6, -6),) * 3
            equal &= bool(np.array_equal(sub[core], b.tsdf[core]))
        kept = sum(b.tsdf.size for b in P) / sum(a.tsdf.size for a in W)
        tw, tr = tw + dw, tr + dr
        print(f"| {scene.reference[:8]} | {len(insts)} | {dw:.2f} | {dr:.2f} | {kept:.0%} | "
              f"{'yes' if equal else 'NO'} |")
    print(f"| total | | {tw:.2f} | {tr:.2f} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
