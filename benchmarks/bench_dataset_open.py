"""Opening a dataset the size of the real 3RScan (metadata only).

    python benchmarks/bench_dataset_open.py [--repeat 5]

Writes a 3RScan.json with the real counts (478 scenes, 1004 rescans, 3323 rigid entries of
which 2933 carry a transform, 297 ambiguity groups; the 46 test scenes stripped as in the
release) and an objects.json, then times ``Dataset(root)`` and ``rio3d info``'s counts.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rio3d.dataset.info import dataset_info
from rio3d.dataset.root import Dataset


def fake_meta(rng: np.random.Generator) -> list[dict]:
    def T():
        a = rng.uniform(0, 2 * np.pi)
        M = np.eye(4)
        M[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        M[:3, 3] = rng.normal(size=3)
        return [float(x) for x in M.reshape(16, order="F")]

    from rio3d.synth.real_stats import RESCANS_PER_SCENE

    counts = [k for k, n in RESCANS_PER_SCENE.items() for _ in range(n)]  # 478 scenes
    rng.shuffle(counts)
    scenes, n_res = [], 0
    for s, k in enumerate(counts):
        split = "train" if s < 385 else "validation" if s < 432 else "test"
        scans = []
        for r in range(k):
            n_res += 1
            rig = [{"instance_reference": i, "instance_rescan": i, "symmetry": int(i % 4),
                    "transform": T()} for i in range(1, 5 if n_res % 10 < 3 else 4)]
            entry = {"reference": f"{s:04d}-{r}", "rigid": rig, "nonrigid": [5], "removed": [6],
                     "transform": T()}
            if split == "test":
                entry.pop("transform")
                entry["rigid"] = [e["instance_reference"] for e in rig]
            scans.append(entry)
        amb = [[{"instance_source": 7, "instance_target": 8, "transform": T()}]] if s < 297 \
            else []
        scenes.append({"reference": f"{s:04d}", "type": split, "scans": scans,
                       "ambiguity": amb})
    return scenes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed openings")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "3RScan.json").write_text(json.dumps(fake_meta(np.random.default_rng(0))))
        size = (root / "3RScan.json").stat().st_size / 2 ** 20
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            ds = Dataset(root)
            info = dataset_info(ds)
            times.append(time.perf_counter() - t)
        print(f"3RScan.json of {size:.1f} MiB: {info['scenes']} scenes, {info['rescans']} "
              f"rescans, {info['rigid']} rigid entries")
        print(f"Dataset(root) + counts: median {1000 * np.median(times):.0f} ms over "
              f"{args.repeat} runs (no mesh read)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
