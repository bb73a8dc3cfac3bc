"""Rooms and their furniture: a floor plan, doors and windows, and a plausible layout.

Large furniture stands against walls or in the free floor, with relations a person would
expect (nightstands beside the bed, chairs around the table, a coffee table before the sofa,
the TV facing it); small items rest on support surfaces, pillows and cushions on beds and
sofas. Sets of identical instances (dining chairs, pairs of nightstands or pillows) share one
model and form an ambiguity group. Every placement is checked for collisions on a floor grid
(or on the support surface for small items).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rio3d.geometry.transforms import invert_transform
from rio3d.synth.furnisher import Furnisher
from rio3d.synth.furniture import (
    ObjectModel,
    Part,
)
from rio3d.synth.rooms import MODEL_VARIANTS, ROOM_TYPES, ROOM_WEIGHTS, furnish
from rio3d.synth.scene import (
    Instance,
    Room,
    SceneState,
    structure_models,
)


@dataclass
class LayoutConfig:
    """How big rooms are and how full.

    Attributes:
        side: (min, max) side length of the room in metres.
        height: (min, max) ceiling height.
        l_shape: probability of an L-shaped room.
        furniture_scale: multiplies the counts of optional furniture.
        items: (min, max) small items spread over support surfaces and the floor.
        room_types: which room programmes may be drawn.
        windows: (min, max) windows per room.
        clutter: add books, monitors, vases, shoes and baskets to the small items.
        wall_gap: keep placement clearances from the walls as well as from other objects,
            as generator version 1 did (then almost nothing fits against a wall: no beds,
            sofas, wardrobes, desks or toilets); only the ``simple`` preset sets it.
    """

    side: tuple[float, float] = (2.5, 8.0)
    height: tuple[float, float] = (2.4, 3.0)
    l_shape: float = 0.3
    furniture_scale: float = 1.0
    items: tuple[int, int] = (16, 28)
    room_types: tuple[str, ...] = ROOM_TYPES
    windows: tuple[int, int] = (1, 3)
    wall_gap: bool = False
    clutter: bool = True
    detail: bool = True


def make_room(rng: np.random.Generator, cfg: LayoutConfig, room_type: str) -> Room:
    """A rectangular or L-shaped room (bathrooms are small and rectangular)."""
    lo, hi = cfg.side
    if room_type == "bathroom":
        hi = min(hi, max(lo + 0.5, 3.6))
    elif room_type in ("living", "dining", "office"):
        lo = min(max(lo, 3.2), hi)
    W, D = rng.uniform(lo, hi), rng.uniform(lo, hi)
    h = rng.uniform(*cfg.height)
    if room_type != "bathroom" and min(W, D) > 4.0 and rng.random() < cfg.l_shape:
        cw, cd = W * rng.uniform(0.3, 0.45), D * rng.uniform(0.3, 0.45)
        poly = np.array([[0, 0], [W, 0], [W, D - cd], [W - cw, D - cd], [W - cw, D], [0, D]])
    else:
        poly = np.array([[0, 0], [W, 0], [W, D], [0, D]])
    return Room(poly.astype(float), float(h))


def build_scene(rng: np.random.Generator, seed: int, cfg: LayoutConfig,
                room_type: str | None = None) -> tuple[SceneState, Furnisher, str]:
    """A furnished room: structure first (floor, ceiling, walls, door, windows), then
    furniture and items."""
    if room_type is None:
        w = np.array([ROOM_WEIGHTS.get(t, 0.1) for t in cfg.room_types])
        room_type = str(rng.choice(cfg.room_types, p=w / w.sum()))
    room = make_room(rng, cfg, room_type)
    state = SceneState(room)
    f = Furnisher(state, rng, seed, cfg.wall_gap, MODEL_VARIANTS if cfg.detail else None)
    for fam, label, (v, fc), color in structure_models(room, rng):
        model = ObjectModel(fam, label, [Part(v, fc, color, fam)], placement="fixed",
                            mobility=0.0)
        f.add(model, np.eye(4), structure=True, occupy=False)
    f.doors_and_windows(int(rng.integers(cfg.windows[0], cfg.windows[1] + 1)))
    furnish(f, room_type, cfg.furniture_scale, cfg.items, cfg.clutter, cfg.detail)
    return state, f, room_type


def local_pose(state: SceneState, inst: Instance) -> np.ndarray:
    """The pose of an instance relative to its parent (its world pose when it has none)."""
    if inst.parent is None:
        return inst.pose
    return invert_transform(state.instances[inst.parent].pose) @ inst.pose
