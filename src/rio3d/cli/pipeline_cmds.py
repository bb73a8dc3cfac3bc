"""Commands of the re-localization pipeline: ``relocalize``, ``benchmark``, ``demo``."""

from __future__ import annotations

import argparse
from pathlib import Path

from rio3d.cli.types import (
    SPLIT_NAMES,
    angle_degrees,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
)
from rio3d.errors import UsageError


def _reloc_config(args: argparse.Namespace):
    from rio3d.pose.relocalize import RelocalizerConfig
    from rio3d.utils.device import check_precision, resolve_device

    cfg = RelocalizerConfig()
    cfg.keypoints.method = args.keypoints
    cfg.keypoints.target_spacing = args.rescan_spacing
    cfg.refine = args.refine
    cfg.icp_pivot = args.icp_pivot
    cfg.icp_hold = args.icp_hold
    cfg.ransac.seed = args.seed
    cfg.k = args.k
    cfg.mutual = args.mutual
    cfg.match_spread = args.match_spread
    cfg.match_hubs = args.match_hubs
    cfg.ransac.dof = 4 if args.hypotheses == "gravity" else 6
    cfg.ransac.min_iterations = args.ransac_min_hypotheses
    cfg.ransac.local_refits = args.ransac_refits
    cfg.pooled_inliers = args.ransac_pooled
    cfg.match_weights = args.match_weights
    cfg.ransac.distinct_radius = args.ransac_distinct
    cfg.candidates = args.candidates
    cfg.verify.score = args.verify
    cfg.verify.refine_top = args.verify_refine
    cfg.verify.each_set = args.verify_each_set
    cfg.verify.distance = args.verify_distance
    cfg.verify.turns = args.verify_turns
    cfg.verify.color_angle = args.verify_color or None
    cfg.verify.tie_margin = args.verify_tie
    cfg.verify.kernel = args.verify_kernel
    cfg.verify.support_weight = args.verify_support
    cfg.verify.feature_weight = args.verify_features
    cfg.verify.feature_share = args.verify_feature_share
    cfg.verify.feature_radius = args.verify_feature_radius
    cfg.verify.feature_views = args.verify_feature_views
    cfg.verify.keep_coarse = args.verify_keep_coarse
    cfg.verify.stay = args.verify_stay
    cfg.verify.ranker = args.verify_ranker
    cfg.verify.record = args.verify_record
    cfg.match_color.angle = args.match_color or None
    cfg.match_color.neighbours = args.match_color_neighbours
    cfg.match_color.radius = args.match_color_radius
    cfg.changes.mode = args.changes
    cfg.learned_evaluation = args.learned_evaluation
    cfg.learned_turns = args.learned_turns
    cfg.learned_pool = args.learned_pool
    cfg.learned_align = args.learned_align
    cfg.learned_context = args.learned_context
    cfg.device = args.device
    cfg.learned_precision = args.learned_precision
    cfg.fpfh_voxel = args.fpfh_voxel or None
    # refuse cuda without a GPU, or bf16 without its arithmetic, before any work
    check_precision(cfg.learned_precision, resolve_device(cfg.device))
    if args.paper_pose:
        cfg.ransac.dof, cfg.candidates, cfg.refine = 6, 1, "none"
        cfg.verify.refine_top, cfg.verify.turns, cfg.changes.mode = 0, 1, "off"
        cfg.match_color.angle = cfg.verify.color_angle = None
        cfg.learned_turns, cfg.verify.tie_margin = 1, 0.0
        cfg.learned_align, cfg.learned_context = "off", "scene"
        cfg.verify.kernel, cfg.verify.support_weight = "hard", 0.0
        cfg.verify.feature_weight, cfg.verify.ranker = 0.0, "off"
        cfg.verify.keep_coarse, cfg.verify.stay = False, 0.0
        cfg.verify.each_set = cfg.pooled_inliers = False
        cfg.match_weights, cfg.ransac.distinct_radius = "off", 0.0
        cfg.ransac.min_iterations = cfg.ransac.local_refits = 0
        cfg.match_spread = cfg.match_hubs = 0.0
    cfg.validate()
    from rio3d.pose.ranker import load_ranker

    load_ranker(cfg.verify.ranker)  # a missing or bad ranker file, before any work
    return cfg


