"""How full and how changing a generated dataset is: instances per scan, points per
instance, moved objects per RIO7 class, and the visible share of the moved objects.

    python benchmarks/synth_clutter.py ROOT [ROOT ...]
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from rio3d.benchmark.diagnostics import visible_share
from rio3d.dataset.labels import label_table
from rio3d.dataset.root import Dataset

LARGE = ("table / cabinet", "bed / sofa", "appliances")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", type=Path, nargs="+", help="dataset roots")
    args = ap.parse_args()
    tab = label_table()
    print("| dataset | scans | instances per scan: median [min, max] | labelled vertices per "
          "instance: median | moved | large furniture among moved | visible share of moved: "
          "median |")
    print("|---|---|---|---|---|---|---|")
    for root in args.roots:
        ds = Dataset(root)
        per_scan, pts = [], []
        for sid in ds.scan_ids:
            ids, counts = np.unique(ds.scan(sid).labels.object_id, return_counts=True)
            per_scan.append(int((ids > 0).sum()))
            pts += counts[ids > 0].tolist()
        classes: Counter = Counter()
        vis = []
        for scene, rescan in ds.pairs():
            ref = ds.scan(scene.reference)
            tree = cKDTree(ds.scan(rescan.scan_id).mesh.vertices)
            for e in rescan.rigid:
                if e.transform is None:
                    continue
                classes[tab.rio7(ds.instance_label(scene.reference, e.instance_reference))] += 1
                vis.append(visible_share(ref.instance_points(e.instance_reference),
                                         e.transform, tree))
        moved = sum(classes.values())
        large = sum(classes[c] for c in LARGE)
        print(f"| {root.name} | {len(per_scan)} | {np.median(per_scan):.1f} "
              f"[{min(per_scan)}, {max(per_scan)}] | {np.median(pts):.0f} | {moved} | "
              f"{large} ({100 * large / max(moved, 1):.1f}%) | {np.median(vis):.2f} |")
        print("\n  moved per class: " + ", ".join(f"{k or 'none'} {v}"
                                                 for k, v in classes.most_common()) + "\n")


if __name__ == "__main__":
    main()
