"""Parametric models of furniture and objects, one function per model family, one module
per category (:mod:`.seating`, :mod:`.tables`, :mod:`.beds`, :mod:`.appliances`,
:mod:`.cushions`, :mod:`.items`, :mod:`.structure`, :mod:`.wall`); :mod:`.base` holds the
model record.

Each family draws its dimensions, parts and colours from a random generator and returns an
:class:`ObjectModel` in its local frame: the origin at the centre of the footprint on the
floor, +z up, the front facing +y (the back, against a wall, at -y). Rotationally symmetric
families are built about the local z axis so that their symmetry label (C2, C4, C-infinity)
holds for the geometry; ``tests/synth/test_models.py`` checks every family.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rio3d.synth.furniture.appliances import (
    kettle,
    microwave,
    refrigerator,
    sink,
    toilet,
    tv,
    washing_machine,
)
from rio3d.synth.furniture.base import ObjectModel, Part, SupportSurface
from rio3d.synth.furniture.beds import bed, sofa, sofa_loose
from rio3d.synth.furniture.cushions import bean_bag, clothes, cushion, ottoman, pillow
from rio3d.synth.furniture.items import (
    backpack,
    bag,
    basket,
    book_stack,
    box_item,
    box_lidded,
    floor_lamp,
    laptop,
    monitor,
    plant,
    shoes,
    suitcase,
    table_lamp,
    trash_bin,
    trash_can,
    vase,
)
from rio3d.synth.furniture.seating import (
    armchair,
    bench,
    chair,
    chair_armed,
    dining_chair,
    office_chair,
    stool_round,
    stool_square,
)
from rio3d.synth.furniture.structure import blanket, curtain, door, doorframe, window
from rio3d.synth.furniture.tables import (
    cabinet,
    coffee_table,
    commode,
    desk,
    nightstand,
    shelf,
    side_table,
    table_rect,
    table_round,
    table_square,
    table_trestle,
    tv_stand,
    wardrobe,
)
from rio3d.synth.furniture.wall import picture, radiator

FAMILIES: dict[str, Callable[[np.random.Generator], ObjectModel]] = {
    f.__name__: f for f in (
        chair, dining_chair, office_chair, armchair, stool_round, stool_square, bench,
        table_rect, coffee_table, table_square, table_round, side_table, desk, shelf, cabinet,
        nightstand, commode, wardrobe, tv_stand, bed, sofa, refrigerator, toilet, sink, tv,
        washing_machine, pillow, cushion, bean_bag, ottoman, box_item, trash_can, floor_lamp,
        table_lamp, plant, bag, backpack, suitcase, laptop, blanket, curtain, door, doorframe,
        window, book_stack, monitor, vase, shoes, basket,
        # generator version 5
        picture, radiator, clothes, microwave, kettle, box_lidded, trash_bin, chair_armed,
        sofa_loose, table_trestle,
    )
}
"""Every model family by name; each returns a fresh model drawn from a generator."""


def make_model(family: str, seed: int) -> ObjectModel:
    """Draw a model of a family from a seed (the same seed gives the same model)."""
    m = FAMILIES[family](np.random.default_rng(seed))
    m.seed = seed
    return m

__all__ = ["FAMILIES", "ObjectModel", "Part", "SupportSurface", "make_model", *FAMILIES]
