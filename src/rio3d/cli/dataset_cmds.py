"""Commands over datasets: ``info``, ``validate``, ``evaluate``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.tables import table3, table4
from rio3d.dataset.info import dataset_info, format_info
from rio3d.dataset.predictions import read_predictions
from rio3d.dataset.root import Dataset
from rio3d.dataset.validate import validate_dataset


def cmd_info(args: argparse.Namespace) -> int:
    info = dataset_info(Dataset(args.root))
    print(json.dumps(info, indent=2) if args.json else format_info(info, str(args.root)))
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    problems = validate_dataset(args.root, progress=not args.quiet and sys.stderr.isatty())
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s) found in {args.root}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"{args.root}: no problems found")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    ds = Dataset(args.root)
    preds = read_predictions(args.predictions)
    ev = evaluate(ds, preds, translation_error=args.translation_error)
    if args.json:
        print(json.dumps(ev.summary, indent=2))
    else:
        name = Path(args.predictions).stem
        print(f"{ev.summary['instances']} instances in "
              f"{len({r.rescan for r in ev.results})} rescans "
              f"(translation error: {args.translation_error})\n")
        print(table3({name: ev.summary}))
        print()
        print(table4({name: ev.summary}))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="count scenes, scans and changes of a dataset",
                       description="Count the scenes per split, scans, rescans, rigid changes, "
                                   "removed and non-rigid instances, symmetry labels and "
                                   "ambiguity groups of a dataset, from 3RScan.json alone.")
    p.add_argument("root", type=Path, help="dataset root (the folder holding 3RScan.json)")
    p.add_argument("--json", action="store_true", help="print the counts as JSON")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("validate", help="check every scan folder of a dataset",
                       description="Check the metadata and every scan folder that is present: "
                                   "files, JSON structure, PLY properties, PLY and OBJ vertex "
                                   "counts, instance ids of 3RScan.json present in the labels, "
                                   "the RGB-D sequence. Prints each problem with its path; "
                                   "exit status 1 when there is any.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("--quiet", action="store_true", help="print problems only")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("evaluate", help="score a predictions file against the ground truth",
                       description="Score re-localization predictions: recall at 10 cm / 10 deg "
                                   "and 20 cm / 20 deg, the median errors of the correct "
                                   "predictions, and recall per RIO7 class (Tables 3 and 4 "
                                   "of the paper). Every rigid entry with a transform of every "
                                   "rescan the file names is scored; a missing prediction is "
                                   "a failure.")
    p.add_argument("root", type=Path, help="dataset root")
    p.add_argument("predictions", type=Path, help="predictions JSON file (format: README)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--translation-error", choices=("centre", "literal"), default="centre",
                   help="centre (default): distance between where the predicted and true "
                        "poses put the instance's centre; literal: the paper's |t_pred - t_gt|")
    p.set_defaults(func=cmd_evaluate)
