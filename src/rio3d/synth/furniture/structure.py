"""Soft furnishings (blankets, curtains) and structure (doors, frames, windows)."""

from __future__ import annotations

import numpy as np

from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    FABRIC,
    GREY,
    METAL,
    WHITE,
    WOOD,
    Builder,
    ObjectModel,
    pick_color,
    uniform,
)


def blanket(rng: np.random.Generator, width: float = 1.4, length: float = 1.0,
            phase: float | None = None) -> ObjectModel:
    """A folded blanket lying on a bed (its shape is redrawn when it changes)."""
    b = Builder()
    phase = rng.uniform(0, 2 * np.pi) if phase is None else phase
    g = P.wavy_panel(length, width, 0.03, rng.uniform(1, 3), phase, columns=24, rows=6)
    R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)  # panel lies flat: z -> y
    v, f = g
    v = v @ R.T
    v[:, 1] -= width / 2
    v[:, 2] += 0.03
    b.add((v, f), pick_color(rng, FABRIC + WHITE), "blanket")
    return ObjectModel("blanket", "blanket", b.parts, placement="bed_cover", mobility=0.0,
                       nonrigid=True)


def curtain(rng: np.random.Generator, width: float = 1.2, height: float = 2.2,
            phase: float | None = None) -> ObjectModel:
    b = Builder()
    phase = rng.uniform(0, 2 * np.pi) if phase is None else phase
    b.add(P.wavy_panel(width, height, uniform(rng, 0.03, 0.06), rng.uniform(3, 6), phase),
          pick_color(rng, FABRIC + WHITE), "curtain")
    return ObjectModel("curtain", "curtain", b.parts, placement="curtain", mobility=0.0,
                       nonrigid=True)


def door(rng: np.random.Generator, width: float = 0.85, height: float = 2.05) -> ObjectModel:
    """A door leaf whose local origin is its hinge on the floor; it opens about local z."""
    b = Builder()
    c = pick_color(rng, WHITE + WOOD)
    b.box((0, -0.02, 0.01), (width, 0.02, height), c, "leaf")
    hx = width - 0.08
    b.add(P.rod((hx, 0.02, 1.0), (hx, 0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, 0.08, 1.0), (hx - 0.12, 0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, -0.02, 1.0), (hx, -0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, -0.08, 1.0), (hx - 0.12, -0.08, 1.0), 0.01), METAL[0], "handle")
    return ObjectModel("door", "door", b.parts, placement="door", mobility=0.6)


def doorframe(rng: np.random.Generator, width: float = 0.85, height: float = 2.05
              ) -> ObjectModel:
    b = Builder()
    c = pick_color(rng, WHITE + WOOD)
    t, depth = 0.06, 0.04
    b.box((-t, 0, 0), (0, depth, height + t), c, "jamb")
    b.box((width, 0, 0), (width + t, depth, height + t), c, "jamb")
    b.box((0, 0, height), (width, depth, height + t), c, "head")
    return ObjectModel("doorframe", "doorframe", b.parts, placement="door", mobility=0.0)


def window(rng: np.random.Generator, width: float = 1.2, height: float = 1.3) -> ObjectModel:
    """A window on a wall: frame, mullion and sill (local origin: bottom centre, at the wall)."""
    b = Builder()
    c = pick_color(rng, WHITE + WOOD + GREY)
    t, depth = 0.06, 0.05
    b.box((-width / 2 - t, 0, 0), (-width / 2, depth, height), c, "frame")
    b.box((width / 2, 0, 0), (width / 2 + t, depth, height), c, "frame")
    b.box((-width / 2 - t, 0, height), (width / 2 + t, depth, height + t), c, "frame")
    b.box((-width / 2 - t, 0, -t), (width / 2 + t, depth, 0), c, "frame")
    b.box((-0.025, 0, 0), (0.025, depth * 0.8, height), c, "mullion")
    b.box((-width / 2 - t - 0.04, 0, -t - 0.03), (width / 2 + t + 0.04, 0.18, -t), c, "sill")
    b.add(P.box_from_bounds((-width / 2, 0, 0), (width / 2, 0.01, height)), (150, 170, 185),
          "glass", dropout=0.9)
    return ObjectModel("window", "window", b.parts, placement="window", mobility=0.0)
