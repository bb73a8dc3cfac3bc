"""Parametric models of furniture and objects, one function per model family.

Each family draws its dimensions, parts and colours from a random generator and returns an
:class:`ObjectModel` in its local frame: the origin at the centre of the footprint on the
floor, +z up, the front facing +y (the back, against a wall, at -y). Rotationally symmetric
families are built about the local z axis so that their symmetry label (C2, C4, C-infinity)
holds for the geometry; ``tests/synth/test_models.py`` checks every family.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rio3d.geometry.symmetry import Symmetry
from rio3d.synth import primitives as P

Color = tuple[int, int, int]

WOOD: list[Color] = [(150, 111, 51), (120, 80, 40), (190, 150, 100), (95, 62, 35),
                     (205, 175, 135), (170, 120, 70)]
WHITE: list[Color] = [(236, 236, 230), (222, 220, 212), (245, 242, 235)]
GREY: list[Color] = [(128, 128, 128), (92, 92, 98), (170, 170, 172), (60, 62, 66)]
BLACK: list[Color] = [(28, 28, 30), (45, 45, 50)]
FABRIC: list[Color] = [(60, 90, 150), (150, 60, 60), (70, 120, 80), (200, 190, 160),
                       (120, 120, 130), (180, 140, 90), (90, 60, 110), (215, 120, 60),
                       (40, 110, 120), (160, 160, 100)]
METAL: list[Color] = [(160, 160, 165), (110, 110, 115), (190, 185, 170)]
PLANT: list[Color] = [(50, 110, 45), (70, 135, 60), (35, 90, 40)]
POT: list[Color] = [(170, 90, 60), (220, 215, 205), (60, 60, 65), (140, 120, 100)]


@dataclass
class Part:
    """One coloured piece of a model."""

    vertices: np.ndarray
    faces: np.ndarray
    color: Color
    name: str = ""
    depth_dropout: float = 0.0
    """Share of depth measurements lost on this part (black glossy screens, glass)."""


@dataclass
class SupportSurface:
    """A horizontal rectangle of the model that can carry small objects (local frame)."""

    z: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    soft: bool = False
    """Beds and sofas: pillows and cushions go here."""

    @property
    def area(self) -> float:
        return (self.hi[0] - self.lo[0]) * (self.hi[1] - self.lo[1])


@dataclass
class ObjectModel:
    """A model instance: its parts, label and how it may be placed and changed.

    Attributes:
        family: the model family (``dining_chair``, ``table_round``...).
        label: the 3RScan label name (a row of the label table).
        symmetry: its rotational symmetry about the local z axis.
        placement: ``wall`` (back against a wall), ``floor`` (free standing), ``surface``
            (small items on tables and shelves), ``soft`` (pillows on beds and sofas),
            ``door``, ``window``, ``curtain`` and ``bed_cover`` (fixed by the room or a bed).
        supports: surfaces other objects may rest on.
        mobility: relative chance of being moved between scans (0: never).
        tippable: may be found tipped over or on its side after a move.
        nonrigid: deforms between scans (curtains, blankets) instead of moving rigidly.
    """

    family: str
    label: str
    parts: list[Part]
    symmetry: Symmetry = Symmetry.NONE
    placement: str = "floor"
    supports: list[SupportSurface] = field(default_factory=list)
    mobility: float = 1.0
    tippable: bool = False
    nonrigid: bool = False
    seed: int = 0
    """The seed the model was drawn with (identical copies share it)."""

    def geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Merged ``(vertices, faces, part index of each face)``."""
        vs, fs, ps, off = [], [], [], 0
        for i, p in enumerate(self.parts):
            vs.append(p.vertices)
            fs.append(p.faces + off)
            ps.append(np.full(len(p.faces), i))
            off += len(p.vertices)
        return np.concatenate(vs), np.concatenate(fs), np.concatenate(ps)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        v = np.concatenate([p.vertices for p in self.parts])
        return v.min(axis=0), v.max(axis=0)

    @property
    def height(self) -> float:
        lo, hi = self.bounds()
        return float(hi[2] - lo[2])


class _Builder:
    """Collects parts for one model."""

    def __init__(self) -> None:
        self.parts: list[Part] = []

    def add(self, g: P.Geometry, color: Color, name: str = "", dropout: float = 0.0) -> None:
        self.parts.append(Part(np.asarray(g[0], float), np.asarray(g[1], np.int64),
                               tuple(int(c) for c in color), name, dropout))

    def box(self, lo, hi, color: Color, name: str = "") -> None:
        self.add(P.box_from_bounds(lo, hi), color, name)


def _pick(rng: np.random.Generator, palette: list[Color]) -> Color:
    c = np.asarray(palette[int(rng.integers(len(palette)))], float)
    c = np.clip(c * rng.uniform(0.9, 1.1) + rng.normal(0, 4, 3), 0, 255)
    return tuple(int(x) for x in c)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _legs(b: _Builder, hx: float, hy: float, h: float, t: float, color: Color,
          round_legs: bool = False) -> None:
    """Four legs at (+-hx, +-hy) from the floor to height h (symmetric under C2 and C4)."""
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * hx, sy * hy
            if round_legs:
                b.add(P.cylinder(t / 2, h, (x, y, 0), segments=12), color, "leg")
            else:
                b.box((x - t / 2, y - t / 2, 0), (x + t / 2, y + t / 2, h), color, "leg")


