"""Seating: chairs, armchairs, stools and benches."""

from __future__ import annotations

import numpy as np

from rio3d.geometry.symmetry import Symmetry
from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    BLACK,
    FABRIC,
    GREY,
    METAL,
    WHITE,
    WOOD,
    Builder,
    ObjectModel,
    SupportSurface,
    add_legs,
    pick_color,
    uniform,
)


def chair(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, sh = uniform(rng, 0.40, 0.50), uniform(rng, 0.40, 0.50), uniform(rng, 0.43, 0.48)
    wood, seat = pick_color(rng, WOOD + BLACK + WHITE), pick_color(rng, FABRIC + WOOD)
    t = uniform(rng, 0.03, 0.045)
    add_legs(b, w / 2 - t, d / 2 - t, sh - 0.04, t, wood, round_legs=rng.random() < 0.4)
    b.box((-w / 2, -d / 2, sh - 0.04), (w / 2, d / 2, sh), seat, "seat")
    bh = uniform(rng, 0.78, 0.95)
    for sx in (-1, 1):
        b.box((sx * (w / 2 - t) - t / 2, -d / 2, sh), (sx * (w / 2 - t) + t / 2, -d / 2 + t, bh),
              wood, "post")
    b.box((-w / 2 + t, -d / 2, bh - uniform(rng, 0.15, 0.25)), (w / 2 - t, -d / 2 + 0.025, bh),
          wood, "backrest")
    return ObjectModel("chair", "chair", b.parts, tippable=True, mobility=4.0)


def dining_chair(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, sh = uniform(rng, 0.42, 0.48), uniform(rng, 0.44, 0.52), uniform(rng, 0.44, 0.47)
    wood, seat = pick_color(rng, WOOD), pick_color(rng, FABRIC + WOOD)
    t = 0.035
    add_legs(b, w / 2 - t, d / 2 - t, sh - 0.05, t, wood)
    b.box((-w / 2, -d / 2, sh - 0.05), (w / 2, d / 2, sh), seat, "seat")
    bh = uniform(rng, 0.85, 1.0)
    for sx in (-1, 1):
        b.box((sx * (w / 2 - t) - t / 2, -d / 2, sh), (sx * (w / 2 - t) + t / 2, -d / 2 + t, bh),
              wood, "post")
    b.box((-w / 2 + t, -d / 2, bh - 0.08), (w / 2 - t, -d / 2 + 0.025, bh), wood, "top rail")
    n = int(rng.integers(2, 5))
    xs = np.linspace(-w / 2 + 2 * t, w / 2 - 2 * t, n + 2)[1:-1]
    for x in xs:
        b.box((x - 0.015, -d / 2 + 0.005, sh), (x + 0.015, -d / 2 + 0.02, bh - 0.08), wood, "slat")
    return ObjectModel("dining_chair", "dining chair", b.parts, tippable=True, mobility=4.0)


def office_chair(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    metal, seat = pick_color(rng, BLACK + METAL), pick_color(rng, BLACK + FABRIC + GREY)
    r = uniform(rng, 0.28, 0.33)
    for k in range(5):
        a = 2 * np.pi * k / 5 + np.pi / 2
        tip = (r * np.cos(a), r * np.sin(a), 0.07)
        b.add(P.rod((0, 0, 0.09), tip, 0.018, 8), metal, "star")
        b.add(P.superellipsoid((0.03, 0.03, 0.03), (tip[0], tip[1], 0.03), rings=6,
                               segments=8), BLACK[0], "caster")
    sh = uniform(rng, 0.44, 0.52)
    b.add(P.cylinder(0.03, sh - 0.12, (0, 0, 0.08), 12), metal, "column")
    sw, sd = uniform(rng, 0.46, 0.52), uniform(rng, 0.44, 0.5)
    b.add(P.superellipsoid((sw / 2, sd / 2, 0.045), (0, 0.02, sh - 0.02), 0.5, 0.25, 8, 24), seat,
          "seat")
    b.box((-0.03, -sd / 2 - 0.02, sh), (0.03, -sd / 2 + 0.02, sh + 0.2), metal, "back bar")
    bh = uniform(rng, 0.45, 0.6)
    b.add(P.superellipsoid((sw / 2 - 0.02, 0.04, bh / 2), (0, -sd / 2 - 0.02, sh + 0.12 + bh / 2),
                           0.4, 0.3, 10, 24), seat, "back")
    if rng.random() < 0.6:
        for sx in (-1, 1):
            b.box((sx * sw / 2 - 0.03, -0.12, sh + 0.18), (sx * sw / 2 + 0.03, 0.15, sh + 0.21),
                  BLACK[0], "arm")
            b.box((sx * sw / 2 - 0.015, -0.02, sh), (sx * sw / 2 + 0.015, 0.01, sh + 0.18),
                  metal, "arm post")
    return ObjectModel("office_chair", "chair", b.parts, tippable=True, mobility=5.0)


def armchair(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d = uniform(rng, 0.7, 0.95), uniform(rng, 0.75, 0.9)
    fab, leg = pick_color(rng, FABRIC + GREY), pick_color(rng, WOOD + BLACK)
    base = uniform(rng, 0.08, 0.14)
    add_legs(b, w / 2 - 0.06, d / 2 - 0.06, base, 0.04, leg)
    sh = uniform(rng, 0.38, 0.45)
    arm = uniform(rng, 0.1, 0.18)
    b.box((-w / 2, -d / 2, base), (w / 2, d / 2, sh - 0.1), fab, "base")
    b.add(P.superellipsoid((w / 2 - arm, d / 2 - 0.12, 0.06), (0, 0.06, sh - 0.05), 0.3, 0.2, 8,
                           24), fab, "seat cushion")
    ah = sh + uniform(rng, 0.15, 0.25)
    for sx in (-1, 1):
        b.box((sx * w / 2 - (arm if sx > 0 else 0), -d / 2, base),
              (sx * w / 2 + (arm if sx < 0 else 0), d / 2, ah), fab, "arm")
    b.box((-w / 2, -d / 2, base), (w / 2, -d / 2 + 0.18, uniform(rng, 0.8, 1.0)), fab, "back")
    return ObjectModel("armchair", "armchair", b.parts, mobility=2.0,
                       supports=[SupportSurface(sh, (-w / 2 + arm, -d / 2 + 0.2),
                                                (w / 2 - arm, d / 2 - 0.05), soft=True)])


def stool_round(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, h = uniform(rng, 0.15, 0.2), uniform(rng, 0.45, 0.75)
    c1, c2 = pick_color(rng, WOOD + BLACK + FABRIC), pick_color(rng, METAL + BLACK)
    b.add(P.cylinder(r * uniform(rng, 0.9, 1.3), 0.025, (0, 0, 0)), c2, "base")
    b.add(P.cylinder(0.025, h - 0.05, (0, 0, 0.02), 16), c2, "column")
    b.add(P.cylinder(r, 0.05, (0, 0, h - 0.05)), c1, "seat")
    if rng.random() < 0.5:
        b.add(P.frustum(r * 0.7, r * 0.7, 0.02, (0, 0, h * 0.35), cap_bottom=True), c2, "ring")
    return ObjectModel("stool_round", "stool", b.parts, Symmetry.CINF, tippable=True,
                       mobility=0.8)


def stool_square(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    a, h = uniform(rng, 0.3, 0.4), uniform(rng, 0.42, 0.65)
    c = pick_color(rng, WOOD + BLACK + WHITE)
    t = 0.035
    add_legs(b, a / 2 - t, a / 2 - t, h - 0.04, t, c)
    b.box((-a / 2, -a / 2, h - 0.04), (a / 2, a / 2, h), pick_color(rng, WOOD + FABRIC), "seat")
    z = h * 0.3
    for k in range(4):  # stretchers on all four sides keep the C4 symmetry
        R = np.array([[np.cos(k * np.pi / 2), -np.sin(k * np.pi / 2), 0],
                      [np.sin(k * np.pi / 2), np.cos(k * np.pi / 2), 0], [0, 0, 1]])
        g = P.box_from_bounds((-a / 2 + t, a / 2 - t - 0.01, z), (a / 2 - t, a / 2 - t + 0.01,
                                                                  z + 0.03))
        b.add(P.transform_geometry(g, R), c, "stretcher")
    return ObjectModel("stool_square", "stool", b.parts, Symmetry.C4, tippable=True, mobility=1.2)


def bench(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 1.0, 1.6), uniform(rng, 0.32, 0.42), uniform(rng, 0.42, 0.48)
    c = pick_color(rng, WOOD + BLACK)
    b.box((-w / 2, -d / 2, h - 0.05), (w / 2, d / 2, h), c, "plank")
    for sx in (-1, 1):
        x = sx * (w / 2 - 0.12)
        b.box((x - 0.03, -d / 2 + 0.02, 0), (x + 0.03, d / 2 - 0.02, h - 0.05), c, "support")
    return ObjectModel("bench", "bench", b.parts, Symmetry.C2, mobility=1.5,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.03),
                                                (w / 2 - 0.05, d / 2 - 0.03))])


def chair_armed(rng: np.random.Generator) -> ObjectModel:
    """A wooden armchair for a desk or a table: legs with stretchers, arms on posts and a
    back of vertical slats between two rails."""
    b = Builder()
    w, d, sh = uniform(rng, 0.5, 0.6), uniform(rng, 0.48, 0.56), uniform(rng, 0.43, 0.47)
    wood, seat = pick_color(rng, WOOD + BLACK), pick_color(rng, FABRIC + WOOD)
    t = uniform(rng, 0.03, 0.04)
    add_legs(b, w / 2 - t, d / 2 - t, sh - 0.05, t, wood)
    for sx in (-1, 1):  # side stretchers
        x = sx * (w / 2 - t)
        b.box((x - t / 3, -d / 2 + t, 0.14), (x + t / 3, d / 2 - t, 0.17), wood, "stretcher")
    b.box((-w / 2, -d / 2, sh - 0.05), (w / 2, d / 2, sh), seat, "seat")
    bh, ah = uniform(rng, 0.82, 0.95), sh + uniform(rng, 0.2, 0.25)
    for sx in (-1, 1):
        x = sx * (w / 2 - t)
        b.box((x - t / 2, -d / 2, sh), (x + t / 2, -d / 2 + t, bh), wood, "post")
        b.box((x - t / 2, d / 2 - 2 * t, sh), (x + t / 2, d / 2 - t, ah), wood, "arm post")
        b.box((x - 0.03, -d / 2 + t, ah), (x + 0.03, d / 2 - t * 0.5, ah + 0.025), wood, "arm")
    b.box((-w / 2 + t, -d / 2, bh - 0.07), (w / 2 - t, -d / 2 + 0.025, bh), wood, "top rail")
    b.box((-w / 2 + t, -d / 2, sh + 0.08), (w / 2 - t, -d / 2 + 0.025, sh + 0.12), wood,
          "lower rail")
    n = int(rng.integers(3, 7))
    for x in np.linspace(-w / 2 + 2 * t, w / 2 - 2 * t, n + 2)[1:-1]:
        b.box((x - 0.012, -d / 2 + 0.005, sh + 0.12), (x + 0.012, -d / 2 + 0.02, bh - 0.07),
              wood, "slat")
    return ObjectModel("chair_armed", "chair", b.parts, tippable=True, mobility=3.0)
