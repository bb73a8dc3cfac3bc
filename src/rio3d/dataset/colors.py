"""The colours 3RScan files give instances: ``ply_color`` in ``objects.json`` and the vertex
colours of the labels PLY (stable and distinct per instance id)."""

from __future__ import annotations

import colorsys

import numpy as np


def instance_color(instance: int) -> tuple[int, int, int]:
    """A stable, distinct colour for an instance id (golden-ratio hues); 0 is grey."""
    if instance <= 0:
        return (150, 150, 150)
    h = (instance * 0.618033988749895) % 1.0
    s = 0.55 + 0.35 * ((instance * 7) % 3) / 2
    v = 0.75 + 0.2 * ((instance * 5) % 2)
    r, g, b = colorsys.hsv_to_rgb(h, s, v)
    return int(r * 255), int(g * 255), int(b * 255)


def instance_colors(ids: np.ndarray) -> np.ndarray:
    """``(N, 3)`` uint8 colours of instance ids."""
    ids = np.asarray(ids)
    uniq, inv = np.unique(ids, return_inverse=True)
    table = np.array([instance_color(int(i)) for i in uniq], np.uint8).reshape(-1, 3)
    return table[inv.reshape(-1)]


def hex_color(rgb: tuple[int, int, int]) -> str:
    """``#rrggbb``."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)
