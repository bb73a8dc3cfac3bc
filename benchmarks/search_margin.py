"""How much better the correspondence-free search's pose must score to replace a descriptor's.

For every instance of a dataset, the descriptor's pose (the default pose stage on the cached
matches of ``benchmarks/pose_stage.py``) and the search's pose (``rio3d/pose/search.py``
alone) are computed once, each refined, and scored by the verifier. Then each margin is
tried: the search's pose wins where its score exceeds the descriptor's by more than the
margin (what ``fpfh+search`` does with ``SearchConfig.margin``). Use it on development data.

    python benchmarks/search_margin.py --root data/dev12-new --method fpfh \
        --json runs/search-margin-dev12.json

Prints recall at 20 cm for the descriptor alone, the search alone, an oracle that picks
whichever is right, and each margin with the instances it wins and loses.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pose_stage import _geometry, cached_matches
from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.metrics import THRESHOLDS
from rio3d.dataset.root import Dataset
from rio3d.descriptors import make_descriptor
from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
from rio3d.pose.search import SearchConfig
from rio3d.pose.verify import hypothesis_scores
from rio3d.volumes.keypoints import uniform_keypoints

MARGINS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5)


def instance_rows(ds: Dataset, method: str, cache: Path) -> list[dict]:
    """Per instance: whether the descriptor's and the search's poses are right at 20 cm,
    and the verifier's score of each (refined)."""
    from tqdm import tqdm

    pairs = [(sc.reference, r.scan_id) for sc in ds.scenes_in("all") for r in sc.scans]
    cfg = RelocalizerConfig()
    cfg.verify.ranker = "off"  # the cached matches hold no features, which the ranker reads
    geoms: dict = {}
    descriptor = Relocalizer(make_descriptor("fpfh"), cfg)  # its descriptor is not used
    search = Relocalizer([], cfg, search=SearchConfig())
    truth = {(r.rescan, r.instance): r
             for r in evaluate(ds, [], rescans=[r for _, r in pairs]).results}
    rows = []
    for ref, rid in tqdm(pairs, desc=method, unit="pair"):
        rec = cached_matches(ds, method, ref, rid, cache, geoms)
        G_ref, G_res = _geometry(ds, ref, geoms, cfg), _geometry(ds, rid, geoms, cfg)
        pts, nrm = G_res.cloud()
        for it in rec["items"]:
            r = truth.get((rid, it["instance"]))
            if r is None:
                continue
            a = descriptor.estimate_pose(G_ref, it["points"], [(it["src"], it["tgt"])], G_res,
                                         it["instance"], it["keypoints"]).transform
            b = search.estimate_pose(G_ref, it["points"], [], G_res, it["instance"]).transform
            obj = uniform_keypoints(it["points"], cfg.geometry.cloud_voxel)
            s = hypothesis_scores(np.stack([a, b]), obj, G_ref.normals_at(obj), pts, nrm,
                                  cfg.verify.distance, cfg.verify, G_res.cloud_tree())
            rows.append({"rescan": rid, "instance": int(it["instance"]), "label": r.label,
                         "descriptor_ok": bool(r.error_of(a).correct(THRESHOLDS[1])),
                         "search_ok": bool(r.error_of(b).correct(THRESHOLDS[1])),
                         "descriptor_score": float(s[0]), "search_score": float(s[1])})
    return rows


def margin_table(rows: list[dict]) -> list[str]:
    d = np.array([r["descriptor_ok"] for r in rows])
    s = np.array([r["search_ok"] for r in rows])
    ds_, ss = (np.array([r[k] for r in rows]) for k in ("descriptor_score", "search_score"))
    n = max(len(rows), 1)
    out = [f"{len(rows)} instances: descriptor {100 * d.mean():.1f}, search "
           f"{100 * s.mean():.1f}, oracle {100 * (d | s).mean():.1f} (recall at 20 cm)"]
    for m in MARGINS:
        pick = np.where(ss > ds_ + m, s, d)
        out.append(f"margin {m:4.2f}: {100 * pick.sum() / n:5.1f} (+{int((pick & ~d).sum())} "
                   f"-{int((~pick & d).sum())})")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, required=True, help="dataset root (development)")
    ap.add_argument("--method", default="fpfh", help="the descriptor (default fpfh)")
    ap.add_argument("--cache", type=Path, default=Path("runs/pose-cache"),
                    help="the matches cache of pose_stage.py (default runs/pose-cache)")
    ap.add_argument("--json", type=Path, help="also write the per-instance rows here")
    args = ap.parse_args(argv)
    rows = instance_rows(Dataset(args.root), args.method, args.cache)
    print("\n".join(margin_table(rows)))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
