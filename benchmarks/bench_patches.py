"""Patch extraction speed: 32^3 TSDF patches per second on a room-sized volume.

    python benchmarks/bench_patches.py [--n 20000] [--threads 2]

Cases: keypoints on the voxel lattice (what the keypoint detectors produce), arbitrary
sub-voxel positions (exact trilinear, separable), 3DMatch's 30^3 patches at 1 cm from the
1.875 cm grid (resampled), and rotated patches (augmentation, grid_sample).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from rio3d.volumes.patches import PatchSampler, locality_order
from rio3d.volumes.tsdf import TSDFVolume


def rate(fn, centres, batch, repeats=3):
    """Median patches per second over ``repeats`` passes (this VM's speed varies)."""
    fn(centres[:batch])  # warm up (builds the averaged volumes)
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        for s in range(0, len(centres), batch):
            fn(centres[s:s + batch])
        rates.append(len(centres) / (time.perf_counter() - t))
    return float(np.median(rates))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="patches per case")
    ap.add_argument("--threads", type=int, default=2, help="torch threads")
    ap.add_argument("--batch", type=int, default=1024, help="patches per call")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    # a 6 x 6 x 3 m room at 1.875 cm
    shape = (320, 320, 160)
    vol = TSDFVolume(rng.uniform(-1, 1, shape).astype(np.float32), np.zeros(3), 0.01875, 0.056)
    span = np.array(shape) * vol.voxel_size
    lattice = rng.integers(20, np.array(shape) - 20, (args.n, 3)) * vol.voxel_size
    arbitrary = rng.uniform(0.1, 0.9, (args.n, 3)) * span
    p06 = PatchSampler(vol, 0.6, 32)
    p03 = PatchSampler(vol, 0.3, 30)
    rot = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(2000)])
    rot *= np.sign(np.linalg.det(rot))[:, None, None]
    ordered = arbitrary[locality_order(np.floor(arbitrary / vol.voxel_size))]
    rows = [
        ("0.6 m, 32^3, keypoints on the lattice", rate(p06, lattice, args.batch)),
        ("0.6 m, 32^3, arbitrary positions, random order", rate(p06, arbitrary, args.batch)),
        ("0.6 m, 32^3, arbitrary positions, in locality order, calls of 64 (as the learned "
         "descriptors ask)", rate(p06, ordered, 64)),
        ("0.3 m, 30^3 at 1 cm (3DMatch), resampled", rate(p03, arbitrary, args.batch)),
        ("0.6 m, 32^3, rotated (grid_sample)",
         rate(lambda c: p06(c, rot[:len(c)]), arbitrary[:2000], 500)),
    ]
    print(f"| case | patches per second ({args.threads} threads) |\n|---|---|")
    for name, r in rows:
        print(f"| {name} | {r:,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
