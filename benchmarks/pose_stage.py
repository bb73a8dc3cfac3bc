"""The pose stage on its own: each verification and hypothesis setting, on the same matches.

The descriptors and their matches are computed once per (method, pair) and cached; then every
named variant of the pose stage (RANSAC's hypothesis model, the hypothesis score, the number
of candidates, refinement before the choice) runs on exactly those matches, and is scored by
the evaluator. Every variant sees the same correspondences, so the differences are the pose
stage's alone. Use it on development data to choose defaults; report on other sets with
``rio3d benchmark``.

    python benchmarks/pose_stage.py --root data/dev12-new --methods fpfh shot \
        --cache runs/pose-cache --variants paper first-wave free free-top5 dof4-free-top5

``--matching default`` caches the matches of the default pipeline (the colour gate, a set
per turned view of the learned descriptors, and each set's hub-penalised one) instead of
the plain ones the earlier variants were chosen on.

Prints recall at both thresholds per (method, variant), the instances a variant wins and
loses against the first named one, and the pose stage's seconds per pair; ``--json`` writes
the same as a file.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.metrics import THRESHOLDS
from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import Dataset
from rio3d.pose.pipeline import default_instances
from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
from rio3d.utils.config import config_to_dict
from rio3d.utils.io import file_signature
from rio3d.utils.timing import Timer
from rio3d.volumes.scene import SceneGeometry


def _v(description: str, dof: int = 4, candidates: int = 10, score: str = "free-space",
       distance: float | None = 0.03, refine_top: int = 0, **more) -> tuple[str, dict]:
    """A variant with every pose-stage setting spelt out (so that it does not follow the
    defaults as they change)."""
    return description, {"ransac.dof": dof, "candidates": candidates, "verify.score": score,
                         "verify.distance": distance, "verify.refine_top": refine_top,
                         "verify.turns": 1, "changes.mode": "off", "icp_pivot": "origin",
                         **more}


def _stage(description: str, more: dict, **settings) -> tuple[str, dict]:
    """A variant of the default stage (the change masks, the 3 best hypotheses refined at 4
    quarter turns) with ``more`` dotted-key changes on top."""
    return _v(f"the default stage (masks, 3 best refined at 4 turns), {description}",
              **{"refine_top": 3, **settings},
              **{"changes.mode": "mask", "verify.turns": 4, **more})


# name -> (description, changes to the default RelocalizerConfig)
VARIANTS: dict[str, tuple[str, dict]] = {
    "paper": _v("RANSAC's own choice, no refinement (the paper)", dof=6, candidates=1,
                refine="none"),
    "first-wave": _v("6-DoF, 10 candidates by surface share within 6 cm, then ICP", dof=6,
                     score="surface", distance=None),
    "free": _v("6-DoF, 10 candidates by the free-space score (6 cm), then ICP", dof=6,
               distance=None),
    "free-top5": _v("6-DoF, the 5 best by the free-space score (6 cm) refined, then chosen",
                    dof=6, distance=None, refine_top=5),
    "dof4": _v("yaw-only hypotheses, 10 by surface share within 6 cm, then ICP",
               score="surface", distance=None),
    "dof4-top5": _v("yaw-only, the 5 best by surface share (6 cm) refined, then chosen",
                    score="surface", distance=None, refine_top=5),
    "dof4-top3-d3": _v("yaw-only, the 3 best by surface share within 3 cm refined",
                       score="surface", refine_top=3),
    "dof4-top10-d3": _v("yaw-only, all 10 refined, chosen by surface share within 3 cm",
                        score="surface", refine_top=10),
    "dof4-free": _v("yaw-only, 10 by the free-space score within 6 cm, then ICP",
                    distance=None),
    "dof4-free-d3": _v("yaw-only, 10 by the free-space score within 3 cm, then ICP (the "
                       "default before the change masks)"),
    "dof4-free-top3-d3": _v("yaw-only, the 3 best by the free-space score (3 cm) refined",
                            refine_top=3),
    "dof4-free-top10-d3": _v("yaw-only, all 10 refined, chosen by the free-space score (3 cm)",
                             refine_top=10),
    "dof4-free30-d3": _v("yaw-only, 30 candidates by the free-space score (3 cm)",
                         candidates=30),
    "dof4-free-d3-turn4": _v("the default stage, the chosen hypothesis also tried at each "
                             "quarter turn (4 refined, the best-scored wins)",
                             **{"verify.turns": 4}),
    "dof4-free-top3-d3-turn4": _v("yaw-only, the 3 best by the free-space score (3 cm), each "
                                  "at 4 quarter turns, refined and chosen", refine_top=3,
                                  **{"verify.turns": 4}),
    "dof4-free-top3-d3-turn2": _v("yaw-only, the 3 best by the free-space score (3 cm), each "
                                  "also half-turned, refined and chosen", refine_top=3,
                                  **{"verify.turns": 2}),
    "dof4-free-top10-d3-turn4": _v("yaw-only, all 10 hypotheses at 4 quarter turns each, "
                                   "refined, chosen by the free-space score (3 cm)",
                                   refine_top=10, **{"verify.turns": 4}),
    "dof4-free-top10-d3-turn2": _v("yaw-only, all 10 hypotheses and their half turns, "
                                   "refined, chosen by the free-space score (3 cm)",
                                   refine_top=10, **{"verify.turns": 2}),
    "dof4-free-top5-d3": _v("yaw-only, the 5 best by the free-space score (3 cm) refined",
                            refine_top=5),
    "mask": _v("the default stage with the change masks: each object matched only to "
               "rescan keypoints no other reference instance explains, and verified on "
               "such surface", **{"changes.mode": "mask"}),
    "mask-top10": _v("the change masks, and all 10 hypotheses refined before the choice",
                     refine_top=10, **{"changes.mode": "mask"}),
    "mask-turn4": _v("the change masks, and the chosen hypothesis at 4 quarter turns",
                     **{"changes.mode": "mask", "verify.turns": 4}),
    "mask-top10-turn4": _v("the change masks, all 10 hypotheses at 4 quarter turns each, "
                           "refined and chosen", refine_top=10,
                           **{"changes.mode": "mask", "verify.turns": 4}),
    "mask-top5": _v("the change masks, the 5 best hypotheses refined before the choice",
                    refine_top=5, **{"changes.mode": "mask"}),
    "mask-top3-turn4": _v("the change masks, the 3 best hypotheses at 4 quarter turns each, "
                          "refined and chosen", refine_top=3,
                          **{"changes.mode": "mask", "verify.turns": 4}),
    **{f"mask-top3-turn4-color{a}": _v(
        f"the default stage (masks, 3 best refined at 4 turns), a point on the surface only "
        f"where its colour agrees (within {a} degrees, brightness within a factor 2)",
        refine_top=3, **{"changes.mode": "mask", "verify.turns": 4,
                         "verify.color_angle": float(a)}) for a in (5, 10, 20)},
    **{f"mask-top3-turn4-tie{t}": _v(
        f"the default stage (masks, 3 best refined at 4 turns), a near tie (within {t}, over "
        f"20 degrees apart) given to the pose that turns the object least against the "
        f"pair's alignment", refine_top=3, **{"changes.mode": "mask", "verify.turns": 4,
                                              "verify.tie_margin": float(t)})
       for t in ("0.05", "0.1", "0.15")},
    **{f"mask-top3-turn4-d{d}": _v(
        f"the default stage (masks, 3 best refined at 4 turns), a point on the surface within "
        f"{d} m (not 0.03)", distance=float(d), refine_top=3,
        **{"changes.mode": "mask", "verify.turns": 4}) for d in ("0.015", "0.02")},
    **{f"mask-top3-turn4-soft{'' if d == '0.03' else '-d' + d}": _stage(
        f"each point on the surface counted by the soft kernel 1 - (d / {d} m)^2",
        {"verify.kernel": "soft"}, distance=float(d)) for d in ("0.03", "0.04")},
    **{f"mask-top3-turn4-support{w}": _stage(
        f"plus {w} times the share of object keypoints with a match the refined pose agrees "
        f"with", {"verify.support_weight": float(w)}) for w in ("0.1", "0.2", "0.5")},
    **{f"mask-top3-turn4-soft-support{w}": _stage(
        f"the soft kernel, plus {w} times the share of object keypoints with a match the "
        f"refined pose agrees with", {"verify.kernel": "soft", "verify.support_weight":
                                      float(w)}) for w in ("0.1", "0.2")},
    **{f"mask-top3-turn4-iter{n}k": _stage(
        f"RANSAC drawing at least {n},000 hypotheses per set of matches",
        {"ransac.min_iterations": 1000 * n}) for n in (20, 50, 100)},
    **{f"mask-top3-turn4-iter{n}k-c{c}": _stage(
        f"RANSAC drawing at least {n},000 hypotheses, {c} candidates",
        {"ransac.min_iterations": 1000 * n}, candidates=c)
       for n, c in ((20, 20), (50, 20), (100, 20))},
    **{f"mask-top3-turn4-lo{m}{'' if n == 0 else f'-iter{n}k'}": _stage(
        f"RANSAC's {m} best hypotheses of each batch fitted again to their inliers before "
        f"ranking" + ("" if n == 0 else f", at least {n},000 hypotheses"),
        {"ransac.local_refits": m, "ransac.min_iterations": 1000 * n})
       for m, n in ((20, 0), (100, 0), (100, 20))},
    "mask-top3-turn4-keep-coarse": _stage(
        "the 3 hypotheses before refinement competing too", {"verify.keep_coarse": True}),
    "mask-top3-turn4-centroid": _stage(
        "ICP's rotations taken about the object's centroid, damped",
        {"icp_pivot": "centroid"}),
    **{f"mask-top3-turn4-centroid-hold{w}": _stage(
        f"ICP about the centroid, each refined pose held to its hypothesis along the motions "
        f"the fit leaves free (weight {w}) instead of damped steps",
        {"icp_pivot": "centroid", "icp_hold": float(w)}) for w in ("0.003",)},
    **{f"mask-top3-turn4-centroid-stay{d}": _stage(
        f"ICP about the centroid, and the pair's alignment (the object where it was) and "
        f"that pose refined by ICP within {d} m among the hypotheses",
        {"icp_pivot": "centroid", "verify.stay": float(d)}) for d in ("0.05", "0.15")},
    "mask-top3-turn4-centroid-keep-coarse": _stage(
        "ICP about the centroid, and the 3 hypotheses before refinement competing too",
        {"icp_pivot": "centroid", "verify.keep_coarse": True}),
    "mask-top3-turn4-soft-lo100": _stage(
        "the soft kernel, and RANSAC's 100 best hypotheses of each batch fitted again to "
        "their inliers before ranking", {"verify.kernel": "soft", "ransac.local_refits": 100}),
    "mask-search-only": _v("the correspondence-free search alone, its field and the verifier "
                           "with the change masks, 3 best refined at 4 turns (the search "
                           "method's default)", refine_top=3, search={}, matches=False,
                           **{"changes.mode": "mask", "verify.turns": 4}),
    "mask-search": _v("the default stage (masks, 3 best refined at 4 turns) with the "
                      "search's hypotheses added (fpfh+search)", refine_top=3, search={},
                      **{"changes.mode": "mask", "verify.turns": 4}),
    "free-d3": _v("6-DoF, 10 candidates by the free-space score within 3 cm, then ICP",
                  dof=6),
    "search": _v("the default stage, with the correspondence-free search's hypotheses "
                 "added (fpfh+search)", search={}),
    "search-only": _v("the correspondence-free search alone, chosen by the free-space "
                      "score (the search method)", search={}, matches=False),
    "matches-union": _v("a combination's matches joined into one RANSAC (defaults "
                        "otherwise)", combine="matches"),
}


def _masked(changes: dict) -> bool:
    return changes.get("changes.mode", "off") == "mask"


def variant_config(changes: dict) -> RelocalizerConfig:
    """The default config with dotted-key changes applied (``"verify.score": "surface"``);
    ``search`` and ``matches`` are the variant's, not the config's. The verifier's ranker is
    off (the cached records hold no features, which it reads), so the variants choose by
    the best score, as they were chosen."""
    cfg = RelocalizerConfig()
    cfg.verify.ranker = "off"
    for key, value in changes.items():
        if key in ("search", "matches"):
            continue
        obj = cfg
        *path, last = key.split(".")
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, value)
    cfg.validate()
    return cfg


def _stamp(root: Path, method: str, reference: str, rescan: str, cfg: RelocalizerConfig,
           masked: bool = False, matching: str = "plain", identity: list | None = None
           ) -> str:
    from rio3d import __version__
    from rio3d.benchmark.runner import weights_digest
    from rio3d.dataset.scan import LABELS_FILE, MESH_FILE

    files = [file_signature(root / "3RScan.json")] + [
        file_signature(root / s / f) for s in (reference, rescan) for f in (MESH_FILE,
                                                                             LABELS_FILE)]
    key = [__version__, method, weights_digest(method), config_to_dict(cfg.geometry),
           config_to_dict(cfg.keypoints), cfg.k, cfg.mutual,
           config_to_dict(cfg.match_color), files]
    if masked:  # and the rescan keypoints described, capped after the masks
        key += [config_to_dict(cfg.changes), "described-after-masks"]
    if matching != "plain":  # the default matching: colour gate, turned patches, hub sets
        key += [matching, cfg.learned_turns, cfg.match_hubs]
    if identity is not None:  # a hand-crafted descriptor's settings (its cloud's voxel)
        key += [identity]
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]


def cached_matches(ds: Dataset, method: str, reference: str, rescan: str, cache: Path,
                   geoms: dict, masked: bool = False, matching: str = "plain",
                   features: Path | None = None, rescan_spacing: float | None = None,
                   fpfh_voxel: float | None = None, shot_voxel: float | None = None) -> dict:
    """Each instance's object points and matches for one pair, computed once (a cache file
    whose stamp differs is computed again). ``matching``: ``plain`` matches without the
    colour gate (``RelocalizerConfig.match_color``) and describes the object once, as when
    the earlier variants were chosen; ``default`` matches as the default pipeline does
    (the colour gate, and for the learned descriptors one set of matches per turned view,
    ``RelocalizerConfig.learned_turns``). ``masked``: with the change masks
    (``RelocalizerConfig.changes``), kept in the record as ``changes``. Features are kept in
    ``features`` (default ``cache/features``; :mod:`rio3d.descriptors.store`), so the
    masked matches reuse the unmasked ones' features. ``rescan_spacing``: the rescan's
    keypoint cell (``KeypointConfig.target_spacing``; default the pipeline's).
    ``fpfh_voxel``, ``shot_voxel``: the descriptor's own cloud (``FPFH.voxel``,
    ``SHOT.voxel``; default the pipeline's, ``RelocalizerConfig.fpfh_voxel``, and the scan's
    cloud for SHOT)."""
    from rio3d.descriptors import make_descriptor
    from rio3d.descriptors.store import FeatureStore
    from rio3d.pose.pipeline import index_rescan

    cfg = RelocalizerConfig()
    cfg.changes.mode = "mask" if masked else "off"
    if rescan_spacing is not None:
        cfg.keypoints.target_spacing = rescan_spacing
    fpfh_voxel = cfg.fpfh_voxel if fpfh_voxel is None else (fpfh_voxel or None)
    shot_voxel = shot_voxel or None
    if matching == "plain":  # the matches as the earlier variants were chosen on
        cfg.match_color.angle = None
        cfg.learned_turns = 1
        cfg.match_hubs = 0.0
    voxel = {"fpfh": fpfh_voxel, "shot": shot_voxel}.get(method)
    descriptor = make_descriptor(method, **({} if voxel is None else {"voxel": voxel})) \
        if method in ("fpfh", "shot") else None  # a learned one is loaded only when needed
    stamp = _stamp(ds.root, method, reference, rescan, cfg, masked, matching,
                   None if descriptor is None else descriptor.identity())
    prefix = ("masked-" if masked else "") + ("" if matching == "plain" else f"{matching}-")
    path = cache / method / f"{prefix}{rescan}.pkl"
    if path.exists():
        rec = pickle.loads(path.read_bytes())
        if rec.get("stamp") == stamp:
            return rec
    reloc = Relocalizer(descriptor or make_descriptor(method), cfg,
                        store=FeatureStore(features or cache / "features"))
    G_res = _geometry(ds, rescan, geoms, cfg)
    G_ref = _geometry(ds, reference, geoms, cfg)
    scan = ds.scan(reference)
    instances = default_instances(ds, rescan)
    target = index_rescan(reloc, scan, G_ref, G_res, instances)  # as the pipeline does
    items = []
    for inst in instances:
        pts = scan.instance_points(inst)
        kp, sets = reloc.correspondences(G_ref, pts, target, inst)
        items.append({"instance": inst, "points": pts, "keypoints": len(kp), "sets": sets})
    rec = {"stamp": stamp, "reference": reference, "rescan": rescan, "items": items,
           "changes": target.changes}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(rec))
    tmp.replace(path)
    return rec


def _sets(item: dict) -> list:
    """An item's match sets (records written before the turned views held one pair)."""
    return item["sets"] if "sets" in item else [(item["src"], item["tgt"])]


