"""Tables and storage: tables of several designs, desks, shelves, cabinets."""

from __future__ import annotations

import numpy as np

from rio3d.geometry.symmetry import Symmetry
from rio3d.synth import primitives as P
from rio3d.synth.furniture.base import (
    BLACK,
    GREY,
    METAL,
    WHITE,
    WOOD,
    Builder,
    Color,
    ObjectModel,
    SupportSurface,
    add_legs,
    pick_color,
    uniform,
)


def _table(rng: np.random.Generator, w: float, d: float, h: float, family: str, label: str,
           sym: Symmetry, shelf: bool = False) -> ObjectModel:
    b = Builder()
    top, leg = pick_color(rng, WOOD + WHITE + BLACK), pick_color(rng, WOOD + METAL + BLACK)
    th, t = uniform(rng, 0.025, 0.05), uniform(rng, 0.04, 0.06)
    inset = uniform(rng, 0.03, 0.1)
    add_legs(b, w / 2 - inset - t / 2, d / 2 - inset - t / 2, h - th, t, leg,
          round_legs=rng.random() < 0.3)
    b.box((-w / 2, -d / 2, h - th), (w / 2, d / 2, h), top, "top")
    supports = [SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05), (w / 2 - 0.05, d / 2 - 0.05))]
    if shelf:
        z = h * 0.3
        b.box((-w / 2 + inset, -d / 2 + inset, z), (w / 2 - inset, d / 2 - inset, z + 0.02), top,
              "shelf")
    return ObjectModel(family, label, b.parts, sym, supports=supports, mobility=1.0)


def table_rect(rng: np.random.Generator) -> ObjectModel:
    w = uniform(rng, 1.1, 1.8)
    d = uniform(rng, 0.7, 0.95)
    return _table(rng, w, d, uniform(rng, 0.72, 0.77), "table_rect",
                  "dining table" if rng.random() < 0.5 else "table", Symmetry.C2)


def coffee_table(rng: np.random.Generator) -> ObjectModel:
    w = uniform(rng, 0.8, 1.25)
    d = uniform(rng, 0.5, 0.7)
    m = _table(rng, w, d, uniform(rng, 0.38, 0.5), "coffee_table", "coffee table", Symmetry.C2,
               shelf=rng.random() < 0.5)
    m.mobility = 2.0
    return m


def table_square(rng: np.random.Generator) -> ObjectModel:
    a = uniform(rng, 0.7, 1.0)
    return _table(rng, a, a, uniform(rng, 0.72, 0.76), "table_square", "table", Symmetry.C4)


def table_round(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, h = uniform(rng, 0.4, 0.6), uniform(rng, 0.72, 0.76)
    top, base = pick_color(rng, WOOD + WHITE + BLACK), pick_color(rng, METAL + BLACK + WOOD)
    b.add(P.cylinder(r, 0.035, (0, 0, h - 0.035), segments=64), top, "top")
    b.add(P.cylinder(uniform(rng, 0.03, 0.06), h - 0.06, (0, 0, 0.03), 24), base, "pedestal")
    b.add(P.frustum(r * 0.6, r * 0.3, 0.04, (0, 0, 0), segments=48), base, "foot")
    return ObjectModel("table_round", "round table", b.parts, Symmetry.CINF, mobility=1.0,
                       supports=[SupportSurface(h, (-r * 0.65, -r * 0.65), (r * 0.65, r * 0.65))])


def side_table(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    r, h = uniform(rng, 0.2, 0.3), uniform(rng, 0.45, 0.6)
    c = pick_color(rng, WOOD + WHITE + BLACK + METAL)
    b.add(P.cylinder(r, 0.03, (0, 0, h - 0.03), segments=48), c, "top")
    b.add(P.cylinder(0.025, h - 0.04, (0, 0, 0.02), 16), c, "pedestal")
    b.add(P.cylinder(r * 0.7, 0.02, (0, 0, 0), segments=48), c, "foot")
    return ObjectModel("side_table", "side table", b.parts, Symmetry.CINF, mobility=1.0,
                       supports=[SupportSurface(h, (-r * 0.6, -r * 0.6), (r * 0.6, r * 0.6))])


def desk(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 1.0, 1.6), uniform(rng, 0.6, 0.8), uniform(rng, 0.72, 0.76)
    top, body = pick_color(rng, WOOD + WHITE + BLACK), pick_color(rng, WOOD + WHITE + GREY)
    th = 0.03
    b.box((-w / 2, -d / 2, h - th), (w / 2, d / 2, h), top, "top")
    b.box((-w / 2, -d / 2, 0), (-w / 2 + 0.03, d / 2 - 0.02, h - th), body, "side panel")
    dw = uniform(rng, 0.35, 0.45)
    b.box((w / 2 - dw, -d / 2, 0), (w / 2, d / 2 - 0.02, h - th), body, "drawer unit")
    for k in range(3):
        z0 = 0.05 + k * (h - 0.1) / 3
        b.box((w / 2 - dw + 0.02, d / 2 - 0.02, z0 + 0.01), (w / 2 - 0.02, d / 2, z0 +
                                                              (h - 0.1) / 3 - 0.01),
              body, "drawer front")
        b.box((w / 2 - dw / 2 - 0.05, d / 2, z0 + 0.1), (w / 2 - dw / 2 + 0.05, d / 2 + 0.02,
                                                         z0 + 0.12), METAL[0], "handle")
    b.box((-w / 2 + 0.03, -d / 2, 0.35), (w / 2 - dw, -d / 2 + 0.02, h - th), body, "modesty")
    return ObjectModel("desk", "desk", b.parts, placement="wall", mobility=0.6,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05),
                                                (w / 2 - 0.05, d / 2 - 0.05))])


