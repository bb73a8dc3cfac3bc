"""Descriptor throughput (keypoints per second, patches included) and peak memory.

    python benchmarks/bench_descriptors.py ROOT [--methods fpfh,shot,rio,3dmatch] [--n 5000]

Uses the first rescan of ROOT, uniform keypoints on its surface, and for the learned methods
the shipped weights. Each method runs in a fresh process so that peak memory is its own.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import numpy as np, torch
from rio3d.dataset.root import Dataset
from rio3d.descriptors import make_descriptor
from rio3d.volumes.keypoints import uniform_keypoints
from rio3d.volumes.scene import SceneGeometry
root, method, n, batch = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
torch.set_num_threads(2)
ds = Dataset(root)
scan = ds.scan(ds.pairs()[0][1].scan_id)
G = SceneGeometry.from_scan(scan)
kp = uniform_keypoints(G.vertices, 0.03, max_points=n)
kw = {"batch_size": batch} if method not in ("fpfh", "shot") else {}
d = make_descriptor(method, **kw)
t = time.perf_counter()
if method not in ("fpfh", "shot"):
    for v in {0.01875, 0.0375}:
        G.volume(v)
    d.samplers(G)
prep = time.perf_counter() - t
d.compute(G, kp[:64])
t = time.perf_counter()
f = d.compute(G, kp)
dt = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"method": method, "keypoints": len(kp), "seconds": dt, "prepare": prep,
                  "per_second": len(kp) / dt, "peak_rss_mib": rss, "batch": batch}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset root")
    ap.add_argument("--methods", default="fpfh,shot,rio,3dmatch", help="methods")
    ap.add_argument("--n", type=int, default=5000, help="keypoints")
    ap.add_argument("--batch", type=int, default=64, help="batch size of learned methods")
    args = ap.parse_args(argv)
    print("| method | keypoints | seconds | keypoints per second | peak memory MiB |")
    print("|---|---|---|---|---|")
    for m in args.methods.split(","):
        out = subprocess.run([sys.executable, "-c", CHILD, args.root, m, str(args.n),
                              str(args.batch)], capture_output=True, text=True)
        if out.returncode != 0:
            print(f"| {m} | failed: {out.stderr.strip().splitlines()[-1]} | | | |")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"| {m} | {r['keypoints']} | {r['seconds']:.2f} | {r['per_second']:,.0f} | "
              f"{r['peak_rss_mib']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