def _methods(text: str) -> tuple[str, ...]:
    from rio3d.descriptors import method_parts
    from rio3d.descriptors.weights import LEARNED_METHODS
    from rio3d.pose.methods import SEARCH

    known = ("fpfh", "shot", *LEARNED_METHODS, SEARCH)
    methods = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in methods if any(p not in known for p in method_parts(m))]
    if bad or not methods:
        raise UsageError(f"unknown method(s) {', '.join(bad) or text!r}; expected some of "
                       f"{', '.join(known)}")
    return methods


def cmd_relocalize(args: argparse.Namespace) -> int:
    from rio3d.utils.threads import set_threads

    set_threads(args.threads)
    from rio3d.dataset.predictions import write_predictions
    from rio3d.dataset.root import Dataset
    from rio3d.descriptors.weights import parse_weights_options
    from rio3d.pose.methods import method_components
    from rio3d.pose.pipeline import relocalize_pair

    if args.rerun_matches is not None and args.rerun is None:
        raise UsageError("--rerun-matches needs --rerun FILE.rrd")
    ds = Dataset(args.root)
    instances = None
    if args.instances:
        try:
            instances = [int(x) for x in args.instances.split(",") if x.strip()]
        except ValueError:
            raise UsageError(f"--instances must be comma-separated ids, not {args.instances!r}"
                           ) from None
    method = _methods(args.method)[0]
    weights = parse_weights_options(args.weights)
    cfg = _reloc_config(args)
    descriptors, search = method_components(method, weights, cfg.learned_evaluation,
                                            cfg.device, cfg.learned_precision, cfg.fpfh_voxel)
    store = None
    if args.feature_cache is not None:
        from rio3d.descriptors.store import FeatureStore

        store = FeatureStore(args.feature_cache)
    res = relocalize_pair(ds, args.reference, args.rescan, descriptors, cfg, instances,
                          search=search, store=store)
    write_predictions(args.out, res.predictions())
    for p in res.poses:
        print(f"instance {p.instance}: {p.inliers} inliers of {p.matches} matches "
              f"({p.keypoints} keypoints)")
    print(f"wrote {len(res.poses)} predictions to {args.out}")
    if args.rerun:
        _write_recording(ds, args, res, cfg)
    if args.export:
        from rio3d.render.export import export_pair

        paths = export_pair(ds, args.reference, args.rescan,
                            {p.instance: p.transform for p in res.poses}, args.export)
        print(f"wrote {len(paths)} PLY files to {args.export}")
    return 0


def _write_recording(ds, args: argparse.Namespace, res, cfg) -> None:
    """The ``--rerun`` recording of a relocalized pair: predictions coloured by whether the
    evaluator scores them correct (where the ground truth is known), and the matches of the
    ``--rerun-matches`` instance."""
    import numpy as np

    from rio3d.benchmark.evaluate import evaluate
    from rio3d.geometry.transforms import apply_transform
    from rio3d.render.recording import record_pair, require_rerun

    require_rerun()
    ev = evaluate(ds, res.predictions(), rescans=[args.rescan])
    correct = {r.instance: r.error is not None and r.error.correct((0.2, 20.0))
               for r in ev.results}
    matches = {}
    if args.rerun_matches is not None:
        pose = next((p for p in res.poses if p.instance == args.rerun_matches), None)
        if pose is None:
            raise UsageError(f"--rerun-matches {args.rerun_matches}: that instance was not "
                             "relocalized")
        if pose.correspondences is not None and len(pose.correspondences[0]):
            T = pose.coarse_transform if pose.coarse_transform is not None else pose.transform
            src = apply_transform(T, pose.correspondences[0])
            tgt = pose.correspondences[1]
            inlier = np.linalg.norm(src - tgt, axis=1) < cfg.ransac.threshold
            matches[pose.instance] = (src, tgt, inlier)
    out = record_pair(ds, args.reference, args.rescan,
                      {p.instance: p.transform for p in res.poses}, args.rerun, correct, matches)
    print(f"wrote the Rerun recording {out} (open it with: rerun {out})")


