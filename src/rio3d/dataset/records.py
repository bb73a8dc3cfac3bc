"""The records of ``3RScan.json`` as Python objects: scenes, rescans, rigid entries and
ambiguity pairs. Plain data; :mod:`rio3d.dataset.meta` reads and writes them and
:mod:`rio3d.dataset.conventions` says what their transforms mean."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rio3d.geometry.symmetry import Symmetry


@dataclass
class RigidEntry:
    """A rigidly moved instance of a rescan (one element of ``scans[i].rigid``)."""

    instance_reference: int
    instance_rescan: int
    symmetry: Symmetry = Symmetry.NONE
    transform: np.ndarray | None = None
    """Reference-to-rescan 4x4 transform, None when stripped (test split)."""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class Rescan:
    """One rescan of a scene (one element of ``scans``)."""

    scan_id: str
    transform: np.ndarray | None = None
    """Rescan-to-reference 4x4 transform, None when stripped (test split)."""
    rigid: list[RigidEntry] = field(default_factory=list)
    nonrigid: list[int] = field(default_factory=list)
    removed: list[int] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def rigid_entry(self, instance: int) -> RigidEntry | None:
        """The rigid entry of a reference instance, or None if it did not move."""
        for e in self.rigid:
            if e.instance_reference == instance:
                return e
        return None


@dataclass
class AmbiguityPair:
    """``instance_source`` is interchangeable with ``instance_target``; ``transform`` maps the
    first onto the second, in reference coordinates."""

    instance_source: int
    instance_target: int
    transform: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class Scene:
    """A scene: its reference scan, its split and its rescans."""

    reference: str
    split: str
    scans: list[Rescan] = field(default_factory=list)
    ambiguity: list[list[AmbiguityPair]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def rescan(self, scan_id: str) -> Rescan:
        for r in self.scans:
            if r.scan_id == scan_id:
                return r
        raise KeyError(scan_id)

    @property
    def scan_ids(self) -> list[str]:
        """The reference scan id followed by the rescan ids."""
        return [self.reference] + [r.scan_id for r in self.scans]
