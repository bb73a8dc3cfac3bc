"""Wall objects: pictures and radiators (generator version 5).

Both are built like windows: the local origin lies on the wall (y = 0) with +y pointing into
the room. A picture's origin is the bottom centre of its frame (it is hung at a height); a
radiator's is on the floor below the middle of its back, since it is mounted above the floor
on brackets.
"""

from __future__ import annotations

import numpy as np

from rio3d.synth.furniture.base import (
    BLACK,
    FABRIC,
    METAL,
    PLANT,
    WHITE,
    WOOD,
    Builder,
    ObjectModel,
    pick_color,
    uniform,
)


def picture(rng: np.random.Generator) -> ObjectModel:
    """A framed picture: four frame bars around a recessed canvas, flat against the wall."""
    b = Builder()
    if rng.random() < 0.6:  # landscape
        w, h = uniform(rng, 0.4, 1.1), uniform(rng, 0.3, 0.75)
    else:
        w, h = uniform(rng, 0.3, 0.6), uniform(rng, 0.4, 0.9)
    bar, depth = uniform(rng, 0.02, 0.06), uniform(rng, 0.02, 0.04)
    frame = pick_color(rng, WOOD + BLACK + WHITE + METAL)
    b.box((-w / 2, 0, 0), (-w / 2 + bar, depth, h), frame, "frame")
    b.box((w / 2 - bar, 0, 0), (w / 2, depth, h), frame, "frame")
    b.box((-w / 2 + bar, 0, 0), (w / 2 - bar, depth, bar), frame, "frame")
    b.box((-w / 2 + bar, 0, h - bar), (w / 2 - bar, depth, h), frame, "frame")
    b.box((-w / 2 + bar, 0, bar), (w / 2 - bar, depth * 0.4, h - bar),
          pick_color(rng, FABRIC + PLANT + WHITE), "canvas")
    return ObjectModel("picture", "picture", b.parts, placement="wall_hung", mobility=0.0)


def radiator(rng: np.random.Generator) -> ObjectModel:
    """A panel radiator on two brackets, with vertical convector ribs on its front."""
    b = Builder()
    w, h = uniform(rng, 0.5, 1.4), uniform(rng, 0.35, 0.6)
    z0, d = uniform(rng, 0.1, 0.18), uniform(rng, 0.06, 0.1)
    c = pick_color(rng, WHITE)
    for sx in (-1, 1):
        x = sx * (w / 2 - 0.08)
        b.box((x - 0.02, 0, z0 + 0.05), (x + 0.02, 0.04, z0 + 0.09), METAL[1], "bracket")
    b.box((-w / 2, 0.04, z0), (w / 2, 0.06, z0 + h), c, "panel")
    n = max(4, int(w / uniform(rng, 0.05, 0.08)))
    for x in np.linspace(-w / 2 + 0.02, w / 2 - 0.02, n):
        b.box((x - 0.008, 0.06, z0 + 0.02), (x + 0.008, d, z0 + h - 0.02), c, "rib")
    b.box((-w / 2, 0.06, z0 + h - 0.015), (w / 2, d, z0 + h), c, "top grille")
    b.box((w / 2 - 0.05, d, z0 + h - 0.1), (w / 2 - 0.02, d + 0.03, z0 + h - 0.05), WHITE[1],
          "valve")
    return ObjectModel("radiator", "radiator", b.parts, placement="wall_hung", mobility=0.0)
