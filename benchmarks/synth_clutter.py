"""How full and how changing a generated dataset is: instances per scan, points per
instance, the diagonal of each instance's box, moved objects per RIO7 class, the visible
share of the moved objects, and where the moved objects end in their rescan (within 10 cm of
a wall, or of another object).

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
STRUCTURE = ("wall", "floor", "ceiling")
NEAR = 0.10
"""A moved object whose labelled rescan vertices come this close to a wall's (or to another
object's) ends "at a wall" ("next to an object")."""


def neighbourhood(scan, instance: int) -> tuple[bool, bool]:
    """Whether an instance's labelled vertices lie within :data:`NEAR` of a wall's, and of
    another non-structure instance's."""
    labels = scan.instance_labels()
    oid = scan.labels.object_id
    pts = scan.mesh.vertices
    own = oid == instance
    if not own.any():
        return False, False
    names = np.array([labels.get(int(i), "") for i in oid])
    wall = names == "wall"
    other = (oid > 0) & ~own & ~np.isin(names, STRUCTURE)
    out = []
    for sel in (wall, other):
        if not sel.any():
            out.append(False)
            continue
        d, _ = cKDTree(pts[sel]).query(pts[own], distance_upper_bound=NEAR)
        out.append(bool(np.isfinite(d).any()))
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", type=Path, nargs="+", help="dataset roots")
    args = ap.parse_args()
    tab = label_table()
    print("| dataset | scans | instances per scan: median [min, max] | labelled vertices per "
          "instance: median | instance box diagonal (m): median [p10, p90] | moved | "
          "large furniture among moved | visible share of moved: "
          "median | moved ending at a wall | moved ending next to another object |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for root in args.roots:
        ds = Dataset(root)
        per_scan, pts, diag = [], [], []
        for sid in ds.scan_ids:
            labels = ds.scan(sid).labels
            ids, counts = np.unique(labels.object_id, return_counts=True)
            per_scan.append(int((ids > 0).sum()))
            pts += counts[ids > 0].tolist()
            order = np.argsort(labels.object_id, kind="stable")
            groups = np.split(labels.vertices[order], np.cumsum(counts)[:-1])
            diag += [float(np.linalg.norm(g.max(axis=0) - g.min(axis=0)))
                     for i, g in zip(ids, groups, strict=True) if i > 0]
        classes: Counter = Counter()
        vis, at_wall, beside = [], [], []
        for scene, rescan in ds.pairs():
            ref = ds.scan(scene.reference)
            res = ds.scan(rescan.scan_id)
            tree = cKDTree(res.mesh.vertices)
            for e in rescan.rigid:
                if e.transform is None:
                    continue
                classes[tab.rio7(ds.instance_label(scene.reference, e.instance_reference))] += 1
                vis.append(visible_share(ref.instance_points(e.instance_reference),
                                         e.transform, tree))
                w, o = neighbourhood(res, e.instance_rescan)
                at_wall.append(w)
                beside.append(o)
        moved = sum(classes.values())
        large = sum(classes[c] for c in LARGE)
        print(f"| {root.name} | {len(per_scan)} | {np.median(per_scan):.1f} "
              f"[{min(per_scan)}, {max(per_scan)}] | {np.median(pts):.0f} | "
              f"{np.median(diag):.2f} [{np.percentile(diag, 10):.2f}, "
              f"{np.percentile(diag, 90):.2f}] | {moved} | "
              f"{large} ({100 * large / max(moved, 1):.1f}%) | {np.median(vis):.2f} | "
              f"{100 * np.mean(at_wall):.1f}% | {100 * np.mean(beside):.1f}% |")
        print("\n  moved per class: " + ", ".join(f"{k or 'none'} {v}"
                                                 for k, v in classes.most_common()) + "\n")


if __name__ == "__main__":
    main()