def cmd_benchmark(args: argparse.Namespace) -> int:
    from rio3d.utils.threads import set_threads

    set_threads(args.threads)
    from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
    from rio3d.descriptors.weights import parse_weights_options

    cfg = BenchmarkConfig(root=args.root, out=args.out, split=args.split,
                          methods=_methods(args.methods), workers=args.workers,
                          reloc=_reloc_config(args), translation_error=args.translation_error,
                          limit=args.limit, weights=parse_weights_options(args.weights),
                          feature_cache=args.feature_cache)
    run_benchmark(cfg, progress=not args.quiet)
    print((cfg.out / "tables.md").read_text())
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from rio3d.apps.demo import DemoConfig, run_demo

    cfg = DemoConfig(out=args.out, cache=args.cache, workers=args.workers)
    if args.methods:
        cfg.methods = _methods(args.methods)
    run_demo(cfg, progress=not args.quiet)
    return 0


class _DEFAULT:
    """The pose-stage defaults as the command line names them: those of
    :class:`~rio3d.pose.config.RelocalizerConfig` (written out so that ``--help`` does
    not import the pipeline; a test checks that they agree)."""

    hypotheses = "gravity"
    k = 5
    candidates = 10
    verify = "free-space"
    verify_refine = 3
    verify_distance = 0.03
    verify_turns = 4
    verify_color = 0.0
    verify_tie = 0.0
    verify_kernel = "hard"
    verify_support = 0.0
    verify_features = 0.0
    verify_feature_share = 0.1
    verify_feature_radius = 0.04
    verify_feature_views = "unturned"
    verify_stay = 0.0
    verify_ranker = "shipped"
    icp_pivot = "centroid"
    icp_hold = 0.0
    ransac_min_hypotheses = 0
    ransac_refits = 0
    match_weights = "off"
    ransac_distinct = 0.0
    match_color = 5.0
    match_color_neighbours = 20
    match_color_radius = 0.03
    match_spread = 0.0
    match_hubs = 1.0
    changes = "mask"
    learned_evaluation = "auto"
    learned_precision = "fp32"
    learned_turns = 4
    learned_pool = "sets"
    learned_align = "off"
    learned_context = "scene"
    fpfh_voxel = 0.05


def add_weights_option(p: argparse.ArgumentParser) -> None:
    """``--weights METHOD=PATH``, repeatable."""
    p.add_argument("--weights", action="append", default=None, metavar="METHOD=PATH",
                   help="weights file of a learned method, over the installed (rio3d train "
                        "--install) and shipped ones; repeat for several methods "
                        "(rio=runs/rio-dynamic/model.pt)")


def add_device_option(p: argparse.ArgumentParser, what: str = "the learned descriptors' "
                      "networks") -> None:
    """``--device cpu|cuda|auto``."""
    from rio3d.utils.device import DEVICES

    p.add_argument("--device", choices=DEVICES, default="cpu",
                   help=f"where {what} run: cpu (default; results identical for any number "
                        "of threads), cuda (the first GPU; refused without one) or auto (a "
                        "GPU when PyTorch sees one, else the CPU)")