# -----------------------------------------------------------------------------------------
# seating


def chair(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, sh = _u(rng, 0.40, 0.50), _u(rng, 0.40, 0.50), _u(rng, 0.43, 0.48)
    wood, seat = _pick(rng, WOOD + BLACK + WHITE), _pick(rng, FABRIC + WOOD)
    t = _u(rng, 0.03, 0.045)
    _legs(b, w / 2 - t, d / 2 - t, sh - 0.04, t, wood, round_legs=rng.random() < 0.4)
    b.box((-w / 2, -d / 2, sh - 0.04), (w / 2, d / 2, sh), seat, "seat")
    bh = _u(rng, 0.78, 0.95)
    for sx in (-1, 1):
        b.box((sx * (w / 2 - t) - t / 2, -d / 2, sh), (sx * (w / 2 - t) + t / 2, -d / 2 + t, bh),
              wood, "post")
    b.box((-w / 2 + t, -d / 2, bh - _u(rng, 0.15, 0.25)), (w / 2 - t, -d / 2 + 0.025, bh), wood,
          "backrest")
    return ObjectModel("chair", "chair", b.parts, tippable=True, mobility=4.0)


def dining_chair(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, sh = _u(rng, 0.42, 0.48), _u(rng, 0.44, 0.52), _u(rng, 0.44, 0.47)
    wood, seat = _pick(rng, WOOD), _pick(rng, FABRIC + WOOD)
    t = 0.035
    _legs(b, w / 2 - t, d / 2 - t, sh - 0.05, t, wood)
    b.box((-w / 2, -d / 2, sh - 0.05), (w / 2, d / 2, sh), seat, "seat")
    bh = _u(rng, 0.85, 1.0)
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
    b = _Builder()
    metal, seat = _pick(rng, BLACK + METAL), _pick(rng, BLACK + FABRIC + GREY)
    r = _u(rng, 0.28, 0.33)
    for k in range(5):
        a = 2 * np.pi * k / 5 + np.pi / 2
        tip = (r * np.cos(a), r * np.sin(a), 0.07)
        b.add(P.rod((0, 0, 0.09), tip, 0.018, 8), metal, "star")
        b.add(P.superellipsoid((0.03, 0.03, 0.03), (tip[0], tip[1], 0.03), rings=6,
                               segments=8), BLACK[0], "caster")
    sh = _u(rng, 0.44, 0.52)
    b.add(P.cylinder(0.03, sh - 0.12, (0, 0, 0.08), 12), metal, "column")
    sw, sd = _u(rng, 0.46, 0.52), _u(rng, 0.44, 0.5)
    b.add(P.superellipsoid((sw / 2, sd / 2, 0.045), (0, 0.02, sh - 0.02), 0.5, 0.25, 8, 24), seat,
          "seat")
    b.box((-0.03, -sd / 2 - 0.02, sh), (0.03, -sd / 2 + 0.02, sh + 0.2), metal, "back bar")
    bh = _u(rng, 0.45, 0.6)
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
    b = _Builder()
    w, d = _u(rng, 0.7, 0.95), _u(rng, 0.75, 0.9)
    fab, leg = _pick(rng, FABRIC + GREY), _pick(rng, WOOD + BLACK)
    base = _u(rng, 0.08, 0.14)
    _legs(b, w / 2 - 0.06, d / 2 - 0.06, base, 0.04, leg)
    sh = _u(rng, 0.38, 0.45)
    arm = _u(rng, 0.1, 0.18)
    b.box((-w / 2, -d / 2, base), (w / 2, d / 2, sh - 0.1), fab, "base")
    b.add(P.superellipsoid((w / 2 - arm, d / 2 - 0.12, 0.06), (0, 0.06, sh - 0.05), 0.3, 0.2, 8,
                           24), fab, "seat cushion")
    ah = sh + _u(rng, 0.15, 0.25)
    for sx in (-1, 1):
        b.box((sx * w / 2 - (arm if sx > 0 else 0), -d / 2, base),
              (sx * w / 2 + (arm if sx < 0 else 0), d / 2, ah), fab, "arm")
    b.box((-w / 2, -d / 2, base), (w / 2, -d / 2 + 0.18, _u(rng, 0.8, 1.0)), fab, "back")
    return ObjectModel("armchair", "armchair", b.parts, mobility=2.0,
                       supports=[SupportSurface(sh, (-w / 2 + arm, -d / 2 + 0.2),
                                                (w / 2 - arm, d / 2 - 0.05), soft=True)])


def stool_round(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, h = _u(rng, 0.15, 0.2), _u(rng, 0.45, 0.75)
    c1, c2 = _pick(rng, WOOD + BLACK + FABRIC), _pick(rng, METAL + BLACK)
    b.add(P.cylinder(r * _u(rng, 0.9, 1.3), 0.025, (0, 0, 0)), c2, "base")
    b.add(P.cylinder(0.025, h - 0.05, (0, 0, 0.02), 16), c2, "column")
    b.add(P.cylinder(r, 0.05, (0, 0, h - 0.05)), c1, "seat")
    if rng.random() < 0.5:
        b.add(P.frustum(r * 0.7, r * 0.7, 0.02, (0, 0, h * 0.35), cap_bottom=True), c2, "ring")
    return ObjectModel("stool_round", "stool", b.parts, Symmetry.CINF, tippable=True,
                       mobility=0.8)


def stool_square(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    a, h = _u(rng, 0.3, 0.4), _u(rng, 0.42, 0.65)
    c = _pick(rng, WOOD + BLACK + WHITE)
    t = 0.035
    _legs(b, a / 2 - t, a / 2 - t, h - 0.04, t, c)
    b.box((-a / 2, -a / 2, h - 0.04), (a / 2, a / 2, h), _pick(rng, WOOD + FABRIC), "seat")
    z = h * 0.3
    for k in range(4):  # stretchers on all four sides keep the C4 symmetry
        R = np.array([[np.cos(k * np.pi / 2), -np.sin(k * np.pi / 2), 0],
                      [np.sin(k * np.pi / 2), np.cos(k * np.pi / 2), 0], [0, 0, 1]])
        g = P.box_from_bounds((-a / 2 + t, a / 2 - t - 0.01, z), (a / 2 - t, a / 2 - t + 0.01,
                                                                  z + 0.03))
        b.add(P.transform_geometry(g, R), c, "stretcher")
    return ObjectModel("stool_square", "stool", b.parts, Symmetry.C4, tippable=True, mobility=1.2)


def bench(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 1.0, 1.6), _u(rng, 0.32, 0.42), _u(rng, 0.42, 0.48)
    c = _pick(rng, WOOD + BLACK)
    b.box((-w / 2, -d / 2, h - 0.05), (w / 2, d / 2, h), c, "plank")
    for sx in (-1, 1):
        x = sx * (w / 2 - 0.12)
        b.box((x - 0.03, -d / 2 + 0.02, 0), (x + 0.03, d / 2 - 0.02, h - 0.05), c, "support")
    return ObjectModel("bench", "bench", b.parts, Symmetry.C2, mobility=1.5,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.03),
                                                (w / 2 - 0.05, d / 2 - 0.03))])


# -----------------------------------------------------------------------------------------
# tables and storage


def _table(rng: np.random.Generator, w: float, d: float, h: float, family: str, label: str,
           sym: Symmetry, shelf: bool = False) -> ObjectModel:
    b = _Builder()
    top, leg = _pick(rng, WOOD + WHITE + BLACK), _pick(rng, WOOD + METAL + BLACK)
    th, t = _u(rng, 0.025, 0.05), _u(rng, 0.04, 0.06)
    inset = _u(rng, 0.03, 0.1)
    _legs(b, w / 2 - inset - t / 2, d / 2 - inset - t / 2, h - th, t, leg,
          round_legs=rng.random() < 0.3)
    b.box((-w / 2, -d / 2, h - th), (w / 2, d / 2, h), top, "top")
    supports = [SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05), (w / 2 - 0.05, d / 2 - 0.05))]
    if shelf:
        z = h * 0.3
        b.box((-w / 2 + inset, -d / 2 + inset, z), (w / 2 - inset, d / 2 - inset, z + 0.02), top,
              "shelf")
    return ObjectModel(family, label, b.parts, sym, supports=supports, mobility=1.0)


