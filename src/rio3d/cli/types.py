"""Argument types shared by the commands: counts that must be positive, and the like."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from rio3d.dataset.root import SPLIT_NAMES

__all__ = ["SPLIT_NAMES", "angle_degrees", "non_negative_float", "non_negative_int",
           "positive_float", "positive_int", "share"]


def _bounded(kind: type, lo: float, inclusive: bool, what: str, hi: float | None = None
             ) -> Callable[[str], float]:
    """An argparse type: ``kind(text)``, refused below ``lo`` (or at it, unless
    ``inclusive``), and above ``hi`` where given."""

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if hi is not None and not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must lie from {lo:g} to {hi:g}, got {v}")
        if v < lo or (v == lo and not inclusive):
            bound = f"at least {lo}" if inclusive else f"above {lo}"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {v}")
        return v

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


positive_int = _bounded(int, 1, True, "a whole number")
"""An integer of at least 1."""
non_negative_int = _bounded(int, 0, True, "a whole number")
"""An integer of at least 0."""
non_negative_float = _bounded(float, 0.0, True, "a number")
"""A number of at least 0."""
positive_float = _bounded(float, 0.0, False, "a number")
"""A number above 0."""
angle_degrees = _bounded(float, 0.0, True, "a number of degrees from 0 to 180", hi=180.0)
"""An angle from 0 to 180 degrees (0 often means: off)."""
share = _bounded(float, 0.0, True, "a number from 0 to 1", hi=1.0)
"""A number from 0 to 1."""
