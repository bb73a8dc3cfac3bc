"""Commands that make and show data: ``synth`` and ``render``."""

from __future__ import annotations

import argparse
from pathlib import Path

from rio3d.cli.types import non_negative_int, positive_int
from rio3d.errors import DatasetError
from rio3d.synth.config import PRESETS


def cmd_synth(args: argparse.Namespace) -> int:
    from rio3d.synth.config import SynthConfig
    from rio3d.synth.generate import generate_dataset

    if args.scenes < 1:
        raise SystemExit("rio3d synth: error: --scenes must be at least 1")
    cfg = SynthConfig.preset_config(args.preset, scenes=args.scenes, seed=args.seed,
                                    rescans=args.rescans)
    if args.no_sequence:
        cfg.sequence = False
    if args.frames is not None:
        cfg.frames = args.frames
    records = generate_dataset(args.out, cfg, workers=args.workers, preview=args.preview,
                               progress=not args.quiet)
    n_scans = sum(1 + len(r["scene"]["scans"]) for r in records)
    if not args.quiet:
        print(f"wrote {len(records)} scenes ({n_scans} scans) to {args.out}")
        if args.preview:
            print(f"previews in {Path(args.out) / 'previews'}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from rio3d.dataset.scan import Scan
    from rio3d.render.raycast import Camera, render_scan, save_png

    scan = Scan(args.scan_dir)
    if not scan.exists:
        raise DatasetError(args.scan_dir, "scan folder not found")
    img = render_scan(scan, Camera(args.view, args.width, args.height), color_by=args.color,
                      clip_height=args.clip)
    save_png(args.out, img)
    print(f"wrote {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth", help="generate a synthetic changing-scene dataset in the 3RScan format",
        description="Generate rooms with furniture, change them between scans as real scenes "
                    "change (moved, removed, added and deformed objects), scan each state with "
                    "a simulated hand-held RGB-D sensor and write a complete 3RScan-format "
                    "dataset: 3RScan.json, objects.json, splits/ and one folder per scan. The "
                    "same options give byte-identical output; an interrupted run resumes when "
                    "started again with the same options.")
    p.add_argument("out", type=Path, help="output folder (new or a previous run to resume)")
    p.add_argument("--scenes", type=positive_int, required=True, help="number of scenes")
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    p.add_argument("--preset", choices=PRESETS, default="default",
                   help="tiny: a small room in seconds (tests); default: realistic rooms; "
                        "simple: the rooms of generator version 1 (furniture off the walls)")
    p.add_argument("--rescans", type=non_negative_int, default=None,
                   help="rescans per scene (default: drawn from the real distribution, at "
                        "most 4)")
    p.add_argument("--frames", type=positive_int, default=None,
                   help="frames per scan (default: 220, tiny 80)")
    p.add_argument("--no-sequence", action="store_true",
                   help="do not write the RGB-D frames (meshes and labels only; much smaller)")
    p.add_argument("--workers", type=positive_int, default=1, help="scenes generated in parallel")
    p.add_argument("--preview", action="store_true",
                   help="also write a top view of each scan to OUT/previews/")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("render", help="draw a scan's mesh to a PNG image",
                       description="Ray cast a scan's mesh on the CPU (no GPU or display "
                                   "needed), coloured by instance or by its own colours, with "
                                   "the ceiling cut away.")
    p.add_argument("scan_dir", type=Path, help="a scan folder (holding the labels PLY)")
    p.add_argument("--out", type=Path, required=True, help="PNG file to write")
    p.add_argument("--view", choices=("top", "perspective"), default="top",
                   help="top: straight down (orthographic); perspective: from above a corner")
    p.add_argument("--color", choices=("instance", "rgb"), default="instance",
                   help="instance colours of the labels PLY, or the mesh's colours")
    p.add_argument("--width", type=positive_int, default=800, help="image width in pixels")
    p.add_argument("--height", type=positive_int, default=600, help="image height in pixels")
    p.add_argument("--clip", type=float, default=2.0,
                   help="cut away geometry this far above the floor (metres; default 2.0)")
    p.set_defaults(func=cmd_render)
