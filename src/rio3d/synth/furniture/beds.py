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


def sofa_loose(rng: np.random.Generator) -> ObjectModel:
    """A sofa with loose cushions: a frame on tall legs, thin arms, and separate seat and back
    cushions, one of each per seat."""
    b = Builder()
    w, d = uniform(rng, 1.4, 2.3), uniform(rng, 0.8, 0.95)
    fab, leg = pick_color(rng, FABRIC + GREY), pick_color(rng, WOOD + BLACK)
    cushion_c = fab if rng.random() < 0.7 else pick_color(rng, FABRIC + GREY)
    base = uniform(rng, 0.14, 0.2)
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (w / 2 - 0.07), sy * (d / 2 - 0.07)
            b.add(P.frustum(0.022, 0.016, base, (x, y, 0), 12), leg, "leg")
    arm = uniform(rng, 0.07, 0.12)
    frame_top = base + uniform(rng, 0.12, 0.16)
    b.box((-w / 2, -d / 2, base), (w / 2, d / 2, frame_top), fab, "frame")
    back_h = uniform(rng, 0.72, 0.85)
    b.box((-w / 2, -d / 2, frame_top), (w / 2, -d / 2 + 0.1, back_h - 0.15), fab, "back frame")
    ah = frame_top + uniform(rng, 0.15, 0.22)
    for sx in (-1, 1):
        b.box((sx * w / 2 - (arm if sx > 0 else 0), -d / 2, frame_top),
              (sx * w / 2 + (arm if sx < 0 else 0), d / 2, ah), fab, "arm")
    n = 2 if w < 1.8 else 3
    cw = (w - 2 * arm) / n
    seat_t = uniform(rng, 0.1, 0.14)
    for i in range(n):
        x = -w / 2 + arm + (i + 0.5) * cw
        b.add(P.superellipsoid((cw / 2 - 0.008, (d - 0.22) / 2, seat_t / 2),
                               (x, 0.05, frame_top + seat_t / 2), 0.25, 0.2, 6, 24), cushion_c,
              "seat cushion")
        b.add(P.superellipsoid((cw / 2 - 0.01, 0.08, (back_h - frame_top - seat_t) / 2),
                               (x, -d / 2 + 0.18, (back_h + frame_top + seat_t) / 2), 0.35, 0.3,
                               6, 24), cushion_c, "back cushion")
    sh = frame_top + seat_t
    return ObjectModel("sofa_loose", "sofa", b.parts, placement="wall", mobility=0.4,
                       supports=[SupportSurface(sh, (-w / 2 + arm + 0.05, -d / 2 + 0.3),
                                                (w / 2 - arm - 0.05, d / 2 - 0.1), soft=True)])
