"""The verifier's feature agreement: seconds per object, by the size of the features.

    python benchmarks/bench_verify.py [--keypoints 400] [--poses 12] [--targets 8000]

For each feature size (FPFH's 33 values, SHOT's 352, rio's 512): one object's
``--keypoints`` keypoints scored at ``--poses`` poses against ``--targets`` rescan keypoints
(random features and positions), the best of ``--repeats`` calls of
:func:`rio3d.pose.verify.feature_agreement`, its quantiles included (what the re-localizer
pays once per object with ``--verify-features``).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from rio3d.pose.verify import feature_agreement


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keypoints", type=int, default=400, help="object keypoints (default 400)")
    ap.add_argument("--poses", type=int, default=12, help="poses scored (default 12)")
    ap.add_argument("--targets", type=int, default=8000,
                    help="rescan keypoints (default 8000)")
    ap.add_argument("--repeats", type=int, default=5, help="calls, the best kept (default 5)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print("| feature values | seconds per object |\n|---|---|")
    for dim in (33, 352, 512):
        kp = rng.uniform(0, 1, (args.keypoints, 3))
        feats = rng.normal(size=(args.keypoints, dim)).astype(np.float32)
        tk = rng.uniform(0, 3, (args.targets, 3))
        tf = rng.normal(size=(args.targets, dim)).astype(np.float32)
        poses = np.tile(np.eye(4), (args.poses, 1, 1))
        best = np.inf
        for _ in range(args.repeats):
            t = time.perf_counter()
            feature_agreement(poses, kp, feats, tk, tf)
            best = min(best, time.perf_counter() - t)
        print(f"| {dim} | {best:.4f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
