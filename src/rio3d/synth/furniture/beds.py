"""Beds and sofas."""

from __future__ import annotations

import numpy as np

from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    BLACK,
    FABRIC,
    GREY,
    WHITE,
    WOOD,
    Builder,
    ObjectModel,
    SupportSurface,
    add_legs,
    pick_color,
    uniform,
)


def bed(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w = float(rng.choice([0.9, 1.2, 1.4, 1.6, 1.8])) + uniform(rng, 0, 0.05)
    L, fh = uniform(rng, 1.95, 2.1), uniform(rng, 0.25, 0.35)
    frame, sheet = pick_color(rng, WOOD + WHITE + GREY + BLACK), pick_color(rng, WHITE + FABRIC)
    add_legs(b, w / 2 - 0.05, L / 2 - 0.05, 0.1, 0.05, frame)
    b.box((-w / 2, -L / 2, 0.1), (w / 2, L / 2, fh), frame, "frame")
    mh = uniform(rng, 0.18, 0.25)
    b.add(P.superellipsoid((w / 2 - 0.02, L / 2 - 0.02, mh / 2), (0, 0, fh + mh / 2), 0.25, 0.12,
                           8, 40), sheet, "mattress")
    hb = uniform(rng, 0.9, 1.25)
    b.box((-w / 2 - 0.02, -L / 2 - 0.06, 0), (w / 2 + 0.02, -L / 2, hb), frame, "headboard")
    if rng.random() < 0.5:
        b.box((-w / 2 - 0.02, L / 2, 0), (w / 2 + 0.02, L / 2 + 0.05, fh + 0.15), frame,
              "footboard")
    top = fh + mh
    return ObjectModel("bed", "bed", b.parts, placement="wall", mobility=0.15,
                       supports=[SupportSurface(top, (-w / 2 + 0.1, -L / 2 + 0.1),
                                                (w / 2 - 0.1, L / 2 - 0.1), soft=True)])


def sofa(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d = uniform(rng, 1.5, 2.4), uniform(rng, 0.85, 1.0)
    fab, leg = pick_color(rng, FABRIC + GREY), pick_color(rng, WOOD + BLACK)
    base = uniform(rng, 0.06, 0.12)
    add_legs(b, w / 2 - 0.08, d / 2 - 0.08, base, 0.05, leg)
    sh, arm = uniform(rng, 0.4, 0.46), uniform(rng, 0.12, 0.22)
    b.box((-w / 2, -d / 2, base), (w / 2, d / 2, sh - 0.12), fab, "base")
    n = 2 if w < 1.9 else 3
    cw = (w - 2 * arm) / n
    for i in range(n):
        x = -w / 2 + arm + (i + 0.5) * cw
        b.add(P.superellipsoid((cw / 2 - 0.01, (d - 0.22) / 2, 0.07), (x, 0.11, sh - 0.06), 0.3,
                               0.15, 8, 28), fab, "seat cushion")
    ah = sh + uniform(rng, 0.12, 0.22)
    for sx in (-1, 1):
        b.box((sx * w / 2 - (arm if sx > 0 else 0), -d / 2, base),
              (sx * w / 2 + (arm if sx < 0 else 0), d / 2, ah), fab, "arm")
    b.box((-w / 2, -d / 2, base), (w / 2, -d / 2 + 0.2, uniform(rng, 0.8, 0.95)), fab, "back")
    return ObjectModel("sofa", "sofa", b.parts, placement="wall", mobility=0.4,
                       supports=[SupportSurface(sh, (-w / 2 + arm + 0.05, -d / 2 + 0.22),
                                                (w / 2 - arm - 0.05, d / 2 - 0.1), soft=True)])
