"""Commands of what is learned: ``train`` and ``match-eval`` (the descriptors),
``train-verifier`` (the verifier's ranker)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rio3d.cli.pipeline_cmds import add_device_option, add_weights_option
from rio3d.cli.types import SPLIT_NAMES, positive_float, positive_int, share


def cmd_train(args: argparse.Namespace) -> int:
    from rio3d.dataset.root import Dataset
    from rio3d.models.mining import ROOM_PER_SCAN, PairConfig
    from rio3d.models.train import TrainConfig, train
    from rio3d.utils.device import resolve_device

    Dataset(args.root)  # fail early on a bad root
    resolve_device(args.device)  # and on --device cuda without a GPU
    cfg = TrainConfig(root=args.root, model=args.model, stage=args.stage, out=args.out,
                      init=args.init, epochs=args.epochs, steps_per_epoch=args.steps,
                      batch_size=args.batch_size, lr=args.lr, paper_width=args.paper_width,
                      seed=args.seed, threads=args.threads, cache=args.cache,
                      workers=args.workers, device=args.device, near_share=args.near_share,
                      mined_share=args.mined_share, room_share=args.room_share,
                      room_semi_hard=args.room_semi_hard,
                      train_encoders=args.train_encoders, pair_turns=args.pair_turns,
                      pairs=PairConfig(dynamic_keypoints=args.pair_keypoints,
                                       lattice=args.lattice,
                                       anchor_context=args.anchor_context,
                                       room_per_scan=ROOM_PER_SCAN if args.room_share > 0
                                       else 0))
    if args.fresh:
        from rio3d.models.train import discard_run

        discard_run(args.out)
    if args.stage == "dynamic" and args.init is None:
        print("note: a dynamic stage usually starts from a static model (--init)")
    model = train(cfg, progress=not args.quiet)
    print(f"wrote {model} (checkpoints, loss.json and loss.png in {args.out})")
    if args.install:
        from rio3d.models.train import install_model

        print(f"installed as {install_model(model, cfg)}: the methods load it from now on, "
              "over the shipped weights (delete the file to go back to them)")
    return 0


def cmd_match_eval(args: argparse.Namespace) -> int:
    from rio3d.benchmark.match_eval import run_match_eval, table2
    from rio3d.cli.pipeline_cmds import _methods
    from rio3d.descriptors.weights import parse_weights_options
    from rio3d.utils.device import resolve_device

    resolve_device(args.device)
    res = run_match_eval(args.root, _methods(args.methods), args.out, args.split, args.seed,
                         args.max_pairs, progress=not args.quiet,
                         weights=parse_weights_options(args.weights), negatives=args.negatives,
                         device=args.device, learned_evaluation=args.learned_evaluation)
    print(table2(res))
    print(f"\nwrote {args.out / 'match_metrics.json'} and {args.out / 'precision_recall.png'}")
    return 0


def cmd_train_verifier(args: argparse.Namespace) -> int:
    from rio3d.benchmark.verifier_fit import TrainVerifierConfig, counts_table, train_verifier
    from rio3d.cli.pipeline_cmds import _methods

    cfg = TrainVerifierConfig(runs=args.runs, methods=_methods(args.methods), out=args.out,
                              l2=args.l2, validate=args.validate or [])
    ranker, report = train_verifier(cfg)
    print(counts_table(report))
    print("\nweights (standardised features):")
    for name, w in zip(ranker.features, ranker.weights, strict=True):
        print(f"  {name:>14} {w:+.3f}")
    print(f"\nwrote {args.out} (use it with --verify-ranker {args.out})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a patch network with the triplet loss",
                       description="Train a learned descriptor on the train split: the static "
                                   "stage on pairs from two halves of each RGB-D sequence, the "
                                   "dynamic stage on moved objects (with --init from a static "
                                   "model; the single-scale encoders stay frozen unless "
                                   "--train-encoders). Writes a "
                                   "checkpoint per epoch and resumes when run again with the "
                                   "same options.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("--model", choices=("rio", "rio-60", "rio-120", "3dmatch"), default="rio",
                   help="rio (multi-scale), rio-60 / rio-120 (single scale), 3dmatch")
    p.add_argument("--install", action="store_true",
                   help="also install the final model as the weights of its method (rio-static "
                        "for a static rio run) in the user cache, $RIO3D_CACHE/models or "
                        "~/.cache/rio3d/models, where the methods look before the shipped "
                        "weights")
    p.add_argument("--fresh", action="store_true",
                   help="start afresh: discard the checkpoints of an earlier run in OUT "
                        "instead of resuming it")
    p.add_argument("--stage", choices=("static", "dynamic"), default="static",
                   help="training data: static pairs, or dynamic pairs on moved objects")
    p.add_argument("--init", type=Path, default=None, help="checkpoint to start from")
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument("--epochs", type=positive_int, default=10, help="epochs (default 10)")
    p.add_argument("--steps", type=positive_int, default=150,
                   help="batches per epoch (default 150)")
    p.add_argument("--batch-size", type=positive_int, default=32,
                   help="triplets per batch (default 32)")
    p.add_argument("--lr", type=positive_float, default=1e-3,
                   help="Adam learning rate (default 1e-3)")
    p.add_argument("--paper-width", action="store_true",
                   help="the paper-sized network (for a GPU) instead of the CPU size")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--near-share", type=share, default=0.0,
                   help="the share of each batch's negatives that are near negatives: a "
                        "patch of the positive's own scan 0.1 to 0.5 m from it (default 0, "
                        "the paper's: every negative from another scene)")
    p.add_argument("--mined-share", type=share, default=0.0,
                   help="the share of the other negatives replaced by the batch's hardest: "
                        "of the batch's patches from other scenes, the one whose feature lies "
                        "nearest the anchor's (default 0: none)")
    p.add_argument("--room-share", type=share, default=0.0,
                   help="the share of the negatives that are not near ones replaced by the "
                        "hardest look-alike elsewhere in the positive's own room: of the "
                        "rescan's room pool and the batch's patches there over 0.5 m from the "
                        "positive, the one whose feature lies nearest the anchor's; batches "
                        "then come from 4 rescans each (dynamic stage; default 0: none)")
    p.add_argument("--room-semi-hard", action="store_true",
                   help="with --room-share, mine only among the room's patches farther from "
                        "the anchor in feature space than its positive (semi-hard)")
    p.add_argument("--pair-turns", choices=("any", "quarter"), default="any",
                   help="the turn about the vertical between a pair's patches: any (the "
                        "default: as sampled, and every patch turned by its own random "
                        "quarter turns, so the network learns to ignore any turn) or quarter "
                        "(each positive turned by the quarter turns that leave at most 45 "
                        "degrees of its pair's turn, and the pair turned as one: the turns "
                        "that re-localization's --learned-turns 4 leaves)")
    p.add_argument("--pair-keypoints", choices=("harris", "uniform"), default="harris",
                   help="how the dynamic stage picks its pairs: harris (the paper's: Harris "
                        "3D keypoints on each moved object, refined in the rescan; default) "
                        "or uniform (re-localization's own keypoints: the object's on a 4 cm "
                        "grid, each paired with the rescan's keypoint on a 5 cm grid nearest "
                        "where the ground truth carries it)")
    p.add_argument("--lattice", action="store_true",
                   help="centre every training patch at the nearest point of the 3.75 cm "
                        "lattice, where --learned-evaluation dense describes keypoints")
    p.add_argument("--anchor-context", choices=("scene", "object"), default="scene",
                   help="what the dynamic stage's anchor patches hold: scene (the reference "
                        "as scanned; default) or object (each moved object's labelled surface "
                        "alone, as relocalize --learned-context object describes it)")
    p.add_argument("--train-encoders", action="store_true",
                   help="in the dynamic stage, train the single-scale encoders too (by "
                        "default they stay frozen, as in the paper)")
    add_device_option(p, "the network's training steps")
    p.add_argument("--threads", type=positive_int, default=2, help="torch threads (default 2)")
    p.add_argument("--cache", type=Path, default=None,
                   help="training patch cache (default OUT/cache)")
    p.add_argument("--workers", type=positive_int, default=1,
                   help="processes that build the training patches, one scene each "
                        "(default 1; the patches are the same for any number)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("match-eval", help="Table 2: matching dynamic keypoint patches",
                       description="Evaluate descriptors on balanced positive and negative "
                                   "keypoint pairs on the moved objects of a split: F1, "
                                   "accuracy, precision, FPR and error rate at 95% recall, and "
                                   "top-1/3/5/10 against 50 negatives. Writes "
                                   "OUT/match_metrics.json and a precision-recall picture.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("--split", default="test", choices=SPLIT_NAMES, help="split (default test)")
    p.add_argument("--methods", default="fpfh,shot",
                   help="comma-separated methods (default fpfh,shot): fpfh, shot, rio, "
                        "rio-static, rio-60, rio-120, 3dmatch")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0, help="seed of the negatives (default 0)")
    p.add_argument("--negatives", choices=("far", "near"), default="far",
                   help="far: the paper's protocol, negatives at least 0.5 m from the true "
                        "partner (default); near: 0.1 to 0.5 m from it, in the same rescan")
    p.add_argument("--learned-evaluation", choices=("patch", "auto", "dense"), default="patch",
                   help="patch: each learned method describes every sampled keypoint itself "
                        "(default, the paper's); auto or dense: as re-localization does, auto "
                        "evaluating densely the weights trained on lattice-centred patches, "
                        "each keypoint at its nearest point of the 3.75 cm lattice")
    p.add_argument("--max-pairs", type=positive_int, default=3000,
                   help="pairs at most (default 3000)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_weights_option(p)
    add_device_option(p)
    p.set_defaults(func=cmd_match_eval)

    p = sub.add_parser("train-verifier",
                       help="fit the verifier's ranker on benchmark runs (--verify-record)",
                       description="Fit a learned choice among the verifier's refined poses "
                                   "(a conditional logit over their scores; "
                                   "rio3d.pose.ranker) on benchmark runs made with "
                                   "--verify-record, and count on other runs how many objects "
                                   "the run's own choice, the ranker's and an oracle get "
                                   "right. Fit on development runs only, never on a set you "
                                   "report.")
    p.add_argument("runs", type=Path, nargs="+", help="benchmark output folders to fit on")
    p.add_argument("--methods", default="fpfh,rio",
                   help="comma-separated methods whose recorded choices are read "
                        "(default fpfh,rio)")
    p.add_argument("--out", type=Path, required=True, help="the ranker file to write (JSON)")
    p.add_argument("--l2", type=positive_float, default=0.03,
                   help="weight of the penalty on the standardised weights (default 0.03, "
                        "chosen on the development sets)")
    p.add_argument("--validate", type=Path, nargs="+", metavar="RUN",
                   help="benchmark output folders only counted, never fitted on")
    p.set_defaults(func=cmd_train_verifier)