def table_rect(rng: np.random.Generator) -> ObjectModel:
    w = _u(rng, 1.1, 1.8)
    d = _u(rng, 0.7, 0.95)
    return _table(rng, w, d, _u(rng, 0.72, 0.77), "table_rect",
                  "dining table" if rng.random() < 0.5 else "table", Symmetry.C2)


def coffee_table(rng: np.random.Generator) -> ObjectModel:
    w = _u(rng, 0.8, 1.25)
    d = _u(rng, 0.5, 0.7)
    m = _table(rng, w, d, _u(rng, 0.38, 0.5), "coffee_table", "coffee table", Symmetry.C2,
               shelf=rng.random() < 0.5)
    m.mobility = 2.0
    return m


def table_square(rng: np.random.Generator) -> ObjectModel:
    a = _u(rng, 0.7, 1.0)
    return _table(rng, a, a, _u(rng, 0.72, 0.76), "table_square", "table", Symmetry.C4)


def table_round(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, h = _u(rng, 0.4, 0.6), _u(rng, 0.72, 0.76)
    top, base = _pick(rng, WOOD + WHITE + BLACK), _pick(rng, METAL + BLACK + WOOD)
    b.add(P.cylinder(r, 0.035, (0, 0, h - 0.035), segments=64), top, "top")
    b.add(P.cylinder(_u(rng, 0.03, 0.06), h - 0.06, (0, 0, 0.03), 24), base, "pedestal")
    b.add(P.frustum(r * 0.6, r * 0.3, 0.04, (0, 0, 0), segments=48), base, "foot")
    return ObjectModel("table_round", "round table", b.parts, Symmetry.CINF, mobility=1.0,
                       supports=[SupportSurface(h, (-r * 0.65, -r * 0.65), (r * 0.65, r * 0.65))])


def side_table(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, h = _u(rng, 0.2, 0.3), _u(rng, 0.45, 0.6)
    c = _pick(rng, WOOD + WHITE + BLACK + METAL)
    b.add(P.cylinder(r, 0.03, (0, 0, h - 0.03), segments=48), c, "top")
    b.add(P.cylinder(0.025, h - 0.04, (0, 0, 0.02), 16), c, "pedestal")
    b.add(P.cylinder(r * 0.7, 0.02, (0, 0, 0), segments=48), c, "foot")
    return ObjectModel("side_table", "side table", b.parts, Symmetry.CINF, mobility=1.0,
                       supports=[SupportSurface(h, (-r * 0.6, -r * 0.6), (r * 0.6, r * 0.6))])


def desk(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 1.0, 1.6), _u(rng, 0.6, 0.8), _u(rng, 0.72, 0.76)
    top, body = _pick(rng, WOOD + WHITE + BLACK), _pick(rng, WOOD + WHITE + GREY)
    th = 0.03
    b.box((-w / 2, -d / 2, h - th), (w / 2, d / 2, h), top, "top")
    b.box((-w / 2, -d / 2, 0), (-w / 2 + 0.03, d / 2 - 0.02, h - th), body, "side panel")
    dw = _u(rng, 0.35, 0.45)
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
    b = _Builder()
    w, d, h = _u(rng, 0.6, 1.2), _u(rng, 0.28, 0.4), _u(rng, 0.8, 2.0)
    c = _pick(rng, WOOD + WHITE + BLACK)
    t = 0.02
    for sx in (-1, 1):
        b.box((sx * w / 2 - (t if sx > 0 else 0), -d / 2, 0),
              (sx * w / 2 + (t if sx < 0 else 0), d / 2, h), c, "side")
    b.box((-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h), c, "back")
    n = max(2, int(round(h / _u(rng, 0.3, 0.4))))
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
                  color: Color, plinth: float = 0.05) -> _Builder:
    b = _Builder()
    b.box((-w / 2, -d / 2, plinth), (w / 2, d / 2 - 0.02, h), color, "body")
    b.box((-w / 2 + 0.03, -d / 2 + 0.03, 0), (w / 2 - 0.03, d / 2 - 0.05, plinth),
          _pick(rng, BLACK + GREY), "plinth")
    handle = _pick(rng, METAL + BLACK)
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
    w, d, h = _u(rng, 0.5, 1.2), _u(rng, 0.4, 0.6), _u(rng, 0.75, 1.2)
    b = _cabinet_body(rng, w, d, h, 1, 2 if w > 0.7 else 1, _pick(rng, WOOD + WHITE + GREY))
    return ObjectModel("cabinet", "cabinet", b.parts, placement="wall", mobility=0.4,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def nightstand(rng: np.random.Generator) -> ObjectModel:
    w, d, h = _u(rng, 0.38, 0.5), _u(rng, 0.35, 0.45), _u(rng, 0.48, 0.62)
    b = _cabinet_body(rng, w, d, h, int(rng.integers(1, 3)) + 1, 1,
                      _pick(rng, WOOD + WHITE + BLACK), plinth=_u(rng, 0.03, 0.1))
    return ObjectModel("nightstand", "nightstand", b.parts, placement="wall", mobility=0.8,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def commode(rng: np.random.Generator) -> ObjectModel:
    w, d, h = _u(rng, 0.8, 1.4), _u(rng, 0.42, 0.5), _u(rng, 0.75, 1.0)
    b = _cabinet_body(rng, w, d, h, int(rng.integers(3, 5)), 1 if w < 1.0 else 2,
                      _pick(rng, WOOD + WHITE))
    return ObjectModel("commode", "commode", b.parts, placement="wall", mobility=0.3,
                       supports=[SupportSurface(h, (-w / 2 + 0.04, -d / 2 + 0.04),
                                                (w / 2 - 0.04, d / 2 - 0.06))])


def wardrobe(rng: np.random.Generator) -> ObjectModel:
    w, d, h = _u(rng, 0.8, 1.6), _u(rng, 0.55, 0.62), _u(rng, 1.8, 2.2)
    b = _cabinet_body(rng, w, d, h, 1, 2 if w < 1.2 else 3, _pick(rng, WOOD + WHITE + GREY),
                      plinth=0.08)
    return ObjectModel("wardrobe", "wardrobe", b.parts, placement="wall", mobility=0.1)


def tv_stand(rng: np.random.Generator) -> ObjectModel:
    w, d, h = _u(rng, 1.0, 1.8), _u(rng, 0.38, 0.45), _u(rng, 0.4, 0.58)
    b = _cabinet_body(rng, w, d, h, 1, int(rng.integers(2, 4)), _pick(rng, WOOD + BLACK + WHITE))
    return ObjectModel("tv_stand", "tv stand", b.parts, placement="wall", mobility=0.3,
                       supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.04),
                                                (w / 2 - 0.05, d / 2 - 0.05))])