def _scene_geometries(geoms: dict, reference: str) -> dict:
    """``geoms`` emptied when a new reference's pairs begin: the descriptors' volumes of a
    whole set of rooms do not fit in memory at once."""
    if geoms.get("_reference") != reference:
        geoms.clear()
        geoms["_reference"] = reference
    return geoms


def _geometry(ds: Dataset, sid: str, geoms: dict, cfg: RelocalizerConfig) -> SceneGeometry:
    if sid not in geoms:
        geoms[sid] = SceneGeometry.from_scan(ds.scan(sid), cfg.geometry)
    return geoms[sid]


def run_variant(ds: Dataset, records: list[list[dict]], cfg: RelocalizerConfig, geoms: dict,
                search: dict | None = None, use_matches: bool = True
                ) -> tuple[list[Prediction], float]:
    """The predictions of one pose-stage variant on cached matches, and its seconds.
    ``records[k]`` holds pair ``k``'s record of each descriptor of the method (one, or the
    parts of a combination). ``search`` (SearchConfig settings) adds the correspondence-free
    search's hypotheses; without ``use_matches`` they are the only ones."""
    from rio3d.descriptors import make_descriptor
    from rio3d.pose.search import SearchConfig

    if cfg.verify.feature_weight > 0 or cfg.verify.ranker != "off":
        # the cached records hold matches, not the features these read
        raise SystemExit("pose_stage.py cannot replay the feature agreement or the "
                         "verifier's ranker (verify.feature_weight, verify.ranker): run rio3d "
                         "benchmark --verify-features W or --verify-ranker R")
    timer = Timer()
    reloc = Relocalizer(make_descriptor("fpfh"), cfg, timer,  # the descriptor is not used
                        search=None if search is None else SearchConfig(**search))
    preds = []
    t0 = time.perf_counter()
    for parts in records:
        rec = parts[0]
        G_ref = _geometry(ds, rec["reference"], geoms, cfg)
        G_res = _geometry(ds, rec["rescan"], geoms, cfg)
        for j, it in enumerate(rec["items"]):
            matches = [m for p in parts if use_matches for m in _sets(p["items"][j])]
            pose = reloc.estimate_pose(G_ref, it["points"], matches, G_res, it["instance"],
                                       it["keypoints"], changes=rec.get("changes"))
            preds.append(Prediction(rec["reference"], rec["rescan"], pose.instance,
                                    pose.transform, pose.score))
    return preds, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, help="dataset root (needed but with --list)")
    ap.add_argument("--split", default="all", help="split to run (default all)")
    ap.add_argument("--methods", nargs="+", default=["fpfh"],
                    help="descriptor methods; a combination joins them with + (fpfh+shot)")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS),
                    choices=list(VARIANTS), help="pose-stage variants; the first is the base")
    ap.add_argument("--cache", type=Path, default=Path("runs/pose-cache"),
                    help="where the matches are cached (default runs/pose-cache)")
    ap.add_argument("--matching", choices=("plain", "default"), default="plain",
                    help="plain: no colour gate, each object described once (as the earlier "
                         "variants were chosen); default: the matches of the default "
                         "pipeline (the colour gate, a set per turned view of the learned "
                         "descriptors) (default plain)")
    ap.add_argument("--feature-cache", type=Path, default=None,
                    help="where features are kept (default CACHE/features)")
    ap.add_argument("--rescan-spacing", type=float, default=None, metavar="M",
                    help="the rescan's keypoint cell for the cached matches (metres; default "
                         "the pipeline's). The matches' stamp includes it, so give each "
                         "spacing its own --cache")
    ap.add_argument("--fpfh-voxel", type=float, default=None, metavar="M",
                    help="FPFH's own cloud voxel for the cached matches (metres; default the "
                         "pipeline's, RelocalizerConfig.fpfh_voxel; 0: the scan's cloud); in "
                         "the matches' stamp")
    ap.add_argument("--shot-voxel", type=float, default=None, metavar="M",
                    help="the same for SHOT (default and 0: the scan's cloud)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0],
                    help="RANSAC seeds: each variant runs with each, and with several its mean "
                         "right count is printed, which tells a setting's gain from the pose "
                         "stage's own chance (default 0, the pipeline's)")
    ap.add_argument("--json", type=Path, help="also write the results to this file")
    ap.add_argument("--list", action="store_true", help="list the variants and stop")
    args = ap.parse_args(argv)
    if args.list:
        for k, (d, _) in VARIANTS.items():
            print(f"{k:>18}: {d}")
        return 0
    if args.root is None:
        ap.error("--root is needed")
    from tqdm import tqdm

    ds = Dataset(args.root)
    pairs = [(sc.reference, r.scan_id) for sc in ds.scenes_in(args.split) for r in sc.scans]
    out: dict = {}
    for method in args.methods:
        geoms: dict = {}
        kinds = sorted({_masked(VARIANTS[n][1]) for n in args.variants})
        records = {masked: [[cached_matches(ds, m, ref, rid, args.cache,
                                            _scene_geometries(geoms, ref), masked,
                                            args.matching, args.feature_cache,
                                            args.rescan_spacing, args.fpfh_voxel,
                                            args.shot_voxel)
                             for m in method.split("+")]
                            for ref, rid in tqdm(pairs, desc=f"{method} matches"
                                                 f"{' (masked)' if masked else ''}",
                                                 unit="pair")]
                   for masked in kinds}
        geoms.clear()  # the variants need the scans' clouds, not the descriptors' volumes
        base_ok: dict[int, np.ndarray] = {}
        for name in args.variants:
            rights = []
            for seed in args.seeds:
                cfg = variant_config(VARIANTS[name][1])
                cfg.ransac.seed = seed
                changes = VARIANTS[name][1]
                preds, secs = run_variant(ds, records[_masked(changes)], copy.deepcopy(cfg),
                                          geoms, changes.get("search"),
                                          changes.get("matches", True))
                ev = evaluate(ds, preds, rescans=[r for _, r in pairs])
                ok = np.array([r.error is not None and r.error.correct(THRESHOLDS[1])
                               for r in ev.results])
                s = ev.summary
                row = {"recall_10": s["at_10cm_10deg"]["recall"],
                       "recall_20": s["at_20cm_20deg"]["recall"], "instances": len(ok),
                       "right_20": int(ok.sum()),
                       "pose_seconds_per_pair": secs / max(len(pairs), 1)}
                base = base_ok.setdefault(seed, ok)
                row["won"], row["lost"] = int((ok & ~base).sum()), int((~ok & base).sum())
                key = name if len(args.seeds) == 1 else f"{name}@seed{seed}"
                out.setdefault(method, {})[key] = row
                rights.append(row["right_20"])
                print(f"{method:>6} {key:>18}: {row['recall_10']:5.1f} / {row['recall_20']:5.1f}"
                      f"  (+{row['won']} -{row['lost']} vs {args.variants[0]}), "
                      f"{row['pose_seconds_per_pair']:.2f} s/pair", flush=True)
            if len(args.seeds) > 1:
                print(f"{method:>6} {name:>18}: right at 20 cm {rights} over seeds "
                      f"{args.seeds}, mean {np.mean(rights):.2f} of {len(ok)}", flush=True)
                out[method][f"{name}@mean"] = {"right_20": rights, "seeds": args.seeds}
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
