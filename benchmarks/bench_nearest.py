"""Seconds of the nearest-neighbour queries the pipeline makes: scipy's ``cKDTree`` against
pykdtree (``rio3d.geometry.nearest.NearestTree``), on the scans of a dataset.

    python benchmarks/bench_nearest.py ROOT [--scans 2] [--repeats 2]

For each of the first ``--scans`` scans: the 1.875 cm volume's question (the nearest mesh
sample within 1.5 truncations of every voxel of the band, as ``tsdf_from_points`` asks it)
and ICP's (the nearest point of the scan's down-sampled cloud within 5 cm of 400 moved
object points, asked 2,000 times). Each tree is built and queried on the threads of
``OMP_NUM_THREADS`` (scipy's split over the pipeline's pool, as ``tree_query`` does; pykdtree
on its OpenMP threads), the best of ``--repeats``. Also counts the queries whose nearest
point differs (ties: the distances are compared too).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _best(fn, repeats: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset root")
    ap.add_argument("--scans", type=int, default=2, help="scans to time")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each, the best kept")
    args = ap.parse_args(argv)
    from scipy.spatial import cKDTree

    from rio3d.dataset.root import Dataset
    from rio3d.geometry.nearest import NearestTree
    from rio3d.utils.threads import thread_count, tree_query
    from rio3d.volumes import tsdf as T
    from rio3d.volumes.scene import SceneGeometry

    ds = Dataset(args.root)
    print(f"threads: {thread_count()}")
    print("| scan | query | points | queries | cKDTree build (s) | query (s) | "
          "pykdtree build (s) | query (s) | other nearest | distances equal |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for sid in ds.scan_ids[:args.scans]:
        G = SceneGeometry.from_scan(ds.scan(sid))
        vs = 0.01875
        trunc = 3 * vs
        pts, _ = T.sample_mesh_surface(G.vertices, G.faces, vs / 2)
        origin, shape = T.grid_for_bounds(*G.bounds, vs, trunc + vs)
        base = np.rint((pts - origin) / vs).astype(np.int64)
        centres = origin + np.concatenate(list(T.band_voxels(base, shape, 3.5))) * vs
        cloud = G.cloud()[0]
        moved = [cloud[rng.choice(len(cloud), 400)] + rng.normal(scale=0.02, size=(400, 3))
                 for _ in range(2000)]
        cases = [("volume band", pts, [centres], 1.5 * trunc),
                 ("ICP", cloud, moved, 0.05)]
        for name, data, queries, bound in cases:
            tb0, t0 = _best(lambda data=data: cKDTree(data), args.repeats)
            tb1, t1 = _best(lambda data=data: NearestTree(data), args.repeats)
            tq0, r0 = _best(lambda t0=t0, queries=queries, bound=bound: [
                tree_query(t0, q, distance_upper_bound=bound) for q in queries], args.repeats)
            tq1, r1 = _best(lambda t1=t1, queries=queries, bound=bound: [
                t1.query(q, distance_upper_bound=bound) for q in queries], args.repeats)
            d0 = np.concatenate([r[0] for r in r0])
            d1 = np.concatenate([r[0] for r in r1])
            j0 = np.concatenate([r[1] for r in r0])
            j1 = np.concatenate([r[1] for r in r1])
            n = sum(len(q) for q in queries)
            print(f"| {sid[:8]} | {name} | {len(data):,} | {n:,} | {tb0:.3f} | {tq0:.2f} | "
                  f"{tb1:.3f} | {tq1:.2f} | {int((j0 != j1).sum())} | "
                  f"{'yes' if np.array_equal(d0, d1) else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