def shelf(rng: np.random.Generator) -> ObjectModel:
    b = Builder()
    w, d, h = uniform(rng, 0.6, 1.2), uniform(rng, 0.28, 0.4), uniform(rng, 0.8, 2.0)
    c = pick_color(rng, WOOD + WHITE + BLACK)
    t = 0.02
    for sx in (-1, 1):
        b.box((sx * w / 2 - (t if sx > 0 else 0), -d / 2, 0),
              (sx * w / 2 + (t if sx < 0 else 0), d / 2, h), c, "side")
    b.box((-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h), c, "back")
    n = max(2, int(round(h / uniform(rng, 0.3, 0.4))))
    supports = []
    for k in range(n + 1):
        z = 0.05 + k * (h - 0.05 - t) / n
        b.box((-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2, z + t), c, "board")
        if k < n and (z + t) < 1.8:
            supports.append(SupportSurface(z + t, (-w / 2 + 0.04, -d / 2 + 0.03),
                                           (w / 2 - 0.04, d / 2 - 0.03)))
    if h < 1.3:
        supports.append(SupportSurface(0.05 + n * (h - 0.05 - t) / n + t,
                                       (-w / 2 + 0.04, -d / 2 + 0.03),
                                       (w / 2 - 0.04, d / 2 - 0.03)))
    return ObjectModel("shelf", "shelf", b.parts, placement="wall", mobility=0.4,
                       supports=supports)


def _cabinet_body(rng: np.random.Generator, w: float, d: float, h: float, rows: int, cols: int,
                  color: Color, plinth: float = 0.05) -> Builder:
    b = Builder()
    b.box((-w / 2, -d / 2, plinth), (w / 2, d / 2 - 0.02, h), color, "body")
    b.box((-w / 2 + 0.03, -d / 2 + 0.03, 0), (w / 2 - 0.03, d / 2 - 0.05, plinth),
          pick_color(rng, BLACK + GREY), "plinth")
    handle = pick_color(rng, METAL + BLACK)
    fw = (w - 0.02) / cols
    fh = (h - plinth - 0.02) / rows
    for i in range(cols):
        for j in range(rows):
            x0 = -w / 2 + 0.01 + i * fw
            z0 = plinth + 0.01 + j * fh
            b.box((x0 + 0.004, d / 2 - 0.02, z0 + 0.004), (x0 + fw - 0.004, d / 2, z0 + fh - 0.004),
                  color, "front")
            hx = x0 + fw / 2 if rows > 1 else (x0 + fw - 0.06 if i % 2 == 0 else x0 + 0.06)
            hz = z0 + fh / 2 if rows > 1 else z0 + fh * 0.6
            if rows > 1:
                b.box((hx - 0.06, d / 2, hz - 0.01), (hx + 0.06, d / 2 + 0.02, hz + 0.01), handle,
                      "handle")
            else:
                b.box((hx - 0.01, d / 2, hz - 0.06), (hx + 0.01, d / 2 + 0.02, hz + 0.06), handle,
                      "handle")
    return b


