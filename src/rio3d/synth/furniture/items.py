"""Items: boxes, bins, lamps, plants, bags, suitcases, laptops, books, monitors, vases, shoes,
baskets."""

from __future__ import annotations

import numpy as np

from rio3d.geometry.symmetry import Symmetry
from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    BLACK,
    FABRIC,
    GREY,
    METAL,
    PLANT,
    POT,
    WHITE,
    Builder,
    ObjectModel,
    pick_color,
    uniform,
)


def box_item(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    if rng.random() < 0.25:
        a = uniform(rng, 0.2, 0.5)
        w = d = a
        sym = Symmetry.C4
    else:
        w, d = sorted((uniform(rng, 0.2, 0.6), uniform(rng, 0.15, 0.45)), reverse=True)
        if w - d < 0.05:
            w += 0.08
        sym = Symmetry.C2
    h = uniform(rng, 0.12, 0.45)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h),
          pick_color(rng, [(185, 150, 105), (160, 125, 85)] + WHITE + FABRIC), "box")
    return ObjectModel("box", "box", b.parts, sym, placement="floor", mobility=1.2, tippable=True)


def trash_can(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, h = uniform(rng, 0.12, 0.2), uniform(rng, 0.3, 0.6)
    c = pick_color(rng, GREY + BLACK + WHITE + METAL)
    b.add(P.frustum(r * 0.85, r, h, (0, 0, 0), 48, cap_bottom=True, cap_top=False), c, "can")
    b.add(P.frustum(r * 0.8, r * 0.95, h - 0.02, (0, 0, 0.02), 48, cap_bottom=True,
                    cap_top=False), c, "inside")
    return ObjectModel("trash_can", "trash can", b.parts, Symmetry.CINF, mobility=0.8,
                       tippable=True)


def floor_lamp(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    h = uniform(rng, 1.4, 1.75)
    c, shade = pick_color(rng, METAL + BLACK), pick_color(rng, WHITE + FABRIC)
    b.add(P.cylinder(uniform(rng, 0.12, 0.18), 0.03, (0, 0, 0), 48), c, "base")
    b.add(P.cylinder(0.015, h - 0.25, (0, 0, 0.03), 16), c, "pole")
    rb = uniform(rng, 0.18, 0.25)
    b.add(P.frustum(rb, rb * uniform(rng, 0.5, 0.8), 0.28, (0, 0, h - 0.28), 48, False, False),
          shade, "shade")
    return ObjectModel("floor_lamp", "lamp", b.parts, Symmetry.CINF, mobility=0.7, tippable=True)


def table_lamp(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    h = uniform(rng, 0.35, 0.55)
    c, shade = pick_color(rng, METAL + BLACK + WHITE), pick_color(rng, WHITE + FABRIC)
    b.add(P.frustum(0.08, 0.06, 0.04, (0, 0, 0), 40), c, "base")
    b.add(P.cylinder(0.012, h - 0.18, (0, 0, 0.04), 12), c, "stem")
    b.add(P.frustum(0.14, 0.09, 0.18, (0, 0, h - 0.18), 40, False, False), shade, "shade")
    return ObjectModel("table_lamp", "table lamp", b.parts, Symmetry.CINF, placement="surface",
                       mobility=0.6)


def plant(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    big = rng.random() < 0.5
    r = uniform(rng, 0.15, 0.25) if big else uniform(rng, 0.06, 0.1)
    ph = r * uniform(rng, 1.0, 1.5)
    b.add(P.frustum(r * 0.75, r, ph, (0, 0, 0), 40, True, True), pick_color(rng, POT), "pot")
    leaf = pick_color(rng, PLANT)
    n = int(rng.integers(4, 9))
    spread = r * (2.0 if big else 1.5)
    height = ph + (r * uniform(rng, 2.5, 6.0))
    for _ in range(n):
        a, rr = rng.uniform(0, 2 * np.pi), rng.uniform(0, spread * 0.6)
        z = rng.uniform(ph + 0.05, height)
        s = spread * rng.uniform(0.25, 0.45)
        b.add(P.superellipsoid((s, s * rng.uniform(0.6, 1.0), s * 0.6),
                               (rr * np.cos(a), rr * np.sin(a), z), 1.0, 1.0, 6, 12), leaf, "leaf")
    b.add(P.cylinder(0.012, height - ph, (0, 0, ph), 8), (80, 60, 40), "stem")
    return ObjectModel("plant", "plant", b.parts, placement="floor" if big else "surface",
                       mobility=1.0)


def bag(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.3, 0.5), uniform(rng, 0.12, 0.2), uniform(rng, 0.25, 0.4)
    c = pick_color(rng, FABRIC + BLACK)
    b.add(P.superellipsoid((w / 2, d / 2, h / 2), (0, 0, h / 2), 0.35, 0.4, 8, 24), c, "body")
    b.add(P.rod((-w / 4, 0, h * 0.95), (0, 0, h * 1.3), 0.012), c, "handle")
    b.add(P.rod((0, 0, h * 1.3), (w / 4, 0, h * 0.95), 0.012), c, "handle")
    b.add(P.superellipsoid((w / 4, 0.03, h / 5), (w / 6, d / 2, h * 0.4), 0.5, 0.5, 6, 16),
          pick_color(rng, FABRIC + BLACK), "pocket")
    return ObjectModel("bag", "bag", b.parts, mobility=3.0, tippable=True)


def backpack(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.28, 0.36), uniform(rng, 0.15, 0.22), uniform(rng, 0.38, 0.5)
    c = pick_color(rng, FABRIC + BLACK)
    b.add(P.superellipsoid((w / 2, d / 2, h / 2), (0, 0, h / 2), 0.45, 0.4, 8, 24), c, "body")
    b.add(P.superellipsoid((w / 2.6, 0.05, h / 5), (0, d / 2, h / 3), 0.5, 0.5, 6, 16), c,
          "pocket")
    return ObjectModel("backpack", "backpack", b.parts, mobility=3.0, tippable=True)


def suitcase(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.4, 0.55), uniform(rng, 0.22, 0.3), uniform(rng, 0.55, 0.75)
    c = pick_color(rng, FABRIC + BLACK + GREY)
    b.box((-w / 2, -d / 2, 0.05), (w / 2, d / 2, h), c, "shell")
    b.add(P.rod((-0.1, 0, h), (-0.1, 0, h + 0.08), 0.01), BLACK[0], "handle")
    b.add(P.rod((0.1, 0, h), (0.1, 0, h + 0.08), 0.01), BLACK[0], "handle")
    b.add(P.rod((-0.1, 0, h + 0.08), (0.1, 0, h + 0.08), 0.012), BLACK[0], "handle")
    for sx in (-1, 1):
        b.add(P.cylinder(0.025, 0.05, (sx * (w / 2 - 0.05), -d / 2 + 0.05, 0), 12), BLACK[0],
              "wheel")
    return ObjectModel("suitcase", "suitcase", b.parts, mobility=2.5, tippable=True)


def laptop(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d = uniform(rng, 0.3, 0.38), uniform(rng, 0.2, 0.26)
    c = pick_color(rng, METAL + BLACK)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.02), c, "base")
    a = np.radians(uniform(rng, 95, 120))
    lid = P.box_from_bounds((-w / 2, 0, 0), (w / 2, d, 0.008))
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    b.add(P.transform_geometry(lid, R, (0, -d / 2, 0.02)), c, "lid")
    return ObjectModel("laptop", "laptop", b.parts, placement="surface", mobility=3.0)


def book_stack(rng: np.random.Generator) -> ObjectModel:
    """Two to five books lying on one another, each a little turned and shifted."""
    b = Builder()
    z = 0.0
    w0, d0 = uniform(rng, 0.17, 0.28), uniform(rng, 0.12, 0.2)
    for i in range(int(rng.integers(2, 6))):
        w, d, t = w0 * uniform(rng, 0.8, 1.1), d0 * uniform(rng, 0.8, 1.1), uniform(rng, 0.02,
                                                                                  0.05)
        box = P.box_from_bounds((-w / 2, -d / 2, 0), (w / 2, d / 2, t))
        yaw = np.radians(uniform(rng, -12, 12)) + (0.3 if i == 0 else 0.0)
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        off = (uniform(rng, -0.02, 0.02) + (0.03 if i == 0 else 0.0), uniform(rng, -0.02, 0.02),
               z)
        b.add(P.transform_geometry(box, R, off), pick_color(rng, FABRIC + WHITE + BLACK),
              "book")
        z += t
    return ObjectModel("book_stack", "book", b.parts, placement="surface", mobility=2.5)


def monitor(rng: np.random.Generator) -> ObjectModel:
    """A flat screen on a foot and a neck."""
    b = Builder()
    w, h = uniform(rng, 0.45, 0.65), uniform(rng, 0.28, 0.4)
    c = pick_color(rng, BLACK + GREY)
    b.box((-0.1, -0.09, 0), (0.1, 0.07, 0.015), c, "foot")
    b.box((-0.025, -0.03, 0.015), (0.025, -0.005, 0.12), c, "neck")
    b.box((-w / 2, -0.005, 0.1), (w / 2, 0.02, 0.1 + h), c, "screen")
    b.add(P.box_from_bounds((-w / 2 + 0.01, 0.02, 0.11), (w / 2 - 0.01, 0.022, 0.09 + h)),
          (25, 25, 30), "glass", dropout=0.7)
    return ObjectModel("monitor", "monitor", b.parts, placement="surface", mobility=1.5)


def vase(rng: np.random.Generator) -> ObjectModel:
    """A turned vase: wider in the middle, open at the top."""
    b = Builder()
    r, h = uniform(rng, 0.06, 0.1), uniform(rng, 0.2, 0.35)
    c = pick_color(rng, POT + WHITE)
    b.add(P.frustum(r * 0.7, r, h * 0.5, (0, 0, 0), 32, True, False), c, "body")
    b.add(P.frustum(r, r * 0.6, h * 0.5, (0, 0, h * 0.5), 32, False, False), c, "neck")
    return ObjectModel("vase", "vase", b.parts, Symmetry.CINF, placement="surface",
                       mobility=1.5, tippable=True)


def shoes(rng: np.random.Generator) -> ObjectModel:
    """A pair of shoes side by side, toes a little apart."""
    b = Builder()
    L, w, h = uniform(rng, 0.26, 0.32), uniform(rng, 0.09, 0.11), uniform(rng, 0.08, 0.12)
    c = pick_color(rng, BLACK + FABRIC + WHITE)
    for sx, yaw in ((-1, np.radians(uniform(rng, 2, 8))), (1, -np.radians(uniform(rng, 10, 16)))):
        body = P.superellipsoid((w / 2, L / 2, h / 2), (0, 0, h / 2), 0.4, 0.6, 8, 20)
        heel = P.box_from_bounds((-w / 2, -L / 2, 0), (w / 2, -L / 4, h * 1.3))
        cz, sz = np.cos(yaw), np.sin(yaw)
        R = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1.0]])
        off = (sx * (w * 0.65 + 0.01), 0.0, 0.0)
        b.add(P.transform_geometry(body, R, off), c, "shoe")
        b.add(P.transform_geometry(heel, R, off), c, "heel")
    return ObjectModel("shoes", "shoe", b.parts, placement="floor", mobility=3.0)


