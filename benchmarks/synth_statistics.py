"""Compare the scene changes of a synthetic dataset with the real 3RScan figures.

    python benchmarks/synth_statistics.py OUT_DIR [--scenes 50] [--workers 2] [--md FILE]

Generates (or reuses) a ``default`` dataset without RGB-D sequences in OUT_DIR, measures its
change distributions with :func:`rio3d.dataset.statistics.change_statistics`, and prints a
Markdown table of synthetic against real (written to --md as well).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rio3d.dataset.root import Dataset
from rio3d.dataset.statistics import change_statistics
from rio3d.synth.config import SynthConfig
from rio3d.synth.generate import generate_dataset
from rio3d.synth.real_stats import REAL_SUMMARY


def fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"
    return str(x)


def table(syn: dict) -> str:
    rows = ["| quantity | statistic | synthetic | real 3RScan |", "|---|---|---|---|"]
    for key, real in REAL_SUMMARY.items():
        if key == "rescans_per_scene":
            tot_r = sum(real.values())
            tot_s = sum(syn[key].values()) or 1
            for n in sorted(set(real) | set(syn[key])):
                rows.append(f"| rescans per scene | share with {n} | "
                            f"{syn[key].get(n, 0) / tot_s:.2f} | {real.get(n, 0) / tot_r:.2f} |")
            continue
        for stat, val in real.items():
            rows.append(f"| {key.replace('_', ' ')} | {stat} | {fmt(syn[key].get(stat))} | "
                        f"{fmt(val)} |")
    c = syn["counts"]
    head = (f"{c['scenes']} synthetic scenes, {c['rescans']} rescans, {c['rigid']} rigid "
            "transforms (real: 478 scenes, 1004 rescans, 2933 transforms)\n\n")
    return head + "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="dataset folder (generated if absent)")
    ap.add_argument("--scenes", type=int, default=50, help="scenes to generate (default 50)")
    ap.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    ap.add_argument("--workers", type=int, default=2, help="parallel scenes (default 2)")
    ap.add_argument("--md", type=Path, default=None, help="also write the table here")
    args = ap.parse_args(argv)
    cfg = SynthConfig.preset_config("default", scenes=args.scenes, seed=args.seed)
    cfg.sequence = False
    generate_dataset(args.out, cfg, workers=args.workers)
    stats = change_statistics(Dataset(args.out))
    text = table(stats)
    print(text)
    if args.md:
        args.md.write_text(text + "\n")
    (args.out / "change_statistics.json").write_text(json.dumps(stats, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