def _add_pipeline_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--keypoints", choices=("uniform", "harris"), default="uniform",
                   help="uniform: one keypoint per 4 cm (objects) / 5 cm (rescan) cell of the "
                        "surface (default); harris: Harris 3D maxima on the TSDF (the paper)")
    p.add_argument("--rescan-spacing", type=positive_float, default=0.05, metavar="M",
                   help="with --keypoints uniform, the cell of the rescan's keypoints "
                        "(metres, default 0.05): a coarser cell describes fewer of them")
    p.add_argument("--fpfh-voxel", type=non_negative_float, default=_DEFAULT.fpfh_voxel,
                   metavar="M",
                   help="compute FPFH on the scan's vertices down-sampled at this voxel "
                        "(metres; fewer points with fewer neighbours each, so less time than "
                        "on the scan's 2.5 cm cloud that the pose stage fits to) "
                        f"(default {_DEFAULT.fpfh_voxel}; 0: that 2.5 cm cloud)")
    p.add_argument("--refine", choices=("icp", "none"), default="icp",
                   help="icp: refine each RANSAC pose by point-to-plane ICP (default); none: "
                        "the paper's RANSAC and Kabsch pose")
    p.add_argument("--icp-pivot", choices=("origin", "centroid"), default=_DEFAULT.icp_pivot,
                   help="the point ICP's small rotations are taken about: centroid (the "
                        "object's points, damped steps: an object whose fit leaves a turn free, "
                        "a vase, is not carried off) or origin (the scan's frame, as before) "
                        f"(default {_DEFAULT.icp_pivot})")
    p.add_argument("--icp-hold", type=non_negative_float, default=_DEFAULT.icp_hold,
                   metavar="W", help="with --icp-pivot centroid, hold each refined pose to its "
                   "hypothesis along the motions the fit leaves free, with this weight per "
                   "paired point, instead of damping the steps (0: off; default "
                   f"{_DEFAULT.icp_hold:g})")
    p.add_argument("--hypotheses", choices=("gravity", "6dof"), default=_DEFAULT.hypotheses,
                   help="gravity: RANSAC fits a turn about the vertical from 2-point samples "
                        "(ICP then allows tilts); 6dof: any rotation from 3-point samples "
                        f"(default {_DEFAULT.hypotheses})")
    p.add_argument("--ransac-min-hypotheses", type=non_negative_int,
                   default=_DEFAULT.ransac_min_hypotheses, metavar="N",
                   help="RANSAC draws at least N hypotheses per set of matches, whatever its "
                        f"confidence says (default {_DEFAULT.ransac_min_hypotheses}: it stops "
                        "once confident)")
    p.add_argument("--ransac-refits", type=non_negative_int, default=_DEFAULT.ransac_refits,
                   metavar="N",
                   help="RANSAC fits the N best hypotheses of each batch again to their "
                        "inliers before ranking them (local optimisation; default "
                        f"{_DEFAULT.ransac_refits}: ranked as drawn)")
    p.add_argument("--ransac-pooled", action="store_true",
                   help="where RANSAC runs on several sets of matches (each turn of a learned "
                        "descriptor, --learned-turns; each descriptor of a combination), count "
                        "each hypothesis's inliers over every set's matches, not only over "
                        "the set it was drawn from (default: off)")
    p.add_argument("--ransac-distinct", type=non_negative_float,
                   default=_DEFAULT.ransac_distinct, metavar="M",
                   help="RANSAC's candidates for verification lie at distinct places: one that "
                        "puts the object's centre within M metres of where a better one puts "
                        "it is dropped, whatever its rotation (the verifier tries each at its "
                        f"quarter turns) (default {_DEFAULT.ransac_distinct:g}: only the same "
                        "pose is dropped)")
    p.add_argument("--match-weights", choices=("off", "sample", "score", "both"),
                   default=_DEFAULT.match_weights,
                   help="weigh each match in RANSAC by how distinctive it is (its descriptor "
                        "distance against the farthest of the neighbours its keypoint looked "
                        "at): sample draws minimal samples in proportion, score ranks "
                        "hypotheses by their inliers' summed weights, both does both "
                        f"(default {_DEFAULT.match_weights}: every match alike; not with "
                        "--ransac-pooled)")
    p.add_argument("--candidates", type=positive_int, default=_DEFAULT.candidates,
                   help="RANSAC hypotheses kept for verification per descriptor "
                        f"(default {_DEFAULT.candidates}; 1 keeps RANSAC's own choice)")
    p.add_argument("--verify", choices=("free-space", "surface"), default=_DEFAULT.verify,
                   help="how hypotheses are scored: free-space (points on the rescan's surface "
                        "with agreeing normals, less those in space the rescan saw empty) or "
                        f"surface (share of points near the rescan) (default {_DEFAULT.verify})")
    p.add_argument("--verify-refine", type=non_negative_int, default=_DEFAULT.verify_refine,
                   help="refine this many of the best hypotheses by ICP and score them again "
                        f"before choosing (default {_DEFAULT.verify_refine}; 0: refine only the "
                        "chosen one)")
    p.add_argument("--verify-each-set", action="store_true",
                   help="also refine the best hypothesis of every set of matches RANSAC ran on "
                        "(each turn of a learned descriptor, --learned-turns; each descriptor "
                        "of a combination) that is not among the --verify-refine best; FPFH "
                        "and SHOT have one set, which this does not change (default: off)")
    p.add_argument("--verify-distance", type=positive_float, default=_DEFAULT.verify_distance,
                   help="distance within which an object point is on the rescan's surface when "
                        f"scoring (metres, default {_DEFAULT.verify_distance}; the first wave "
                        "used 0.06, the RANSAC threshold)")
    p.add_argument("--verify-turns", type=positive_int, default=_DEFAULT.verify_turns,
                   help="also try each refined hypothesis turned about the vertical by every "
                        "multiple of 360/N degrees (4: the quarter turns), refined and scored "
                        f"again (default {_DEFAULT.verify_turns}; 1: none)")
    p.add_argument("--match-color", type=angle_degrees, default=_DEFAULT.match_color,
                   metavar="DEG",
                   help="match each object keypoint only to rescan keypoints whose mean colour "
                        "(--match-color-radius) agrees with its own: RGB vectors at most DEG "
                        "degrees "
                        "apart, brightness within a factor 2 (default "
                        f"{_DEFAULT.match_color:g}; 0: off; skipped where a scan has no "
                        "colours)")
    p.add_argument("--match-color-neighbours", type=positive_int,
                   default=_DEFAULT.match_color_neighbours, metavar="N",
                   help="with --match-color, the k kept are the nearest in descriptor space "
                        f"among the N nearest that agree in colour (default "
                        f"{_DEFAULT.match_color_neighbours}; N = k only drops matches)")
    p.add_argument("--match-color-radius", type=non_negative_float,
                   default=_DEFAULT.match_color_radius, metavar="M",
                   help="with --match-color, a keypoint's colour is the mean of the scan's "
                        f"vertices within M metres (default {_DEFAULT.match_color_radius}; 0: "
                        "the nearest vertex's)")
    p.add_argument("--verify-color", type=angle_degrees, default=_DEFAULT.verify_color,
                   metavar="DEG",
                   help="in scoring, an object point counts as on the rescan's surface only "
                        "where its colour agrees with the rescan's there (within DEG degrees, "
                        f"brightness within a factor 2) (default {_DEFAULT.verify_color:g}: off)")
    p.add_argument("--verify-tie", type=non_negative_float, default=_DEFAULT.verify_tie,
                   metavar="S",
                   help="refined hypotheses scoring within S of the best (a share of the "
                        "object's points) and over 20 degrees apart from it are a tie, won by "
                        "the one that turns the object least against the pair's alignment "
                        f"(default {_DEFAULT.verify_tie:g}; 0: the best score; needs --changes "
                        "mask)")
    p.add_argument("--verify-kernel", choices=("hard", "soft"), default=_DEFAULT.verify_kernel,
                   help="in scoring, how much an object point within --verify-distance of the "
                        "rescan counts: hard (1) or soft (1 - (d / distance)^2, so that a "
                        f"close fit counts more) (default {_DEFAULT.verify_kernel})")
    p.add_argument("--verify-support", type=non_negative_float,
                   default=_DEFAULT.verify_support, metavar="W",
                   help="add W times the share of the object's keypoints with a match that "
                        "the refined pose agrees with (within the RANSAC threshold) to its "
                        f"score (default {_DEFAULT.verify_support:g}: geometry only)")
    p.add_argument("--verify-features", type=non_negative_float,
                   default=_DEFAULT.verify_features, metavar="W",
                   help="add W times the refined pose's feature agreement to its score: the "
                        "share of the object's keypoints whose descriptor agrees with the "
                        "rescan keypoint the pose puts them on (among the "
                        "--verify-feature-share of the rescan's keypoints nearest to it in "
                        f"feature space) (default {_DEFAULT.verify_features:g}; 0: geometry "
                        "only)")
    p.add_argument("--verify-feature-share", type=positive_float,
                   default=_DEFAULT.verify_feature_share, metavar="S",
                   help="with --verify-features, the share of the rescan's keypoints, nearest "
                        "in feature space, that a keypoint's partner must be among (in (0, 1]; "
                        f"default {_DEFAULT.verify_feature_share:g})")
    p.add_argument("--verify-feature-radius", type=positive_float,
                   default=_DEFAULT.verify_feature_radius, metavar="M",
                   help="with --verify-features, how far from where the pose puts an object "
                        "keypoint its rescan partner may lie (metres; default "
                        f"{_DEFAULT.verify_feature_radius:g})")
    p.add_argument("--verify-feature-views", choices=("unturned", "nearest"),
                   default=_DEFAULT.verify_feature_views,
                   help="which of a learned descriptor's turned views (--learned-turns) the "
                        "features' agreement (the ranker's input, --verify-features) reads "
                        "for each pose: 'unturned' (the object's patches cut by the "
                        "reference's axes, for every pose) or 'nearest' (the view whose turn "
                        "is nearest the pose's own turn about the vertical); one view (fpfh, "
                        f"shot): the same (default {_DEFAULT.verify_feature_views})")
    p.add_argument("--verify-ranker", default=_DEFAULT.verify_ranker, metavar="R",
                   help="choose among the refined poses by a learned score over their terms "
                        "(surface, free space, ICP, the matches' vote, the features' "
                        "agreement, the turn against the room): 'shipped' (the package's, "
                        "fitted on generated training rooms), a ranker file written by "
                        "rio3d train-verifier, or 'off' (the best verifier score wins) "
                        f"(default {_DEFAULT.verify_ranker}). With a ranker, --verify-tie, "
                        "--verify-support and --verify-features no longer change the choice "
                        "among the refined poses")
    p.add_argument("--verify-record", action="store_true",
                   help="keep each refined pose's ranker inputs and verdict in the "
                        "benchmark's instances.json (what rio3d train-verifier fits on); the "
                        "poses are the same")
    p.add_argument("--verify-keep-coarse", action="store_true",
                   help="the hypotheses before ICP compete in the choice too, with their "
                        "scores before refinement (ICP sometimes slides a right hypothesis "
                        "off); off by default")
    p.add_argument("--verify-stay", type=non_negative_float, default=_DEFAULT.verify_stay,
                   metavar="M",
                   help="add two hypotheses that need no matches: the object where it was "
                        "(the pair's alignment) and that pose refined by ICP within M metres "
                        f"(an object nudged in place) (default {_DEFAULT.verify_stay:g}: off; "
                        "needs --changes mask)")
    p.add_argument("--changes", choices=("mask", "off"), default=_DEFAULT.changes,
                   help="mask: align the pair's scans (FPFH and RANSAC on the whole rooms, "
                        "no ground truth) and keep each object off rescan surface that another "
                        "reference instance explains, in matching and in verification; off: "
                        f"no masks (default {_DEFAULT.changes})")
    p.add_argument("--paper-pose", action="store_true",
                   help="the paper's pose stage: 6-DoF RANSAC's own choice, no ICP (overrides "
                        "--hypotheses, --candidates, --verify-refine, --verify-turns, --changes, "
                        "--match-color, --verify-color, --verify-tie, --verify-kernel, "
                        "--verify-support, --verify-features, --verify-ranker, "
                        "--verify-keep-coarse, --verify-stay, --verify-each-set, "
                        "--ransac-min-hypotheses, --ransac-pooled, --ransac-distinct, "
                        "--match-weights, --ransac-refits, --learned-turns and --refine)")
    p.add_argument("--learned-evaluation", choices=("auto", "patch", "dense"),
                   default=_DEFAULT.learned_evaluation,
                   help="patch: one TSDF patch per keypoint, at the keypoint; dense: the RIO "
                        "networks' early layers run once over each scan and keypoints move to "
                        "the nearest point of a 3.75 cm lattice (several times faster for many "
                        "keypoints, no faster for a benchmark pair's masked ones); auto: "
                        "dense for weights trained on lattice-centred patches (rio3d train "
                        "--lattice), per patch for others "
                        f"(default {_DEFAULT.learned_evaluation}; 3dmatch is always per patch)")
    p.add_argument("--learned-precision", choices=("fp32", "bf16"),
                   default=_DEFAULT.learned_precision,
                   help="the learned networks' number format: fp32, or bf16 (bfloat16: "
                        "faster on CPUs with AMX or AVX512-BF16, refused on others; features "
                        "close to fp32's, not equal to the bit) "
                        f"(default {_DEFAULT.learned_precision})")
    p.add_argument("--learned-turns", type=int, choices=(1, 2, 4),
                   default=_DEFAULT.learned_turns,
                   help="describe each object's keypoints with the learned networks also with "
                        "their patches turned about the vertical by every multiple of 360/N "
                        "degrees, match each turn on its own and let the verifier choose "
                        "among the poses of every turn's RANSAC (the networks are not "
                        "invariant to turns; FPFH and SHOT are, and are described once) "
                        f"(default {_DEFAULT.learned_turns}: the quarter turns; 1: unturned "
                        "only, faster)")
    p.add_argument("--learned-pool", choices=("sets", "mean"), default=_DEFAULT.learned_pool,
                   help="how the turned views of --learned-turns are matched: sets (each view "
                        "on its own, with its own RANSAC) or mean (the views' features "
                        "averaged per keypoint and matched as one set: one RANSAC, less "
                        "time; as many objects found with rio on the development sets, "
                        f"fewer with rio-static and 3dmatch) (default {_DEFAULT.learned_pool})")
    p.add_argument("--learned-align", choices=("off", "room"), default=_DEFAULT.learned_align,
                   help="where the learned turns start: off (the reference's own axes), or "
                        "room (the pair's room turn from the change masks' alignment, less "
                        "its nearest quarter turn: the turned views are described on the "
                        "reference turned by it, so that an object that did not turn sees "
                        "its patches cut as the rescan's axes cut them) "
                        f"(default {_DEFAULT.learned_align})")
    p.add_argument("--learned-context", choices=("scene", "object", "both"),
                   default=_DEFAULT.learned_context,
                   help="what the learned descriptors' object patches hold: scene (the "
                        "reference as scanned, with what lay around the object), object (the "
                        "object's labelled surface alone), or both (each view of both, each "
                        f"matched on its own) (default {_DEFAULT.learned_context})")
    p.add_argument("--k", type=positive_int, default=_DEFAULT.k,
                   help="nearest neighbours in descriptor space per object keypoint (default "
                        f"{_DEFAULT.k}; the first waves used 3)")
    p.add_argument("--mutual", action="store_true", help="keep mutual nearest neighbours only")
    p.add_argument("--match-spread", type=non_negative_float, default=_DEFAULT.match_spread,
                   metavar="M",
                   help="keep, of each object keypoint's nearest descriptor neighbours, the "
                        "first --k that lie at least M metres apart in the rescan, so that "
                        "its matches name --k places, not one place --k times (default "
                        f"{_DEFAULT.match_spread:g}: off, the --k nearest)")
    p.add_argument("--match-hubs", type=non_negative_float, default=_DEFAULT.match_hubs,
                   metavar="L", help="also match each set of features as a set of its own "
                   "ranked by squared distance less L times the rescan feature's mean to its "
                   f"10 nearest object features (CSLS) (default {_DEFAULT.match_hubs:g}; 0: off)")
    p.add_argument("--seed", type=int, default=0, help="RANSAC seed (default 0)")
    add_weights_option(p)
    add_device_option(p)
    p.add_argument("--feature-cache", type=Path, default=None, metavar="DIR",
                   help="keep each scan's features, and each pair's change masks, in DIR "
                        "and read them back in later runs (keyed on the scans' content, the "
                        "method, its settings and weights, and the points; never reused when "
                        "any of them changes); the results are the same as without it. "
                        "Default: none, computed every run")
    p.add_argument("--threads", type=positive_int, default=None,
                   help="threads for PyTorch, Open3D and BLAS, in each worker (default: the "
                        "libraries' own choice, or with several --workers the cores shared "
                        "among them); the results do not depend on it")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("relocalize", help="find the objects of a reference scan in a rescan",
                       description="Estimate the reference-to-rescan pose of instances of a "
                                   "segmented reference scan in one of its rescans (which "
                                   "needs no segmentation) and write them in the evaluator's "
                                   "predictions format.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("--reference", required=True, help="reference scan id")
    p.add_argument("--rescan", required=True, help="rescan id")
    p.add_argument("--method", default="fpfh",
                   help="descriptor: fpfh, shot, rio, rio-static, rio-60, rio-120, 3dmatch, "
                        "search (no descriptor: yaw and position searched against the "
                        "rescan), or a combination joined by + (fpfh+rio, fpfh+search)")
    p.add_argument("--instances", default=None,
                   help="comma-separated reference instance ids (default: the rescan's rigid "
                        "entries)")
    p.add_argument("--out", type=Path, required=True, help="predictions JSON to write")
    p.add_argument("--export", type=Path, default=None,
                   help="also write the rescan and each object at its predicted pose as "
                        "coloured PLY files into this folder")
    p.add_argument("--rerun", type=Path, default=None, metavar="FILE.rrd",
                   help="also write a Rerun recording: both scans in the rescan's frame, each "
                        "object at its predicted pose (green correct, red wrong) and at its "
                        "true pose (blue); needs pip install 'rio3d[viz]'")
    p.add_argument("--rerun-matches", type=int, default=None, metavar="INSTANCE",
                   help="with --rerun: also draw this instance's keypoint matches (RANSAC "
                        "inliers green, the others grey)")
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_relocalize)

    p = sub.add_parser("benchmark", help="run methods on every rescan of a split and score them",
                       description="Re-localize the rigid entries of every rescan of a split "
                                   "with each method and score them. Writes OUT/<method>/"
                                   "predictions.json, metrics.json, timing.json and "
                                   "OUT/tables.md; an interrupted run resumes where it "
                                   "stopped.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("--split", default="test", choices=SPLIT_NAMES,
                   help="train, validation, test (default) or all")
    p.add_argument("--methods", default="fpfh,shot",
                   help="comma-separated methods (default fpfh,shot): fpfh, shot, rio, "
                        "rio-static, rio-60, rio-120, 3dmatch, search; a combination joins "
                        "them with + (fpfh+rio, fpfh+search)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--workers", type=positive_int, default=1, help="scenes processed in parallel")
    p.add_argument("--limit", type=positive_int, default=None, help="at most this many pairs")
    p.add_argument("--translation-error", choices=("centre", "literal"), default="centre",
                   help="translation error of the evaluator (see rio3d evaluate --help)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_benchmark)

    p = sub.add_parser("demo", help="the whole path on a small synthetic dataset",
                       description="Generate (or reuse from the cache) a small synthetic "
                                   "dataset, run the benchmark on its test rescans with every "
                                   "method that is built, print Tables 3 and 4, and draw each "
                                   "rescan with the objects at their predicted poses next to "
                                   "the ground truth.")
    p.add_argument("--out", type=Path, default=Path("rio3d-out/demo"),
                   help="output folder (default rio3d-out/demo)")
    p.add_argument("--cache", type=Path, default=None,
                   help="dataset cache (default $RIO3D_CACHE or ~/.cache/rio3d)")
    p.add_argument("--methods", default=None,
                   help="comma-separated methods (default: every method that is built)")
    p.add_argument("--workers", type=positive_int, default=2, help="parallel scenes (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_demo)