def basket(rng: np.random.Generator) -> ObjectModel:
    """An open rectangular basket: a floor and four walls."""
    b = Builder()
    w, d = sorted((uniform(rng, 0.3, 0.5), uniform(rng, 0.22, 0.35)), reverse=True)
    if w - d < 0.06:
        w += 0.08
    h, t = uniform(rng, 0.2, 0.32), 0.012
    c = pick_color(rng, [(190, 150, 100), (205, 175, 135)] + FABRIC)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, t), c, "bottom")
    for sx in (-1, 1):
        b.box((sx * w / 2 - t / 2, -d / 2, 0), (sx * w / 2 + t / 2, d / 2, h), c, "side")
    for sy in (-1, 1):
        b.box((-w / 2, sy * d / 2 - t / 2, 0), (w / 2, sy * d / 2 + t / 2, h), c, "side")
    return ObjectModel("basket", "basket", b.parts, Symmetry.C2, placement="floor",
                       mobility=1.5, tippable=True)


def box_lidded(rng: np.random.Generator) -> ObjectModel:
    """A storage box with a lid that overhangs it a little (C2, or C4 when square)."""
    b = Builder()
    if rng.random() < 0.25:
        w = d = uniform(rng, 0.25, 0.45)
        sym = Symmetry.C4
    else:
        w, d = sorted((uniform(rng, 0.25, 0.6), uniform(rng, 0.18, 0.4)), reverse=True)
        if w - d < 0.06:
            w += 0.08
        sym = Symmetry.C2
    h, lid = uniform(rng, 0.15, 0.4), uniform(rng, 0.03, 0.06)
    o = uniform(rng, 0.008, 0.02)
    body = pick_color(rng, WHITE + GREY + FABRIC + [(185, 150, 105)])
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h - lid * 0.6), body, "box")
    lid_c = body if rng.random() < 0.6 else pick_color(rng, WHITE + GREY + FABRIC)
    b.box((-w / 2 - o, -d / 2 - o, h - lid), (w / 2 + o, d / 2 + o, h), lid_c, "lid")
    return ObjectModel("box_lidded", "box", b.parts, sym, placement="floor", mobility=1.2,
                       tippable=True)


def trash_bin(rng: np.random.Generator) -> ObjectModel:
    """A rectangular pedal bin: a body, a lid with its hinge at the back, a pedal in front."""
    b = Builder()
    w, d = uniform(rng, 0.25, 0.35), uniform(rng, 0.2, 0.26)
    h = uniform(rng, 0.3, 0.6)
    c = pick_color(rng, METAL + WHITE + BLACK + GREY)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h - 0.03), c, "body")
    b.box((-w / 2 - 0.005, -d / 2 - 0.005, h - 0.03), (w / 2 + 0.005, d / 2 + 0.005, h),
          pick_color(rng, METAL + BLACK), "lid")
    b.box((-w / 2 + 0.04, -d / 2 - 0.025, h - 0.05), (w / 2 - 0.04, -d / 2, h - 0.02),
          BLACK[0], "hinge")
    b.box((-0.05, d / 2, 0.01), (0.05, d / 2 + 0.07, 0.03), BLACK[0], "pedal")
    return ObjectModel("trash_bin", "trash can", b.parts, mobility=0.8, tippable=True)
