"""How far ICP started at the ground truth moves a dataset's objects.

    python benchmarks/synth_gt_fit.py ROOT [ROOT ...] [--split all] [--json FILE]

For every rescan with a transform, point-to-plane ICP (5 cm) of each object's labelled
reference vertices against the whole rescan mesh, started at the object's ground-truth
pose; the displacement of the object's centre is what the ground truth's own error costs
the benchmark (:mod:`rio3d.dataset.gt_fit`). Prints, per dataset, the median and 90th
percentile over rescans of the median static-object displacement, and over moved objects.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tqdm import tqdm

from rio3d.dataset.gt_fit import fit_summary, rescan_fit
from rio3d.dataset.root import Dataset


def cm(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", type=Path, nargs="+", help="dataset roots")
    ap.add_argument("--split", default="all", help="split to measure (default all)")
    ap.add_argument("--json", type=Path, default=None, help="also write the summaries here")
    args = ap.parse_args()
    rows, out = [], {}
    for root in args.roots:
        ds = Dataset(root)
        pairs = [r for _, r in ds.pairs(None if args.split == "all" else args.split)
                 if r.transform is not None]
        fits = [rescan_fit(ds, r.scan_id) for r in tqdm(pairs, desc=root.name, unit="rescan")]
        s = fit_summary(fits)
        out[str(root)] = s
        st, mv = s["static_per_rescan"], s["moved"]
        rows.append(f"| {root.name} | {s['rescans']} | {cm(st['median'])} | {cm(st['p90'])} | "
                    f"{mv['n']} | {cm(mv['median'])} | {cm(mv['p90'])} |")
    print("| dataset | rescans | static median (cm) | static p90 (cm) | moved objects | "
          "moved median (cm) | moved p90 (cm) |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
