"""Time and peak memory of the generator: one `default` scene with two rescans and their
RGB-D sequences, and one `tiny` scene.

    python benchmarks/bench_synth.py [--repeat 1]

Each run is a fresh process (so peak memory is that run's alone).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from rio3d.synth.config import SynthConfig
from rio3d.synth.generate import generate_dataset
preset, out = sys.argv[1], Path(sys.argv[2])
cfg = SynthConfig.preset_config(preset, scenes=1, seed=1, rescans=2)
t = time.perf_counter()
generate_dataset(out, cfg, progress=False)
dt = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"preset": preset, "seconds": dt, "peak_rss_mib": rss}))
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per preset")
    args = ap.parse_args(argv)
    rows = []
    for preset in ("default", "tiny"):
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                out = subprocess.run([sys.executable, "-c", CHILD, preset, f"{tmp}/ds"],
                                     check=True, capture_output=True, text=True).stdout
                rows.append(json.loads(out.strip().splitlines()[-1]))
    print("| preset | scans | seconds | peak memory MiB |\n|---|---|---|---|")
    for r in rows:
        print(f"| {r['preset']} | 3 (1 reference + 2 rescans, with sequences) | "
              f"{r['seconds']:.1f} | {r['peak_rss_mib']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
