"""Cushions: pillows, cushions, bean bags, ottomans."""

from __future__ import annotations

import numpy as np

from rio3d.geometry.symmetry import Symmetry
from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    FABRIC,
    GREY,
    WHITE,
    Builder,
    ObjectModel,
    pick_color,
    uniform,
)


def pillow(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    rx, ry = uniform(rng, 0.3, 0.4), uniform(rng, 0.18, 0.25)
    rz = uniform(rng, 0.05, 0.08)
    b.add(P.superellipsoid((rx, ry, rz), (0, 0, rz), 0.55, 0.35, 10, 32),
          pick_color(rng, WHITE + FABRIC), "pillow")
    return ObjectModel("pillow", "pillow", b.parts, Symmetry.C2, placement="soft", mobility=1.2,
                       tippable=True)


def cushion(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, rz = uniform(rng, 0.18, 0.25), uniform(rng, 0.05, 0.08)
    b.add(P.superellipsoid((r, r, rz), (0, 0, rz), 0.55, 0.35, 10, 32), pick_color(rng, FABRIC),
          "cushion")
    return ObjectModel("cushion", "cushion", b.parts, Symmetry.C4, placement="soft", mobility=1.2,
                       tippable=True)


def bean_bag(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, h = uniform(rng, 0.35, 0.45), uniform(rng, 0.5, 0.7)
    b.add(P.superellipsoid((r, r, h / 2), (0, 0, h / 2), 0.8, 1.0, 14, 48), pick_color(rng, FABRIC),
          "bag")
    return ObjectModel("bean_bag", "bean bag", b.parts, Symmetry.CINF, mobility=1.0)


def ottoman(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    h = uniform(rng, 0.35, 0.45)
    c = pick_color(rng, FABRIC + GREY)
    if rng.random() < 0.5:
        a = uniform(rng, 0.4, 0.6)
        b.add(P.superellipsoid((a / 2, a / 2, h / 2), (0, 0, h / 2), 0.25, 0.15, 8, 32), c,
              "body")
        sym = Symmetry.C4
    else:
        r = uniform(rng, 0.22, 0.32)
        b.add(P.superellipsoid((r, r, h / 2), (0, 0, h / 2), 0.25, 1.0, 8, 48), c, "body")
        sym = Symmetry.CINF
    return ObjectModel("ottoman", "ottoman", b.parts, sym, mobility=1.2)


def clothes(rng: np.random.Generator) -> ObjectModel:
    """A heap of clothes: a few flattened, overlapping folds (non-rigid: a rescan draws a new
    heap in the same place)."""
    b = Builder()
    n = int(rng.integers(2, 6))
    spread = uniform(rng, 0.15, 0.3)
    for _ in range(n):
        rx, ry = uniform(rng, 0.12, 0.3), uniform(rng, 0.1, 0.22)
        rz = uniform(rng, 0.015, 0.05)
        cx, cy = rng.uniform(-spread, spread, 2) * 0.6
        g = P.superellipsoid((rx, ry, rz), (0.0, 0.0, rz), uniform(rng, 0.4, 0.9),
                             uniform(rng, 0.5, 1.0), 6, 20)
        a = rng.uniform(0, 2 * np.pi)
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        b.add(P.transform_geometry(g, R, (cx, cy, rng.uniform(0, 0.04))),
              pick_color(rng, FABRIC + WHITE + GREY), "cloth")
    z0 = min(float(p.vertices[:, 2].min()) for p in b.parts)
    for p in b.parts:  # the lowest fold rests on the floor (or the bed)
        p.vertices[:, 2] -= z0
    return ObjectModel("clothes", "clothes", b.parts, placement="soft", mobility=0.0,
                       nonrigid=True)