# -----------------------------------------------------------------------------------------
# beds and sofas


def bed(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w = float(rng.choice([0.9, 1.2, 1.4, 1.6, 1.8])) + _u(rng, 0, 0.05)
    L, fh = _u(rng, 1.95, 2.1), _u(rng, 0.25, 0.35)
    frame, sheet = _pick(rng, WOOD + WHITE + GREY + BLACK), _pick(rng, WHITE + FABRIC)
    _legs(b, w / 2 - 0.05, L / 2 - 0.05, 0.1, 0.05, frame)
    b.box((-w / 2, -L / 2, 0.1), (w / 2, L / 2, fh), frame, "frame")
    mh = _u(rng, 0.18, 0.25)
    b.add(P.superellipsoid((w / 2 - 0.02, L / 2 - 0.02, mh / 2), (0, 0, fh + mh / 2), 0.25, 0.12,
                           8, 40), sheet, "mattress")
    hb = _u(rng, 0.9, 1.25)
    b.box((-w / 2 - 0.02, -L / 2 - 0.06, 0), (w / 2 + 0.02, -L / 2, hb), frame, "headboard")
    if rng.random() < 0.5:
        b.box((-w / 2 - 0.02, L / 2, 0), (w / 2 + 0.02, L / 2 + 0.05, fh + 0.15), frame,
              "footboard")
    top = fh + mh
    return ObjectModel("bed", "bed", b.parts, placement="wall", mobility=0.15,
                       supports=[SupportSurface(top, (-w / 2 + 0.1, -L / 2 + 0.1),
                                                (w / 2 - 0.1, L / 2 - 0.1), soft=True)])


def sofa(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d = _u(rng, 1.5, 2.4), _u(rng, 0.85, 1.0)
    fab, leg = _pick(rng, FABRIC + GREY), _pick(rng, WOOD + BLACK)
    base = _u(rng, 0.06, 0.12)
    _legs(b, w / 2 - 0.08, d / 2 - 0.08, base, 0.05, leg)
    sh, arm = _u(rng, 0.4, 0.46), _u(rng, 0.12, 0.22)
    b.box((-w / 2, -d / 2, base), (w / 2, d / 2, sh - 0.12), fab, "base")
    n = 2 if w < 1.9 else 3
    cw = (w - 2 * arm) / n
    for i in range(n):
        x = -w / 2 + arm + (i + 0.5) * cw
        b.add(P.superellipsoid((cw / 2 - 0.01, (d - 0.22) / 2, 0.07), (x, 0.11, sh - 0.06), 0.3,
                               0.15, 8, 28), fab, "seat cushion")
    ah = sh + _u(rng, 0.12, 0.22)
    for sx in (-1, 1):
        b.box((sx * w / 2 - (arm if sx > 0 else 0), -d / 2, base),
              (sx * w / 2 + (arm if sx < 0 else 0), d / 2, ah), fab, "arm")
    b.box((-w / 2, -d / 2, base), (w / 2, -d / 2 + 0.2, _u(rng, 0.8, 0.95)), fab, "back")
    return ObjectModel("sofa", "sofa", b.parts, placement="wall", mobility=0.4,
                       supports=[SupportSurface(sh, (-w / 2 + arm + 0.05, -d / 2 + 0.22),
                                                (w / 2 - arm - 0.05, d / 2 - 0.1), soft=True)])


# -----------------------------------------------------------------------------------------
# appliances


def refrigerator(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 0.55, 0.7), _u(rng, 0.6, 0.7), _u(rng, 1.4, 1.9)
    c = _pick(rng, WHITE + METAL + GREY)
    split = h * _u(rng, 0.3, 0.4)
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
    b = _Builder()
    c = _pick(rng, WHITE)
    b.add(P.superellipsoid((0.16, 0.2, 0.2), (0, 0.05, 0.2), 0.8, 0.8, 10, 28), c, "base")
    b.add(P.superellipsoid((0.19, 0.25, 0.04), (0, 0.08, 0.4), 0.5, 0.9, 6, 28), c, "seat")
    b.box((-0.2, -0.32, 0.38), (0.2, -0.15, 0.8), c, "tank")
    return ObjectModel("toilet", "toilet", b.parts, placement="wall", mobility=0.02)


def sink(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 0.5, 0.9), _u(rng, 0.42, 0.5), _u(rng, 0.8, 0.88)
    body = _pick(rng, WHITE + WOOD + GREY)
    b.box((-w / 2, -d / 2, 0.05), (w / 2, d / 2, h - 0.12), body, "vanity")
    b.box((-w / 2 + 0.02, -d / 2 + 0.02, 0), (w / 2 - 0.02, d / 2 - 0.04, 0.05), GREY[1], "plinth")
    b.add(P.superellipsoid((w / 2, d / 2, 0.08), (0, 0, h - 0.08), 0.3, 0.3, 8, 32), WHITE[0],
          "basin")
    b.add(P.rod((0, -d / 2 + 0.06, h), (0, -d / 2 + 0.06, h + 0.2), 0.015), METAL[0], "faucet")
    b.add(P.rod((0, -d / 2 + 0.06, h + 0.2), (0, -d / 2 + 0.2, h + 0.18), 0.012), METAL[0], "spout")
    return ObjectModel("sink", "sink", b.parts, placement="wall", mobility=0.02)


def tv(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w = _u(rng, 0.7, 1.3)
    hgt = w * 9 / 16
    b.box((-0.12, -0.1, 0), (0.12, 0.1, 0.02), BLACK[0], "foot")
    b.box((-0.03, -0.03, 0.02), (0.03, 0.0, 0.1), BLACK[0], "neck")
    b.box((-w / 2, -0.04, 0.08), (w / 2, 0.0, 0.08 + hgt), BLACK[1], "frame")
    b.add(P.box_from_bounds((-w / 2 + 0.015, 0.0, 0.095), (w / 2 - 0.015, 0.004, 0.065 + hgt)),
          (18, 18, 22), "screen", dropout=0.6)
    return ObjectModel("tv", "tv", b.parts, placement="surface", mobility=0.4)


def washing_machine(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 0.58, 0.62), _u(rng, 0.55, 0.62), _u(rng, 0.82, 0.88)
    c = _pick(rng, WHITE)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), c, "body")
    door = P.cylinder(0.17, 0.03, (0, 0, 0), 40)
    Rx = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    b.add(P.transform_geometry(door, Rx.T, (0, d / 2, h * 0.45)), GREY[2], "door")
    b.box((-w / 2 + 0.03, d / 2, h - 0.1), (w / 2 - 0.03, d / 2 + 0.01, h - 0.03), GREY[0],
          "panel")
    return ObjectModel("washing_machine", "drying machine", b.parts, placement="wall",
                       mobility=0.1, supports=[SupportSurface(h, (-w / 2 + 0.05, -d / 2 + 0.05),
                                                              (w / 2 - 0.05, d / 2 - 0.05))])


# -----------------------------------------------------------------------------------------
# cushions


def pillow(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    rx, ry = _u(rng, 0.3, 0.4), _u(rng, 0.18, 0.25)
    rz = _u(rng, 0.05, 0.08)
    b.add(P.superellipsoid((rx, ry, rz), (0, 0, rz), 0.55, 0.35, 10, 32),
          _pick(rng, WHITE + FABRIC), "pillow")
    return ObjectModel("pillow", "pillow", b.parts, Symmetry.C2, placement="soft", mobility=1.2,
                       tippable=True)


def cushion(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, rz = _u(rng, 0.18, 0.25), _u(rng, 0.05, 0.08)
    b.add(P.superellipsoid((r, r, rz), (0, 0, rz), 0.55, 0.35, 10, 32), _pick(rng, FABRIC),
          "cushion")
    return ObjectModel("cushion", "cushion", b.parts, Symmetry.C4, placement="soft", mobility=1.2,
                       tippable=True)


def bean_bag(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, h = _u(rng, 0.35, 0.45), _u(rng, 0.5, 0.7)
    b.add(P.superellipsoid((r, r, h / 2), (0, 0, h / 2), 0.8, 1.0, 14, 48), _pick(rng, FABRIC),
          "bag")
    return ObjectModel("bean_bag", "bean bag", b.parts, Symmetry.CINF, mobility=1.0)


def ottoman(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    h = _u(rng, 0.35, 0.45)
    c = _pick(rng, FABRIC + GREY)
    if rng.random() < 0.5:
        a = _u(rng, 0.4, 0.6)
        b.add(P.superellipsoid((a / 2, a / 2, h / 2), (0, 0, h / 2), 0.25, 0.15, 8, 32), c,
              "body")
        sym = Symmetry.C4
    else:
        r = _u(rng, 0.22, 0.32)
        b.add(P.superellipsoid((r, r, h / 2), (0, 0, h / 2), 0.25, 1.0, 8, 48), c, "body")
        sym = Symmetry.CINF
    return ObjectModel("ottoman", "ottoman", b.parts, sym, mobility=1.2)


# -----------------------------------------------------------------------------------------
# items


def box_item(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    if rng.random() < 0.25:
        a = _u(rng, 0.2, 0.5)
        w = d = a
        sym = Symmetry.C4
    else:
        w, d = sorted((_u(rng, 0.2, 0.6), _u(rng, 0.15, 0.45)), reverse=True)
        if w - d < 0.05:
            w += 0.08
        sym = Symmetry.C2
    h = _u(rng, 0.12, 0.45)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), _pick(rng, [(185, 150, 105), (160, 125, 85)] +
                                                             WHITE + FABRIC), "box")
    return ObjectModel("box", "box", b.parts, sym, placement="floor", mobility=1.2, tippable=True)


def trash_can(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    r, h = _u(rng, 0.12, 0.2), _u(rng, 0.3, 0.6)
    c = _pick(rng, GREY + BLACK + WHITE + METAL)
    b.add(P.frustum(r * 0.85, r, h, (0, 0, 0), 48, cap_bottom=True, cap_top=False), c, "can")
    b.add(P.frustum(r * 0.8, r * 0.95, h - 0.02, (0, 0, 0.02), 48, cap_bottom=True,
                    cap_top=False), c, "inside")
    return ObjectModel("trash_can", "trash can", b.parts, Symmetry.CINF, mobility=0.8,
                       tippable=True)


def floor_lamp(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    h = _u(rng, 1.4, 1.75)
    c, shade = _pick(rng, METAL + BLACK), _pick(rng, WHITE + FABRIC)
    b.add(P.cylinder(_u(rng, 0.12, 0.18), 0.03, (0, 0, 0), 48), c, "base")
    b.add(P.cylinder(0.015, h - 0.25, (0, 0, 0.03), 16), c, "pole")
    rb = _u(rng, 0.18, 0.25)
    b.add(P.frustum(rb, rb * _u(rng, 0.5, 0.8), 0.28, (0, 0, h - 0.28), 48, False, False), shade,
          "shade")
    return ObjectModel("floor_lamp", "lamp", b.parts, Symmetry.CINF, mobility=0.7, tippable=True)


def table_lamp(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    h = _u(rng, 0.35, 0.55)
    c, shade = _pick(rng, METAL + BLACK + WHITE), _pick(rng, WHITE + FABRIC)
    b.add(P.frustum(0.08, 0.06, 0.04, (0, 0, 0), 40), c, "base")
    b.add(P.cylinder(0.012, h - 0.18, (0, 0, 0.04), 12), c, "stem")
    b.add(P.frustum(0.14, 0.09, 0.18, (0, 0, h - 0.18), 40, False, False), shade, "shade")
    return ObjectModel("table_lamp", "table lamp", b.parts, Symmetry.CINF, placement="surface",
                       mobility=0.6)


def plant(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    big = rng.random() < 0.5
    r = _u(rng, 0.15, 0.25) if big else _u(rng, 0.06, 0.1)
    ph = r * _u(rng, 1.0, 1.5)
    b.add(P.frustum(r * 0.75, r, ph, (0, 0, 0), 40, True, True), _pick(rng, POT), "pot")
    leaf = _pick(rng, PLANT)
    n = int(rng.integers(4, 9))
    spread = r * (2.0 if big else 1.5)
    height = ph + (r * _u(rng, 2.5, 6.0))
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
    b = _Builder()
    w, d, h = _u(rng, 0.3, 0.5), _u(rng, 0.12, 0.2), _u(rng, 0.25, 0.4)
    c = _pick(rng, FABRIC + BLACK)
    b.add(P.superellipsoid((w / 2, d / 2, h / 2), (0, 0, h / 2), 0.35, 0.4, 8, 24), c, "body")
    b.add(P.rod((-w / 4, 0, h * 0.95), (0, 0, h * 1.3), 0.012), c, "handle")
    b.add(P.rod((0, 0, h * 1.3), (w / 4, 0, h * 0.95), 0.012), c, "handle")
    b.add(P.superellipsoid((w / 4, 0.03, h / 5), (w / 6, d / 2, h * 0.4), 0.5, 0.5, 6, 16),
          _pick(rng, FABRIC + BLACK), "pocket")
    return ObjectModel("bag", "bag", b.parts, mobility=3.0, tippable=True)


def backpack(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 0.28, 0.36), _u(rng, 0.15, 0.22), _u(rng, 0.38, 0.5)
    c = _pick(rng, FABRIC + BLACK)
    b.add(P.superellipsoid((w / 2, d / 2, h / 2), (0, 0, h / 2), 0.45, 0.4, 8, 24), c, "body")
    b.add(P.superellipsoid((w / 2.6, 0.05, h / 5), (0, d / 2, h / 3), 0.5, 0.5, 6, 16), c,
          "pocket")
    return ObjectModel("backpack", "backpack", b.parts, mobility=3.0, tippable=True)


def suitcase(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d, h = _u(rng, 0.4, 0.55), _u(rng, 0.22, 0.3), _u(rng, 0.55, 0.75)
    c = _pick(rng, FABRIC + BLACK + GREY)
    b.box((-w / 2, -d / 2, 0.05), (w / 2, d / 2, h), c, "shell")
    b.add(P.rod((-0.1, 0, h), (-0.1, 0, h + 0.08), 0.01), BLACK[0], "handle")
    b.add(P.rod((0.1, 0, h), (0.1, 0, h + 0.08), 0.01), BLACK[0], "handle")
    b.add(P.rod((-0.1, 0, h + 0.08), (0.1, 0, h + 0.08), 0.012), BLACK[0], "handle")
    for sx in (-1, 1):
        b.add(P.cylinder(0.025, 0.05, (sx * (w / 2 - 0.05), -d / 2 + 0.05, 0), 12), BLACK[0],
              "wheel")
    return ObjectModel("suitcase", "suitcase", b.parts, mobility=2.5, tippable=True)


def laptop(rng: np.random.Generator) -> ObjectModel:
    b = _Builder()
    w, d = _u(rng, 0.3, 0.38), _u(rng, 0.2, 0.26)
    c = _pick(rng, METAL + BLACK)
    b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.02), c, "base")
    a = np.radians(_u(rng, 95, 120))
    lid = P.box_from_bounds((-w / 2, 0, 0), (w / 2, d, 0.008))
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    b.add(P.transform_geometry(lid, R, (0, -d / 2, 0.02)), c, "lid")
    return ObjectModel("laptop", "laptop", b.parts, placement="surface", mobility=3.0)


# -----------------------------------------------------------------------------------------
# soft furnishings and structure


def blanket(rng: np.random.Generator, width: float = 1.4, length: float = 1.0,
            phase: float | None = None) -> ObjectModel:
    """A folded blanket lying on a bed (its shape is redrawn when it changes)."""
    b = _Builder()
    phase = rng.uniform(0, 2 * np.pi) if phase is None else phase
    g = P.wavy_panel(length, width, 0.03, rng.uniform(1, 3), phase, columns=24, rows=6)
    R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)  # panel lies flat: z -> y
    v, f = g
    v = v @ R.T
    v[:, 1] -= width / 2
    v[:, 2] += 0.03
    b.add((v, f), _pick(rng, FABRIC + WHITE), "blanket")
    return ObjectModel("blanket", "blanket", b.parts, placement="bed_cover", mobility=0.0,
                       nonrigid=True)


def curtain(rng: np.random.Generator, width: float = 1.2, height: float = 2.2,
            phase: float | None = None) -> ObjectModel:
    b = _Builder()
    phase = rng.uniform(0, 2 * np.pi) if phase is None else phase
    b.add(P.wavy_panel(width, height, _u(rng, 0.03, 0.06), rng.uniform(3, 6), phase),
          _pick(rng, FABRIC + WHITE), "curtain")
    return ObjectModel("curtain", "curtain", b.parts, placement="curtain", mobility=0.0,
                       nonrigid=True)


def door(rng: np.random.Generator, width: float = 0.85, height: float = 2.05) -> ObjectModel:
    """A door leaf whose local origin is its hinge on the floor; it opens about local z."""
    b = _Builder()
    c = _pick(rng, WHITE + WOOD)
    b.box((0, -0.02, 0.01), (width, 0.02, height), c, "leaf")
    hx = width - 0.08
    b.add(P.rod((hx, 0.02, 1.0), (hx, 0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, 0.08, 1.0), (hx - 0.12, 0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, -0.02, 1.0), (hx, -0.08, 1.0), 0.01), METAL[0], "handle")
    b.add(P.rod((hx, -0.08, 1.0), (hx - 0.12, -0.08, 1.0), 0.01), METAL[0], "handle")
    return ObjectModel("door", "door", b.parts, placement="door", mobility=0.6)


def doorframe(rng: np.random.Generator, width: float = 0.85, height: float = 2.05
              ) -> ObjectModel:
    b = _Builder()
    c = _pick(rng, WHITE + WOOD)
    t, depth = 0.06, 0.04
    b.box((-t, 0, 0), (0, depth, height + t), c, "jamb")
    b.box((width, 0, 0), (width + t, depth, height + t), c, "jamb")
    b.box((0, 0, height), (width, depth, height + t), c, "head")
    return ObjectModel("doorframe", "doorframe", b.parts, placement="door", mobility=0.0)


def window(rng: np.random.Generator, width: float = 1.2, height: float = 1.3) -> ObjectModel:
    """A window on a wall: frame, mullion and sill (local origin: bottom centre, at the wall)."""
    b = _Builder()
    c = _pick(rng, WHITE + WOOD + GREY)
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


FAMILIES: dict[str, Callable[[np.random.Generator], ObjectModel]] = {
    f.__name__: f for f in (
        chair, dining_chair, office_chair, armchair, stool_round, stool_square, bench,
        table_rect, coffee_table, table_square, table_round, side_table, desk, shelf, cabinet,
        nightstand, commode, wardrobe, tv_stand, bed, sofa, refrigerator, toilet, sink, tv,
        washing_machine, pillow, cushion, bean_bag, ottoman, box_item, trash_can, floor_lamp,
        table_lamp, plant, bag, backpack, suitcase, laptop, blanket, curtain, door, doorframe,
        window,
    )
}
"""Every model family by name; each returns a fresh model drawn from a generator."""


def make_model(family: str, seed: int) -> ObjectModel:
    """Draw a model of a family from a seed (the same seed gives the same model)."""
    m = FAMILIES[family](np.random.default_rng(seed))
    m.seed = seed
    return m
