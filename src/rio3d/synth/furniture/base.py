"""The parts of every model family: the model record, a builder, colour palettes and
shared pieces (legs).

Each family draws its dimensions, parts and colours from a random generator and returns an
:class:`ObjectModel` in its local frame: the origin at the centre of the footprint on the
floor, +z up, the front facing +y (the back, against a wall, at -y). Rotationally symmetric
families are built about the local z axis so that their symmetry label (C2, C4, C-infinity)
holds for the geometry; ``tests/synth/test_models.py`` checks every family.
"""

from __future__ import annotations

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


class Builder:
    """Collects the parts of one model."""

    def __init__(self) -> None:
        self.parts: list[Part] = []

    def add(self, g: P.Geometry, color: Color, name: str = "", dropout: float = 0.0) -> None:
        self.parts.append(Part(np.asarray(g[0], float), np.asarray(g[1], np.int64),
                               tuple(int(c) for c in color), name, dropout))

    def box(self, lo, hi, color: Color, name: str = "") -> None:
        self.add(P.box_from_bounds(lo, hi), color, name)


def pick_color(rng: np.random.Generator, palette: list[Color]) -> Color:
    """A colour of a palette, varied a little."""
    c = np.asarray(palette[int(rng.integers(len(palette)))], float)
    c = np.clip(c * rng.uniform(0.9, 1.1) + rng.normal(0, 4, 3), 0, 255)
    return tuple(int(x) for x in c)


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A uniform draw as a Python float."""
    return float(rng.uniform(lo, hi))


def add_legs(b: Builder, hx: float, hy: float, h: float, t: float, color: Color,
          round_legs: bool = False) -> None:
    """Four legs at (+-hx, +-hy) from the floor to height h (symmetric under C2 and C4)."""
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * hx, sy * hy
            if round_legs:
                b.add(P.cylinder(t / 2, h, (x, y, 0), segments=12), color, "leg")
            else:
                b.box((x - t / 2, y - t / 2, 0), (x + t / 2, y + t / 2, h), color, "leg")
