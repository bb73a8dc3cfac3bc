"""rio3d's FPFH path against a reference pipeline made only of Open3D's own calls.

    python benchmarks/bench_pipeline.py ROOT [--split all] [--limit 10] [--repeats 5]

Both use the same keypoints (rio3d's uniform keypoints), the same down-sampled clouds and
normals (FPFH on the cloud of ``RelocalizerConfig.fpfh_voxel``, ICP on the scan's cloud), the
same FPFH radius, matching on 3 nearest neighbours, a 6 cm RANSAC inlier
threshold and point-to-plane ICP at 5 cm. The reference calls Open3D's
``compute_fpfh_feature``, ``registration_ransac_based_on_feature_matching`` and
``registration_icp``. Prints seconds per pair by stage (rio3d's change masks included; the
reference has none) and the evaluator's recall for both.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict

import numpy as np
import open3d as o3d

from rio3d.benchmark.evaluate import evaluate
from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import Dataset
from rio3d.descriptors import FPFH
from rio3d.descriptors.base import descriptor_cloud
from rio3d.pose.pipeline import relocalize_pair
from rio3d.pose.relocalize import RelocalizerConfig
from rio3d.utils.timing import Timer
from rio3d.volumes.keypoints import uniform_keypoints
from rio3d.volumes.scene import SceneGeometry

reg = o3d.pipelines.registration

COLUMNS = ("geometry", "keypoints", "descriptors", "changes", "matching", "ransac", "refine")
"""The stages in the table; the total counts every stage the timer holds."""


def o3d_pair(ds, scene, rescan, cfg: RelocalizerConfig, geoms, seconds) -> list[Prediction]:
    t = time.perf_counter()
    for sid in (scene.reference, rescan.scan_id):
        if sid not in geoms:
            geoms[sid] = SceneGeometry.from_scan(ds.scan(sid), cfg.geometry)
        geoms[sid].cloud()
    G0, G1 = geoms[scene.reference], geoms[rescan.scan_id]
    seconds["geometry"] += time.perf_counter() - t
    fp = FPFH(voxel=cfg.fpfh_voxel)

    def features(G, pts):  # on the cloud rio3d's FPFH uses (cfg.fpfh_voxel)
        cpts, cn, tree = descriptor_cloud(G, fp.voxel)
        if "o3d-fpfh" not in G.cache:  # once per scan, as rio3d does
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cpts))
            pc.normals = o3d.utility.Vector3dVector(cn)
            G.cache["o3d-fpfh"] = np.asarray(reg.compute_fpfh_feature(
                pc, o3d.geometry.KDTreeSearchParamHybrid(radius=fp.radius,
                                                         max_nn=fp.max_nn)).data)
        f = G.cache["o3d-fpfh"]
        _, idx = tree.query(pts)
        feat = reg.Feature()
        feat.data = np.ascontiguousarray(f[:, idx])
        return feat

    kc = cfg.keypoints
    t = time.perf_counter()
    tk = uniform_keypoints(G1.vertices, kc.target_spacing, kc.max_target)
    seconds["keypoints"] += time.perf_counter() - t
    t = time.perf_counter()
    tf = features(G1, tk)
    seconds["descriptors"] += time.perf_counter() - t
    tpc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tk))
    cpts, cn = G1.cloud()
    dense = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cpts))
    dense.normals = o3d.utility.Vector3dVector(cn)
    t = time.perf_counter()
    labels = ds.scan(scene.reference).labels  # (timed as rio3d's pipeline times it)
    seconds["geometry"] += time.perf_counter() - t
    out = []
    for e in rescan.rigid:
        pts = labels.vertices[labels.object_id == e.instance_reference].astype(float)
        t = time.perf_counter()
        sk = uniform_keypoints(pts, kc.source_spacing, kc.max_source)
        seconds["keypoints"] += time.perf_counter() - t
        t = time.perf_counter()
        sf = features(G0, sk)
        seconds["descriptors"] += time.perf_counter() - t
        t = time.perf_counter()
        spc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sk))
        res = reg.registration_ransac_based_on_feature_matching(
            spc, tpc, sf, tf, False, cfg.ransac.threshold,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnDistance(cfg.ransac.threshold)],
            reg.RANSACConvergenceCriteria(cfg.ransac.iterations, cfg.ransac.confidence))
        seconds["ransac"] += time.perf_counter() - t
        t = time.perf_counter()
        obj = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(
            uniform_keypoints(pts, cfg.geometry.cloud_voxel)))
        icp = reg.registration_icp(obj, dense, cfg.icp_distance, res.transformation,
                                   reg.TransformationEstimationPointToPlane())
        seconds["refine"] += time.perf_counter() - t
        out.append(Prediction(scene.reference, rescan.scan_id, e.instance_reference,
                              np.asarray(icp.transformation), float(len(res.correspondence_set))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset root")
    ap.add_argument("--split", default="all", help="split (default all)")
    ap.add_argument("--limit", type=int, default=None, help="at most this many pairs")
    ap.add_argument("--repeats", type=int, default=5,
                    help="runs of Open3D's registration on the same features (its RANSAC is "
                         "multi-threaded and differs between runs; rio3d's does not)")
    args = ap.parse_args(argv)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    ds = Dataset(args.root)
    ds_ref = Dataset(args.root)  # its own scans: each pipeline reads (and is timed reading) them
    pairs = ds.pairs(args.split)[: args.limit]
    cfg = RelocalizerConfig()
    ours, ref = [], []
    t_ours, t_ref = Timer(), defaultdict(float)
    g_ours, g_ref = {}, {}
    for scene, rescan in pairs:
        ours += relocalize_pair(ds, scene.reference, rescan.scan_id,
                                FPFH(voxel=cfg.fpfh_voxel), cfg,
                                geometries=g_ours, timer=t_ours).predictions()
        ref += o3d_pair(ds_ref, scene, rescan, cfg, g_ref, t_ref)
    rescans = [r.scan_id for _, r in pairs]
    rows = []
    for name, preds, sec in (("rio3d FPFH path", ours, t_ours.seconds),
                             ("Open3D reference", ref, t_ref)):
        s = evaluate(ds, preds, rescans=rescans).summary
        per = {k: sec.get(k, 0.0) / len(pairs) for k in COLUMNS}
        per["total"] = sum(sec.values()) / len(pairs)  # every stage, shown or not
        rows.append((name, s, per))
    recalls = [(rows[1][1]["at_10cm_10deg"]["recall"], rows[1][1]["at_20cm_20deg"]["recall"])]
    for _ in range(args.repeats - 1):
        again = []
        for scene, rescan in pairs:
            again += o3d_pair(ds_ref, scene, rescan, cfg, g_ref, defaultdict(float))
        s = evaluate(ds, again, rescans=rescans).summary
        recalls.append((s["at_10cm_10deg"]["recall"], s["at_20cm_20deg"]["recall"]))
    print(f"{len(pairs)} pairs, {rows[0][1]['instances']} instances\n")
    print("| pipeline | recall 10 cm 10 deg | recall 20 cm 20 deg | geometry | keypoints | "
          "descriptors | change masks | matching | RANSAC | ICP | total s/pair |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, s, per in rows:
        print(f"| {name} | {s['at_10cm_10deg']['recall']:.1f} | "
              f"{s['at_20cm_20deg']['recall']:.1f} | " +
              " | ".join(f"{per[k]:.2f}" for k in COLUMNS) + f" | {per['total']:.2f} |")
    if len(recalls) > 1:
        r = np.array(recalls)
        print(f"\nOpen3D's recall over {len(r)} runs of its registration on the same features: "
              f"10 cm 10 deg mean {r[:, 0].mean():.1f} (min {r[:, 0].min():.1f}, max "
              f"{r[:, 0].max():.1f}); 20 cm 20 deg mean {r[:, 1].mean():.1f} (min "
              f"{r[:, 1].min():.1f}, max {r[:, 1].max():.1f}). rio3d gives the same poses on "
              "every run.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
