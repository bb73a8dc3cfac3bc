"""``rio3d benchmark`` with the rescans' colours shifted, as a real rescan's are.

The generator's scans of one room share their colours up to shading and sensor noise: the
same light, no auto-exposure, no white balance. Real rescans differ by both. This runs the
benchmark with every rescan's vertex colours multiplied by a per-rescan exposure (a factor
drawn from ``--exposure``, either way) and a per-channel white-balance gain (each channel
within ``--balance`` of 1), drawn from the rescan's id and ``--seed``, so that the
colour steps of the pose stage (``--match-color``, ``--verify-color``) can be measured
against colours that do not agree by construction. Reference scans keep their colours.

A global shift is what the pose stage's grey-world balance undoes (but for clipping), so it
checks that step more than it imitates real light. ``--local F`` adds what the balance cannot
undo: light that varies across the room, a brightness factor up to ``F`` either way along a
wave of ``--period`` metres in a direction drawn per rescan, each channel's wave a little
out of phase with the others' (so that the white balance varies from place to place too).

    python benchmarks/color_shift.py --exposure 1.3 --balance 0.1 -- \\
        data/dev10-v5 --split all --methods fpfh --out runs/dev10-shifted --match-color 10

Everything after ``--`` is passed to ``rio3d benchmark``.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from functools import cached_property

import numpy as np


def shift(colors: np.ndarray, scan_id: str, exposure: float, balance: float, seed: int,
          points: np.ndarray | None = None, local: float = 1.0, period: float = 3.0
          ) -> np.ndarray:
    """``colors`` (uint8 or [0, 1]) as [0, 1] floats, scaled by the scan's exposure and
    white balance (both drawn from the scan id and the seed), and, with ``points`` and
    ``local`` above 1, by light that varies across the room (see the module docstring)."""
    h = int(hashlib.sha256(f"{seed}:{scan_id}".encode()).hexdigest()[:12], 16)
    rng = np.random.default_rng(h)
    c = np.asarray(colors, np.float64)
    if np.asarray(colors).dtype == np.uint8:
        c = c / 255.0
    gain = np.exp(rng.uniform(-np.log(exposure), np.log(exposure)))
    channels = rng.uniform(1 - balance, 1 + balance, 3)
    out = c * gain * channels
    if points is not None and local > 1:
        a = rng.uniform(0, 2 * np.pi)
        phase = rng.uniform(0, 2 * np.pi) + np.array([0.0, 0.15, 0.3])
        x = np.asarray(points, np.float64)[:, :2] @ np.array([np.cos(a), np.sin(a)])
        out = out * np.exp(np.log(local) * np.sin(2 * np.pi * x[:, None] / period + phase))
    return np.clip(out, 0, 1)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    own, rest = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv \
        else (argv, [])
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exposure", type=float, default=1.3,
                    help="largest exposure factor, either way (default 1.3)")
    ap.add_argument("--balance", type=float, default=0.1,
                    help="largest white-balance change per channel (default 0.1)")
    ap.add_argument("--local", type=float, default=1.0,
                    help="largest factor of the light varying across the room, either way "
                         "(default 1: none)")
    ap.add_argument("--period", type=float, default=3.0,
                    help="wavelength of that variation in metres (default 3)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the shifts (default 0)")
    args = ap.parse_args(own)

    from rio3d.cli.main import main as rio3d_main
    from rio3d.dataset.scan import Scan

    base = Scan.vertex_colors.func
    refs: set[str] = set()

    def shifted(self: Scan):
        c = base(self)
        if c is None or self.scan_id in refs:
            return c
        return shift(c, self.scan_id, args.exposure, args.balance, args.seed,
                     self.mesh.vertices, args.local, args.period)

    Scan.vertex_colors = cached_property(shifted)
    Scan.vertex_colors.__set_name__(Scan, "vertex_colors")
    from rio3d.dataset.root import Dataset

    root = next(a for a in rest if not a.startswith("-"))
    refs.update(sc.reference for sc in Dataset(root).scenes_in("all"))
    return rio3d_main(["benchmark", *rest])


if __name__ == "__main__":
    sys.exit(main())
