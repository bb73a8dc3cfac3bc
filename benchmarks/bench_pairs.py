"""Seconds per stage and keypoints described, pair by pair, for one method's default pipeline.

Runs the first ``--pairs`` (reference, rescan) pairs of a dataset through
:func:`rio3d.pose.pipeline.relocalize_pair` (no feature cache: everything is computed),
prints each pair's wall clock and the keypoints described, then the seconds per stage summed
over the pairs. ``--poses FILE.npz`` also writes every predicted transform, so that two
checkouts can be compared pose for pose (``--compare OTHER.npz``)::

    python benchmarks/bench_pairs.py data/dev10-v5 --method fpfh --pairs 4 --poses /tmp/a.npz
    python benchmarks/bench_pairs.py data/dev10-v5 --method fpfh --pairs 4 --compare /tmp/a.npz
"""

from __future__ import annotations

import argparse
import inspect
import sys
import time
from pathlib import Path

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.pose.methods import method_components
from rio3d.pose.pipeline import relocalize_pair
from rio3d.utils.timing import Timer


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", type=Path, help="dataset root")
    ap.add_argument("--method", default="fpfh", help="method (default fpfh)")
    ap.add_argument("--pairs", type=int, default=4, help="how many pairs (default 4)")
    ap.add_argument("--poses", type=Path, help="write the predicted transforms to this .npz")
    ap.add_argument("--compare", type=Path, help="compare the poses with this .npz")
    ap.add_argument("--learned-precision", default="fp32",
                    help="the learned networks' number format (fp32, the default, or bf16)")
    args = ap.parse_args(argv)
    ds = Dataset(args.root)
    pairs = [(sc.reference, r.scan_id) for sc in ds.scenes_in("all") for r in sc.scans]
    # fp32 passes no precision, and FPFH's cloud is passed only where the pipeline has one,
    # so that checkouts from before the options run it too (PYTHONPATH=OLD/src, for the
    # before-and-after comparisons of docs/benchmarks.md)
    more = {} if args.learned_precision == "fp32" else {"precision": args.learned_precision}
    if "fpfh_voxel" in inspect.signature(method_components).parameters:
        from rio3d.pose.config import RelocalizerConfig

        more["fpfh_voxel"] = RelocalizerConfig().fpfh_voxel  # the pipeline's default
    descriptors, search = method_components(args.method, **more)
    poses: dict[str, np.ndarray] = {}
    stages: dict[str, float] = {}
    described = 0
    wall = 0.0
    for ref, rid in pairs[:args.pairs]:
        timer = Timer()
        t = time.perf_counter()
        res = relocalize_pair(ds, ref, rid, descriptors, timer=timer, search=search)
        dt = time.perf_counter() - t
        wall += dt
        n = timer.counts.get("descriptors", 0)
        described += n
        print(f"{rid}: {dt:.2f} s, {n} keypoints described", flush=True)
        for k, v in timer.seconds.items():
            stages[k] = stages.get(k, 0.0) + v
        for p in res.poses:
            poses[f"{rid}:{p.instance}"] = p.transform
    k = max(min(args.pairs, len(pairs)), 1)
    print(f"{args.method}: {wall / k:.2f} s per pair, {described / k:.0f} keypoints described "
          "per pair; seconds per pair by stage:")
    for name, v in stages.items():
        print(f"  {name:>13}: {v / k:.2f}")
    if args.poses:
        np.savez(args.poses, **poses)
    if args.compare:
        other = np.load(args.compare)
        common = sorted(set(other.files) & set(poses))
        diff = [float(np.abs(other[c] - poses[c]).max()) for c in common]
        print(f"poses compared: {len(common)}, differing: {sum(d > 0 for d in diff)}, "
              f"largest difference {max(diff, default=0.0):.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
