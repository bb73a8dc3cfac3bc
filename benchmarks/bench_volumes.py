"""Seconds to build a reference scan's TSDF volumes: over the whole scan, over the box of
the objects that its rescans changed, and only near those objects (what the benchmark
builds).

    python benchmarks/bench_volumes.py ROOT [--pairs 4]

For the references of the first ``--pairs`` pairs of ROOT: both grids (1.875 and 3.75 cm)
over the whole scan, then restricted to the rigid entries' points with
``SceneGeometry.restrict_volumes``, over their box alone (``near=False``, widened by its
margin) and near them (the default: only the voxels within each grid's patch reach), each
from a fresh ``SceneGeometry`` (both grids at once, ``prepare_volumes``, as the learned
descriptors build them) (the first of them, the whole scan's, also reads the mesh);
the voxels computed (observed) as a share of the whole volumes'. Also counts the voxels
where a restricted volume differs from the whole one (the box away from its faces, and near
the points at every voxel it computed): only where two mesh samples lie exactly as near a
voxel can the restricted volume's smaller tree of samples name the other one.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _offset(a, b) -> tuple[slice, ...]:
    """The slices of the whole volume ``a`` that a restricted volume ``b`` covers."""
    o = np.rint((b.origin - a.origin) / a.voxel_size).astype(int)
    return tuple(slice(o[k], o[k] + b.shape[k]) for k in range(3))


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
    print("| reference | objects | whole (s) | box (s) | near (s) | voxels computed, box | "
          "near | voxels that differ |")
    print("|---|---|---|---|---|---|---|---|")
    total = np.zeros(3)
    for scene, rescan in ds.pairs()[:args.pairs]:
        ref = ds.scan(scene.reference)
        insts = default_instances(ds, rescan.scan_id)
        pts = np.concatenate([ref.instance_points(i) for i in insts])
        vols, secs = [], []
        for how in ("whole", "box", "near"):
            t = time.perf_counter()
            g = SceneGeometry.from_scan(ref)
            if how != "whole":
                g.restrict_volumes(pts, near=how == "near")
            if hasattr(g, "prepare_volumes"):  # (as the learned descriptors build them)
                g.prepare_volumes((0.01875, 0.0375))
            vols.append([g.volume(v) for v in (0.01875, 0.0375)])
            secs.append(time.perf_counter() - t)
        differ = 0
        for a, b, c in zip(*vols, strict=True):
            core = (slice(6, -6),) * 3
            differ += int((a.tsdf[_offset(a, b)][core] != b.tsdf[core]).sum())
            seen = c.weight > 0
            differ += int((a.tsdf[_offset(a, c)][seen] != c.tsdf[seen]).sum())
        whole = sum(int((v.weight > 0).sum()) for v in vols[0])
        share = [sum(int((v.weight > 0).sum()) for v in vs) / whole for vs in vols[1:]]
        total += secs
        print(f"| {scene.reference[:8]} | {len(insts)} | {secs[0]:.2f} | {secs[1]:.2f} | "
              f"{secs[2]:.2f} | {share[0]:.0%} | {share[1]:.0%} | "
              f"{differ} |")
    print(f"| total | | {total[0]:.2f} | {total[1]:.2f} | {total[2]:.2f} | | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
