"""Descriptor throughput (keypoints per second, volumes and patches included) and peak memory.

    python benchmarks/bench_descriptors.py ROOT [--methods fpfh,shot,rio,3dmatch] [--n 20000]
        [--evaluation dense,patch] [--precision fp32,bf16]

Uses the first rescan of ROOT, uniform keypoints on its surface (5 cm apart, the rescan
keypoints of the pipeline, at most ``--n``), and for the learned methods the shipped weights,
evaluated each way in ``--evaluation`` (3dmatch is always per patch) and in each number format
of ``--precision``. Each row runs in a fresh process, so that its volumes are built anew (a
cold start) and its peak memory is its own. ``volumes`` is the time to build the TSDF volumes
(part of ``seconds``).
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
root, method, n, batch, evaluation, precision = sys.argv[1:7]
n, batch = int(n), int(batch)
torch.set_num_threads(2)
ds = Dataset(root)
scan = ds.scan(ds.pairs()[0][1].scan_id)
G = SceneGeometry.from_scan(scan)
kp = uniform_keypoints(G.vertices, 0.05, max_points=n)
learned = method not in ("fpfh", "shot")
kw = {"batch_size": batch, "learned_evaluation": evaluation} if learned else {}
if learned and precision != "fp32":  # fp32 passes none: older checkouts run it too
    kw["precision"] = precision
d = make_descriptor(method, **kw)
d.compute(SceneGeometry(G.vertices[:2000], None), G.vertices[:8])  # warm the libraries
t = time.perf_counter()
vol = 0.0
if learned:
    if hasattr(G, "prepare_volumes"):  # both at once, as the learned descriptors build them
        G.prepare_volumes((0.01875, 0.0375))
    for v in (0.01875, 0.0375):
        G.volume(v)
    vol = time.perf_counter() - t
f = d.compute(G, kp)
dt = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"method": method, "keypoints": len(kp), "seconds": dt, "volumes": vol,
                  "per_second": len(kp) / dt, "peak_rss_mib": rss, "batch": batch,
                  "evaluation": evaluation if learned else "-",
                  "precision": precision if learned else "-"}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset root")
    ap.add_argument("--methods", default="fpfh,shot,rio,3dmatch", help="methods")
    ap.add_argument("--n", type=int, default=20000, help="most keypoints")
    ap.add_argument("--batch", type=int, default=64, help="batch size of learned methods")
    ap.add_argument("--evaluation", default="dense,patch",
                    help="evaluations of the learned methods (dense, patch)")
    ap.add_argument("--precision", default="fp32",
                    help="number formats of the learned methods (fp32, bf16)")
    args = ap.parse_args(argv)
    print("| method | evaluation | precision | keypoints | seconds | of which volumes | "
          "keypoints per second | peak memory MiB |")
    print("|---|---|---|---|---|---|---|---|")
    for m in args.methods.split(","):
        evaluations = (["-"] if m in ("fpfh", "shot") else
                       ["patch"] if m == "3dmatch" else args.evaluation.split(","))
        precisions = ["fp32"] if m in ("fpfh", "shot") else args.precision.split(",")
        for ev in evaluations:
            for pr in precisions:
                out = subprocess.run([sys.executable, "-c", CHILD, args.root, m, str(args.n),
                                      str(args.batch), ev, pr], capture_output=True, text=True)
                if out.returncode != 0:
                    print(f"| {m} | {ev} | {pr} | failed: "
                          f"{out.stderr.strip().splitlines()[-1]} | | | | |")
                    continue
                r = json.loads(out.stdout.strip().splitlines()[-1])
                print(f"| {m} | {r['evaluation']} | {r['precision']} | {r['keypoints']} | "
                      f"{r['seconds']:.2f} | {r['volumes']:.2f} | {r['per_second']:,.0f} | "
                      f"{r['peak_rss_mib']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