def cabinet(rng: np.random.Generator) -> ObjectModel:
    w, d, h = uniform(rng, 0.5, 1.2), uniform(rng, 0.4, 0.6), uniform(rng, 0.75, 1.2)
    b = _cabinet_body(rng, w, d, h, 1, 2 if w > 0.7 else 1, pick_color(rng, WOOD + WHITE + GREY))
    return ObjectModel("cabinet", "cabinet", b.parts, placement="wall", mobility=0.4,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def nightstand(rng: np.random.Generator) -> ObjectModel:
    w, d, h = uniform(rng, 0.38, 0.5), uniform(rng, 0.35, 0.45), uniform(rng, 0.48, 0.62)
    b = _cabinet_body(rng, w, d, h, int(rng.integers(1, 3)) + 1, 1,
                      pick_color(rng, WOOD + WHITE + BLACK), plinth=uniform(rng, 0.03, 0.1))
    return ObjectModel("nightstand", "nightstand", b.parts, placement="wall", mobility=0.8,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def commode(rng: np.random.Generator) -> ObjectModel:
    w, d, h = uniform(rng, 0.8, 1.4), uniform(rng, 0.42, 0.5), uniform(rng, 0.75, 1.0)
    b = _cabinet_body(rng, w, d, h, int(rng.integers(3, 5)), 1 if w < 1.0 else 2,
                      pick_color(rng, WOOD + WHITE))
    return ObjectModel("commode", "commode", b.parts, placement="wall", mobility=0.3,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def wardrobe(rng: np.random.Generator) -> ObjectModel:
    w, d, h = uniform(rng, 0.8, 1.6), uniform(rng, 0.55, 0.62), uniform(rng, 1.8, 2.2)
    b = _cabinet_body(rng, w, d, h, 1, 2 if w < 1.2 else 3, pick_color(rng, WOOD + WHITE + GREY),
                      plinth=0.08)
    return ObjectModel("wardrobe", "wardrobe", b.parts, placement="wall", mobility=0.1)


def tv_stand(rng: np.random.Generator) -> ObjectModel:
    w, d, h = uniform(rng, 1.0, 1.8), uniform(rng, 0.38, 0.45), uniform(rng, 0.4, 0.58)
    b = _cabinet_body(rng, w, d, h, 1, int(rng.integers(2, 4)),
                      pick_color(rng, WOOD + BLACK + WHITE))
    return ObjectModel("tv_stand", "tv stand", b.parts, placement="wall", mobility=0.3,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.04),
                                                (w / 2 - 0.05, d / 2 - 0.05))])


def table_trestle(rng: np.random.Generator) -> ObjectModel:
    """A trestle table: a top on two end frames (a foot, a post and a bearer each) joined by
    a stretcher along the middle (C2 about the vertical)."""
    b = Builder()
    w, d, h = uniform(rng, 1.2, 2.0), uniform(rng, 0.75, 0.95), uniform(rng, 0.72, 0.77)
    top, wood = pick_color(rng, WOOD + WHITE + BLACK), pick_color(rng, WOOD + BLACK + METAL)
    th = uniform(rng, 0.03, 0.05)
    inset, t = uniform(rng, 0.12, 0.25), uniform(rng, 0.05, 0.08)
    b.box((-w / 2, -d / 2, h - th), (w / 2, d / 2, h), top, "top")
    for sx in (-1, 1):
        x = sx * (w / 2 - inset)
        b.box((x - t / 2, -d / 2 + 0.06, 0), (x + t / 2, d / 2 - 0.06, 0.06), wood, "foot")
        b.box((x - t / 2, -t / 2, 0.06), (x + t / 2, t / 2, h - th - 0.05), wood, "post")
        b.box((x - t / 2, -d / 2 + 0.08, h - th - 0.05), (x + t / 2, d / 2 - 0.08, h - th), wood,
              "bearer")
    b.box((-w / 2 + inset, -0.025, 0.25), (w / 2 - inset, 0.025, 0.31), wood, "stretcher")
    return ObjectModel("table_trestle", "table" if rng.random() < 0.5 else "dining table",
                       b.parts, Symmetry.C2, mobility=1.0,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05),
                                                (w / 2 - 0.05, d / 2 - 0.05))])
