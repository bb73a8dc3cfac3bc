"""Display colours of instances in pictures (on top of the dataset's instance colours)."""

from __future__ import annotations

import numpy as np

from rio3d.dataset.colors import instance_colors

STRUCTURE_GREYS = {1: (205, 205, 200), 2: (175, 172, 165), 15: (225, 225, 225)}
"""Display colours of RIO27 wall (1), floor (2) and ceiling (15)."""


def display_colors(object_id: np.ndarray, rio27: np.ndarray | None = None) -> np.ndarray:
    """Instance colours for pictures: walls, floor and ceiling in greys so that the objects
    stand out."""
    c = instance_colors(object_id)
    if rio27 is not None:
        rio27 = np.asarray(rio27)
        for k, g in STRUCTURE_GREYS.items():
            c[rio27 == k] = g
    return c
