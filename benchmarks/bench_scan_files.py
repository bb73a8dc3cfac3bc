"""Seconds to read each scan's mesh OBJ and labels PLY, by pandas' C reader (what rio3d
does) against numpy's ``loadtxt`` (what it did before, and still does for files of other
whitespace), with a check that both give the same arrays.

    python benchmarks/bench_scan_files.py data/dev10-v5 --scans 6 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from rio3d.dataset import obj as obj_mod
from rio3d.dataset import ply as ply_mod
from rio3d.dataset.scan import LABELS_FILE, MESH_FILE


def _timed(read, path: Path, repeats: int) -> tuple[float, object]:
    seconds = []
    for _ in range(repeats):
        t = time.perf_counter()
        got = read(path)
        seconds.append(time.perf_counter() - t)
    return statistics.median(seconds), got


def _equal(a, b) -> bool:
    for k, x in vars(a).items():
        y = getattr(b, k)
        if isinstance(x, dict):
            if x.keys() != y.keys() or not all(np.array_equal(x[i], y[i]) for i in x):
                return False
        elif isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if x is None or y is None or not np.array_equal(x, y) or x.dtype != y.dtype:
                return False
        elif x != y:
            return False
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path, help="dataset root (scan folders inside it)")
    ap.add_argument("--scans", type=int, default=6, help="how many scans (default 6)")
    ap.add_argument("--repeats", type=int, default=3, help="reads per file, the median kept")
    args = ap.parse_args(argv)
    scans = sorted(p for p in args.root.iterdir() if (p / MESH_FILE).is_file())[:args.scans]
    if not scans:
        print(f"{args.root}: no scan folder with {MESH_FILE}", file=sys.stderr)
        return 2
    readers = [("OBJ", obj_mod, obj_mod.read_obj, MESH_FILE),
               ("labels PLY", ply_mod, ply_mod.read_labels_ply, LABELS_FILE)]
    print("| scan | vertices | file | loadtxt (s) | pandas (s) | same arrays |")
    print("|---|---|---|---|---|---|")
    totals = {"loadtxt": 0.0, "pandas": 0.0}
    for scan in scans:
        for name, module, read, file in readers:
            real = module.parse_rows
            module.parse_rows = lambda *a, **k: None  # the loadtxt path
            try:
                before, old = _timed(read, scan / file, args.repeats)
            finally:
                module.parse_rows = real
            after, new = _timed(read, scan / file, args.repeats)
            totals["loadtxt"] += before
            totals["pandas"] += after
            print(f"| {scan.name[:8]} | {len(new.vertices)} | {name} | {before:.3f} | "
                  f"{after:.3f} | {'yes' if _equal(old, new) else 'NO'} |")
    print(f"| total | | | {totals['loadtxt']:.2f} | {totals['pandas']:.2f} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
