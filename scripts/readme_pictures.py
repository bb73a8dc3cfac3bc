"""The README's pictures, from a demo run: a re-localization and a synthetic room.

    python scripts/readme_pictures.py [DEMO_OUT] [--out docs/images]

DEMO_OUT is the output folder of ``rio3d demo`` (default ``rio3d-out/demo``). Writes
``readme-relocalization.jpg`` (the demo's picture of the pair with the most correct
objects, for rio where it ran, else fpfh) and ``readme-room.jpg`` (a perspective render of
the demo dataset's first reference scan in instance colours), each at most 900 pixels wide
and JPEG-compressed, so that the repository stays small.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

WIDTH = 900


def save_small(img, path: Path) -> None:
    from PIL import Image

    im = img if isinstance(img, Image.Image) else Image.fromarray(img)
    im = im.convert("RGB")
    if im.width > WIDTH:
        im = im.resize((WIDTH, round(im.height * WIDTH / im.width)), Image.LANCZOS)
    im.save(path, "JPEG", quality=80, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("demo", nargs="?", type=Path, default=Path("rio3d-out/demo"),
                    help="rio3d demo output folder (default rio3d-out/demo)")
    ap.add_argument("--out", type=Path, default=Path("docs/images"), help="where to write")
    args = ap.parse_args(argv)
    from PIL import Image

    from rio3d.dataset.root import Dataset
    from rio3d.render.raycast import Camera, render_scan

    bench = args.demo / "benchmark"
    run = bench / "run.json"
    if not run.is_file():
        print(f"{run}: not found; run 'make demo' first", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    method = "rio" if (bench / "rio" / "instances.json").is_file() else "fpfh"
    rows = json.loads((bench / method / "instances.json").read_text())
    best: dict[str, int] = {}
    for r in rows:
        best[r["rescan"]] = best.get(r["rescan"], 0) + (r["cause"] == "correct")
    pics = {p.stem.split("-", 1)[1]: p for p in (args.demo / "pictures").glob(f"{method}-*.png")}
    order = sorted(best, key=lambda rid: -best[rid])
    pick = next((pics[rid[:8]] for rid in order if rid[:8] in pics), None)
    if pick is None:
        print(f"{args.demo / 'pictures'}: no {method} picture", file=sys.stderr)
        return 1
    with Image.open(pick) as im:
        save_small(im.copy(), args.out / "readme-relocalization.jpg")
    ds = Dataset(json.loads(run.read_text())["config"]["root"])
    scan = ds.scan(ds.scenes[0].reference)
    save_small(render_scan(scan, Camera("perspective", 1200, 800), color_by="instance"),
               args.out / "readme-room.jpg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
