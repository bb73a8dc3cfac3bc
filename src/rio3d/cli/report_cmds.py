"""``rio3d report``: a run's results as one self-contained HTML page."""

from __future__ import annotations

import argparse
from pathlib import Path

from rio3d.cli.types import non_negative_int, positive_int


def cmd_report(args: argparse.Namespace) -> int:
    from rio3d.apps.report import ReportConfig, build_report

    out = build_report(ReportConfig(run=args.run, out=args.out, max_pairs=args.max_pairs,
                                    image_width=args.image_width))
    size = out.stat().st_size / 2 ** 20
    print(f"wrote {out} ({size:.1f} MiB)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="one self-contained HTML page of a run's results",
                       description="Write one HTML file (inline styles, a small sorting "
                                   "script, images embedded; nothing fetched from the "
                                   "network) with a run's settings, its tables beside the "
                                   "paper's, the failure causes, its plots, a picture per "
                                   "pair and a sortable table of every instance. RUN is a "
                                   "'rio3d benchmark' output folder, a 'rio3d match-eval' "
                                   "folder, a 'rio3d train' run folder, or a 'rio3d demo' "
                                   "output folder.")
    p.add_argument("run", type=Path, metavar="RUN", help="the run folder")
    p.add_argument("--out", type=Path, default=None,
                   help="the HTML file to write (default RUN/report.html)")
    p.add_argument("--max-pairs", type=non_negative_int, default=4,
                   help="pairs drawn per method when the run has no pictures of its own and "
                        "its dataset is at hand (default 4; 0: none)")
    p.add_argument("--image-width", type=positive_int, default=720,
                   help="pictures are scaled down to at most this width in pixels "
                        "(default 720)")
    p.set_defaults(func=cmd_report)
