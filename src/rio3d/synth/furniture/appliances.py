"""Appliances: refrigerator, toilet, sink, TV, washing machine."""

from __future__ import annotations

import numpy as np

from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    BLACK,
    GREY,
    METAL,
    WHITE,
    WOOD,
    Builder,
    ObjectModel,
    SupportSurface,
    pick_color,
    uniform,
)


def refrigerator(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.55, 0.7), uniform(rng, 0.6, 0.7), uniform(rng, 1.4, 1.9)
    c = pick_color(rng, WHITE + METAL + GREY)
    split = h * uniform(rng, 0.3, 0.4)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2 - 0.04, h), c, "body")
    b.box((-w / 2, d / 2 - 0.04, 0.02), (w / 2, d / 2, split - 0.01), c, "freezer door")
    b.box((-w / 2, d / 2 - 0.04, split + 0.01), (w / 2, d / 2, h), c, "door")
    hx = w / 2 - 0.06
    b.add(P.rod((hx, d / 2 + 0.03, split + 0.1), (hx, d / 2 + 0.03, split + 0.6), 0.012),
          METAL[1], "handle")
    b.add(P.rod((hx, d / 2 + 0.03, split - 0.35), (hx, d / 2 + 0.03, split - 0.1), 0.012),
          METAL[1], "handle")
    return ObjectModel("refrigerator", "refrigerator", b.parts, placement="wall", mobility=0.1)


def toilet(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    c = pick_color(rng, WHITE)
    b.add(P.superellipsoid((0.16, 0.2, 0.2), (0, 0.05, 0.2), 0.8, 0.8, 10, 28), c, "base")
    b.add(P.superellipsoid((0.19, 0.25, 0.04), (0, 0.08, 0.4), 0.5, 0.9, 6, 28), c, "seat")
    b.box((-0.2, -0.32, 0.38), (0.2, -0.15, 0.8), c, "tank")
    return ObjectModel("toilet", "toilet", b.parts, placement="wall", mobility=0.02)


def sink(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.5, 0.9), uniform(rng, 0.42, 0.5), uniform(rng, 0.8, 0.88)
    body = pick_color(rng, WHITE + WOOD + GREY)
    b.box((-w / 2, -d / 2, 0.05), (w / 2, d / 2, h - 0.12), body, "vanity")
    b.box((-w / 2 + 0.02, -d / 2 + 0.02, 0), (w / 2 - 0.02, d / 2 - 0.04, 0.05), GREY[1], "plinth")
    b.add(P.superellipsoid((w / 2, d / 2, 0.08), (0, 0, h - 0.08), 0.3, 0.3, 8, 32), WHITE[0],
          "basin")
    b.add(P.rod((0, -d / 2 + 0.06, h), (0, -d / 2 + 0.06, h + 0.2), 0.015), METAL[0], "faucet")
    b.add(P.rod((0, -d / 2 + 0.06, h + 0.2), (0, -d / 2 + 0.2, h + 0.18), 0.012), METAL[0], "spout")
    return ObjectModel("sink", "sink", b.parts, placement="wall", mobility=0.02)


def tv(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w = uniform(rng, 0.7, 1.3)
    hgt = w * 9 / 16
    b.box((-0.12, -0.1, 0), (0.12, 0.1, 0.02), BLACK[0], "foot")
    b.box((-0.03, -0.03, 0.02), (0.03, 0.0, 0.1), BLACK[0], "neck")
    b.box((-w / 2, -0.04, 0.08), (w / 2, 0.0, 0.08 + hgt), BLACK[1], "frame")
    b.add(P.box_from_bounds((-w / 2 + 0.015, 0.0, 0.095), (w / 2 - 0.015, 0.004, 0.065 + hgt)),
          (18, 18, 22), "screen", dropout=0.6)
    return ObjectModel("tv", "tv", b.parts, placement="surface", mobility=0.4)


def washing_machine(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.58, 0.62), uniform(rng, 0.55, 0.62), uniform(rng, 0.82, 0.88)
    c = pick_color(rng, WHITE)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), c, "body")
    door = P.cylinder(0.17, 0.03, (0, 0, 0), 40)
    Rx = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    b.add(P.transform_geometry(door, Rx.T, (0, d / 2, h * 0.45)), GREY[2], "door")
    b.box((-w / 2 + 0.03, d / 2, h - 0.1), (w / 2 - 0.03, d / 2 + 0.01, h - 0.03), GREY[0],
          "panel")
    return ObjectModel("washing_machine", "drying machine", b.parts, placement="wall",
                       mobility=0.1, supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05),
                                                              (w / 2 - 0.05, d / 2 - 0.05))])


def microwave(rng: np.random.Generator) -> ObjectModel:
    """A microwave: a body, a glass door on the left and a control panel on the right."""
    b = Builder()
    w, d, h = uniform(rng, 0.44, 0.55), uniform(rng, 0.32, 0.4), uniform(rng, 0.26, 0.32)
    c = pick_color(rng, WHITE + METAL + BLACK)
    b.box((-w / 2, -d / 2, 0.01), (w / 2, d / 2, h), c, "body")
    for sx in (-1, 1):
        b.box((sx * (w / 2 - 0.04) - 0.02, -d / 2 + 0.03, 0), (sx * (w / 2 - 0.04) + 0.02,
                                                               d / 2 - 0.03, 0.01), BLACK[0],
              "foot")
    panel = w * uniform(rng, 0.22, 0.3)
    b.box((-w / 2 + 0.01, d / 2, 0.02), (w / 2 - panel, d / 2 + 0.02, h - 0.02), c, "door")
    b.add(P.box_from_bounds((-w / 2 + 0.05, d / 2 + 0.02, 0.06),
                            (w / 2 - panel - 0.05, d / 2 + 0.022, h - 0.06)), (25, 25, 30),
          "glass", dropout=0.6)
    b.box((w / 2 - panel + 0.01, d / 2, 0.02), (w / 2 - 0.01, d / 2 + 0.012, h - 0.02),
          BLACK[1], "panel")
    return ObjectModel("microwave", "microwave", b.parts, placement="surface", mobility=0.3)


def kettle(rng: np.random.Generator) -> ObjectModel:
    """An electric kettle on its base, with a handle at the back and a spout at the front."""
    b = Builder()
    r, h = uniform(rng, 0.075, 0.1), uniform(rng, 0.18, 0.25)
    c = pick_color(rng, WHITE + METAL + BLACK)
    b.add(P.cylinder(r * 1.05, 0.02, (0, 0, 0), 32), BLACK[0], "base")
    b.add(P.frustum(r, r * 0.8, h, (0, 0, 0.02), 32), c, "body")
    b.add(P.rod((0, -r * 0.85, 0.06), (0, -r - 0.05, 0.07), 0.012), c, "handle")
    b.add(P.rod((0, -r - 0.05, 0.07), (0, -r - 0.05, h - 0.02), 0.012), c, "handle")
    b.add(P.rod((0, -r - 0.05, h - 0.02), (0, -r * 0.75, h), 0.012), c, "handle")
    b.add(P.rod((0, r * 0.75, h - 0.04), (0, r + 0.04, h + 0.01), 0.015), c, "spout")
    return ObjectModel("kettle", "kettle", b.parts, placement="surface", mobility=1.5,
                       tippable=True)
