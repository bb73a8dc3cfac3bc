"""How many objects each ranker would choose right on recorded benchmark runs.

    python benchmarks/ranker_counts.py RUN [RUN ...] --rankers shipped,runs/ranker.json \
        [--methods fpfh,rio]

The runs must be made with ``--verify-record`` (and best with ``--verify-ranker off``, so
that the recorded choice is the verifier's own). For every run, method and ranker, it prints
the objects with recorded poses, the recorded choice's right count, each ranker's, and the
objects with any right pose among those scored (at 20 cm, 20 degrees). The counts are exact:
a run with that ranker chooses the same poses (``rio3d train-verifier`` counts the ranker it
fits the same way). Objects without recorded poses (no hypothesis) are wrong for every rule,
so a method's recall is its count over all of its instances.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rio3d.benchmark.verifier_fit import recorded_choices
from rio3d.pose.ranker import choice_counts, load_ranker


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="benchmark output folders")
    ap.add_argument("--rankers", default="shipped",
                    help="comma-separated ranker files, or shipped (default shipped)")
    ap.add_argument("--methods", default="fpfh,rio", help="comma-separated methods")
    args = ap.parse_args()
    names = [r for r in args.rankers.split(",") if r]
    rankers = [load_ranker(n) for n in names]
    head = " | ".join(f"ranker {n}" for n in names)
    print(f"| run | method | objects | recorded choice | {head} | a right pose scored |")
    print("|---|---|---|---|" + "---|" * len(names) + "---|")
    for run in args.runs:
        for m in [x for x in args.methods.split(",") if x]:
            groups = recorded_choices(run, m)
            counts = [choice_counts(groups, r) for r in rankers]
            first = counts[0]
            cells = " | ".join(str(c["ranker"]) for c in counts)
            print(f"| {run} | {m} | {first['objects']} | {first['run']} | {cells} | "
                  f"{first['oracle']} |")


if __name__ == "__main__":
    main()
