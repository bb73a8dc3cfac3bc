"""How well the ground truth, and its half turn, fit the rescan, for a run's lost objects.

    python benchmarks/truth_fit.py RUN --root data/dev10-v5 [--method rio] [--all]

For every object the run lost at 20 cm 20 degrees with a right pose among those the
verifier scored (``scored_right_20`` in ``instances.json``; ``--all``: every lost object),
this refines by point-to-plane ICP (30 iterations, 5 cm, about the centroid, as the
re-localizer's refinement, with the defaults of ``RelocalizerConfig``) two poses against
the rescan's down-sampled cloud: the ground truth, and the ground truth turned by a half
turn about the vertical through the object's centre. For each it prints the share of the
object's points (its labelled reference vertices on the verifier's grid, 2.5 cm) within the
verifier's distance (3 cm) of a rescan point before and after ICP, and how far ICP moved
the centre and turned the pose. Where the half turn, refined, fits better than
the truth does, no score of the fit can prefer the truth: the reference's seen side fits the
rescan's seen side better turned round (docs/benchmarks.md, "Why the lost half turns fit
better than the truth").

It reads the ground truth, so it is a diagnosis for development data; no method may use
what it does.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rio3d.dataset.conventions import instance_pose_in_rescan
from rio3d.dataset.root import Dataset
from rio3d.geometry.icp import icp_refine
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import rotation_angle_deg
from rio3d.geometry.transforms import apply_transform, turn_about
from rio3d.pose.config import RelocalizerConfig
from rio3d.volumes.keypoints import uniform_keypoints
from rio3d.volumes.scene import SceneGeometry

CFG = RelocalizerConfig()  # the pose stage's defaults: its grid, distances and ICP


def fit(points: np.ndarray, T0: np.ndarray, tree: NearestTree, cloud: np.ndarray,
        normals: np.ndarray) -> tuple[float, float, float, float]:
    """``(share before, share after ICP, centre moved m, turned degrees)`` from ``T0``."""
    def share(T: np.ndarray) -> float:
        d, _ = tree.query(apply_transform(T, points), distance_upper_bound=CFG.verify.distance)
        return float(np.mean(np.isfinite(d)))

    T, _ = icp_refine(points, cloud, normals, T0, CFG.icp_distance, tree=tree,
                      pivot=CFG.icp_pivot)
    c = points.mean(axis=0, keepdims=True)
    moved = float(np.linalg.norm(apply_transform(T, c) - apply_transform(T0, c)))
    turned = float(rotation_angle_deg(T[:3, :3] @ T0[:3, :3].T))
    return share(T0), share(T), moved, turned


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a benchmark output folder")
    ap.add_argument("--root", type=Path, required=True, help="the dataset the run scored")
    ap.add_argument("--method", default="rio", help="the method of the run (default rio)")
    ap.add_argument("--all", action="store_true",
                    help="every lost object, not only those with a right pose scored")
    args = ap.parse_args()
    path = args.run / args.method / "instances.json"
    if not path.is_file():
        raise SystemExit(f"{path}: missing (run rio3d benchmark with --methods "
                         f"{args.method} first)")
    ds = Dataset(args.root)
    records = json.loads(path.read_text())
    rows = []
    last = None  # (rescan, cloud, normals, tree) of the last rescan (records come by pair)
    for r in records:
        if r["correct_20"] or not (args.all or r.get("scored_right_20")):
            continue
        if last is None or last[0] != r["rescan"]:
            pts, nrm = SceneGeometry.from_scan(ds.scan(r["rescan"])).cloud()
            last = (r["rescan"], pts, nrm, NearestTree(pts))
        _, pts, nrm, tree = last
        obj = uniform_keypoints(ds.scan(r["reference"]).instance_points(r["instance"]),
                                CFG.geometry.cloud_voxel)
        T = instance_pose_in_rescan(ds.rescan(r["rescan"]), r["instance"])
        if T is None or len(obj) == 0:
            continue
        centre = apply_transform(T, obj.mean(axis=0, keepdims=True))[0]
        truth = fit(obj, T, tree, pts, nrm)
        half = fit(obj, turn_about(centre, np.pi) @ T, tree, pts, nrm)
        rows.append((r, truth, half))
    print(f"{len(rows)} lost objects of {args.method} in {args.run}")
    print("| rescan | instance | label | truth: share, after ICP, moved m, turned deg | "
          "half turn: share, after ICP, moved m, turned deg | half turn fits better |")
    print("|---|---|---|---|---|---|")
    for r, t, h in rows:
        print(f"| {r['rescan'][:8]} | {r['instance']} | {r['label']} | {t[0]:.2f}, {t[1]:.2f}, "
              f"{t[2]:.3f}, {t[3]:.1f} | {h[0]:.2f}, {h[1]:.2f}, {h[2]:.3f}, {h[3]:.1f} | "
              f"{'yes' if h[1] > t[1] else 'no'} |")
    if rows:
        t_after = np.array([t[1] for _, t, _ in rows])
        h_after = np.array([h[1] for _, _, h in rows])
        print(f"\nafter ICP, median share: truth {np.median(t_after):.2f}, half turn "
              f"{np.median(h_after):.2f}; the half turn fits better for "
              f"{int(np.sum(h_after > t_after))} of {len(rows)}")


if __name__ == "__main__":
    main()
