"""The demo's pictures: seconds to draw every (method, pair) picture of a benchmark run.

    python benchmarks/bench_pictures.py DATASET BENCHMARK_OUT [--out DIR] [--max-pairs 6]

DATASET is the run's dataset root (the demo's is printed as ``dataset:``) and BENCHMARK_OUT
its benchmark folder (the demo's ``rio3d-out/demo/benchmark``). Draws the pictures as
``rio3d demo`` does (:func:`rio3d.apps.demo.write_pictures`, every method in the folder)
into ``--out`` and prints the seconds and the count.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from rio3d.apps.demo import write_pictures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", type=Path, help="the dataset root")
    ap.add_argument("bench", type=Path, help="the benchmark output folder")
    ap.add_argument("--out", type=Path, default=None,
                    help="where the pictures go (default a temporary folder)")
    ap.add_argument("--max-pairs", type=int, default=6, help="pairs per method (default 6)")
    args = ap.parse_args(argv)
    methods = tuple(sorted(p.parent.name for p in args.bench.glob("*/predictions.json")))
    if not methods:
        ap.error(f"{args.bench} holds no <method>/predictions.json")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        t = time.perf_counter()
        pics = write_pictures(args.root, args.bench, methods, out, args.max_pairs)
        print(f"{len(pics)} pictures of {', '.join(methods)} in "
              f"{time.perf_counter() - t:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
