"""Recall, causes and margins of benchmark runs, from their ``instances.json`` files.

    python benchmarks/compare_runs.py RUN [RUN ...] [--methods fpfh,shot,rio] [--seed 0]

A RUN written ``A+B`` pools the runs ``A`` and ``B`` into one (their instances joined per
method; two data sets scored alike), named ``A+B`` in the tables.

For every run folder (the ``--out`` of ``rio3d benchmark``) and method: recall at 10 cm /
10 deg and 20 cm / 20 deg with a 95% bootstrap interval over instances, and the count of
each failure cause. Then the margin between each pair of methods of one run, and between
the same method in two runs where the runs score the same instances (paired bootstrap over
the shared instances).
"""

from __future__ import annotations

import argparse
import json
from itertools import combinations
from pathlib import Path

import numpy as np

from rio3d.benchmark.diagnostics import CAUSES

B = 4000


def load(run: Path, method: str) -> dict[tuple[str, int], dict] | None:
    """One method's instances of a run folder, or of runs pooled with ``+``, keyed by
    (rescan, instance); None where no folder of the run has that method."""
    out: dict[tuple[str, int], dict] = {}
    found = False
    for part in str(run).split("+"):
        p = Path(part) / method / "instances.json"
        if p.is_file():
            found = True
            out.update({(r["rescan"], r["instance"]): r for r in json.loads(p.read_text())})
    return out if found else None


def name(run: Path) -> str:
    """A run's name in the tables: its folder's, or the pooled folders' joined by ``+``."""
    return "+".join(Path(part).name for part in str(run).split("+"))


def interval(x: np.ndarray, seed: int) -> tuple[float, float, float]:
    """Mean (percent) and its 95% bootstrap interval (its own seeded stream, so a row's
    interval does not depend on the rows printed before it)."""
    idx = np.random.default_rng(seed).integers(0, len(x), (B, len(x)))
    m = x[idx].mean(1)
    return 100 * x.mean(), 100 * np.percentile(m, 2.5), 100 * np.percentile(m, 97.5)


def fmt(t: tuple[float, float, float]) -> str:
    return f"{t[0]:.1f} [{t[1]:.1f}, {t[2]:.1f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, nargs="+", help="benchmark output folders; A+B pools two")
    ap.add_argument("--methods", default="fpfh,shot,rio", help="methods to report")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = ap.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    data = {(run, m): d for run in args.runs for m in methods
            if (d := load(run, m)) is not None}
    print("| run | method | instances | recall 10 cm (95% CI) | recall 20 cm (95% CI) | "
          + " | ".join(CAUSES) + " |")
    print("|---|---|---|---|---|" + "---|" * len(CAUSES))
    for (run, m), d in data.items():
        r = list(d.values())
        c10 = np.array([x["correct_10"] for x in r], float)
        c20 = np.array([x["correct_20"] for x in r], float)
        causes = [sum(x["cause"] == c for x in r) for c in CAUSES]
        print(f"| {name(run)} | {m} | {len(r)} | {fmt(interval(c10, args.seed))} | "
              f"{fmt(interval(c20, args.seed))} | " + " | ".join(map(str, causes)) + " |")
    print("\nMargins at 20 cm, 20 deg (paired bootstrap over shared instances):\n")
    print("| A | B | shared instances | A - B (95% CI) |")
    print("|---|---|---|---|")
    for (ka, a), (kb, b) in combinations(data.items(), 2):
        if ka[0] != kb[0] and ka[1] != kb[1]:
            continue  # compare methods within a run, or one method across runs
        keys = sorted(set(a) & set(b))
        if not keys:
            continue
        diff = np.array([float(a[k]["correct_20"]) - float(b[k]["correct_20"]) for k in keys])
        print(f"| {name(ka[0])}/{ka[1]} | {name(kb[0])}/{kb[1]} | {len(keys)} | "
              f"{fmt(interval(diff, args.seed))} |")


if __name__ == "__main__":
    main()
