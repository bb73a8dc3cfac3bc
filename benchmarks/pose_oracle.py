"""Where the pose stage loses an object: hypotheses, verifier, or neither.

For every scored instance, on the cached matches of ``pose_stage.py`` (the same matches a
benchmark run sees), this runs the default pose stage and also looks where only a
diagnosis may look, at the ground truth:

- ``chosen``: the default choice is right (20 cm 20 degrees);
- ``verifier``: some RANSAC candidate is right after ICP, but the verifier chose another;
- ``hypotheses``: no candidate is right, while the verifier scores the ground-truth pose
  above the chosen one (the right pose was never proposed; a better search would win);
- ``score``: no candidate is right, and the verifier scores the chosen (wrong) pose at least
  as high as the ground truth (the score itself prefers the wrong place);
- ``no_matches``: RANSAC found no hypothesis.

    python benchmarks/pose_oracle.py --root data/dev10-v5 --method fpfh

Use it on development data; it reads the ground truth, so no method may use what it does.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from pose_stage import _geometry, cached_matches, variant_config
from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.metrics import THRESHOLDS
from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import Dataset
from rio3d.geometry.icp import icp_refine
from rio3d.geometry.transforms import apply_transform
from rio3d.pose.ransac import RansacConfig, ransac_rigid
from rio3d.pose.relocalize import RelocalizerConfig
from rio3d.pose.verify import hypothesis_scores
from rio3d.volumes.keypoints import uniform_keypoints


def diagnose(ds: Dataset, records: list[dict], cfg: RelocalizerConfig, geoms: dict
             ) -> list[dict]:
    """One row per scored instance: its category and the verifier's scores."""
    rows = []
    preds = []
    for rec in records:
        for it in rec["items"]:
            preds.append(Prediction(rec["reference"], rec["rescan"], it["instance"],
                                    np.eye(4), 0.0))
    ev = evaluate(ds, preds, rescans=[r["rescan"] for r in records])
    by_key = {(r.rescan, r.instance): r for r in ev.results}
    thr20 = THRESHOLDS[1]
    trees: dict = {}
    vc = cfg.verify
    dist = vc.distance or cfg.ransac.threshold
    for rec in records:
        G_ref = _geometry(ds, rec["reference"], geoms, cfg)
        G_res = _geometry(ds, rec["rescan"], geoms, cfg)
        pts, nrm = G_res.cloud()
        tree = G_res.cloud_tree()
        changes = rec.get("changes")
        for it in rec["items"]:
            res = by_key.get((rec["rescan"], it["instance"]))
            if res is None:
                continue
            allowed = None if changes is None else changes.allowed_cloud(int(it["instance"]))
            obj = uniform_keypoints(it["points"], cfg.geometry.cloud_voxel)
            obj_n = G_ref.normals_at(obj)
            rc = RansacConfig(**{**cfg.ransac.__dict__,
                                 "seed": cfg.ransac.seed * 100003 + int(it["instance"]),
                                 "candidates": cfg.candidates})
            r = ransac_rigid(it["src"], it["tgt"], rc)
            gt = res.ground_truth[0].transform
            gt_score = float(hypothesis_scores(gt[None], obj, obj_n, pts, nrm, dist, vc,
                                               tree, allowed)[0])
            row = {"rescan": rec["rescan"], "instance": int(it["instance"]),
                   "label": res.label, "gt_score": gt_score, "matches": len(it["src"])}
            if not r.success:
                row["category"] = "no_matches"
                rows.append(row)
                continue
            Ts = np.stack([T for T, _ in r.candidates])
            scores = hypothesis_scores(Ts, obj, obj_n, pts, nrm, dist, vc, tree, allowed)
            refined = [icp_refine(obj, pts, nrm, T, cfg.icp_distance, tree=tree)[0]
                       for T in Ts]
            ok = [res.error_of(T).correct(thr20) for T in refined]
            b = int(np.argmax(scores))
            errs = [res.error_of(T) for T in refined]
            row["chosen_error"] = [round(errs[b].rotation_deg, 1), round(errs[b].translation_m, 3)]
            bi = int(np.argmin([e.score for e in errs]))
            row["best_error"] = [round(errs[bi].rotation_deg, 1), round(errs[bi].translation_m, 3)]
            # where the chosen pose puts the object: the rescan instance most of its points
            # land on (another copy of the same design, or something else)
            lab = ds.scan(rec["rescan"]).labels
            ltree = trees.setdefault(rec["rescan"], cKDTree(lab.vertices))
            dd, jj = ltree.query(apply_transform(refined[b], obj), distance_upper_bound=0.03)
            hit = lab.object_id[jj[np.isfinite(dd)]]
            hit = hit[hit > 0]
            on = int(np.bincount(hit).argmax()) if len(hit) else 0
            row["lands_on"] = on
            row["lands_on_label"] = ds.instance_label(rec["rescan"], on) if on else None
            row["gt_instance"] = int(res.ground_truth[0].via)
            row.update(chosen_score=float(scores[b]), candidates=len(Ts),
                       right=[int(i) for i in np.flatnonzero(ok)],
                       right_scores=[float(scores[i]) for i in np.flatnonzero(ok)])
            if ok[b]:
                row["category"] = "chosen"
            elif any(ok):
                row["category"] = "verifier"
            elif gt_score > scores[b]:
                row["category"] = "hypotheses"
            else:
                row["category"] = "score"
            rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, required=True, help="dataset root")
    ap.add_argument("--split", default="all", help="split to run (default all)")
    ap.add_argument("--method", default="fpfh", help="descriptor (default fpfh)")
    ap.add_argument("--variant", default="dof4-free-d3",
                    help="pose_stage.py variant to diagnose (default: the default stage)")
    ap.add_argument("--cache", type=Path, default=Path("runs/pose-cache"),
                    help="where the matches are cached (default runs/pose-cache)")
    ap.add_argument("--json", type=Path, help="also write the rows to this file")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    from pose_stage import VARIANTS, _masked

    ds = Dataset(args.root)
    cfg = variant_config(VARIANTS[args.variant][1])
    pairs = [(sc.reference, r.scan_id) for sc in ds.scenes_in(args.split) for r in sc.scans]
    geoms: dict = {}
    masked = _masked(VARIANTS[args.variant][1])
    records = [cached_matches(ds, args.method, ref, rid, args.cache, geoms, masked)
               for ref, rid in tqdm(pairs, desc=f"{args.method} matches", unit="pair")]
    rows = diagnose(ds, records, cfg, geoms)
    counts = Counter(r["category"] for r in rows)
    print(f"{args.method} on {args.root} ({len(rows)} instances, {args.variant}):")
    for k in ("chosen", "verifier", "hypotheses", "score", "no_matches"):
        print(f"  {k:>11}: {counts.get(k, 0)}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
