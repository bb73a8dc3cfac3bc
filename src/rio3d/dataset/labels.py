"""The 3RScan label table: label names with their RIO27 and RIO7 (evaluation) classes.

The table ships with the package (``rio3d/data/labels.tsv``). Lookups are by label name,
case-insensitively; unknown names map to no class.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

RIO27_CLASSES: tuple[str, ...] = (
    "wall", "floor", "cabinet", "bed", "chair", "sofa", "table", "door", "window", "counter",
    "shelf", "curtain", "pillow", "clothes", "ceiling", "fridge", "tv", "towel", "plant", "box",
    "nightstand", "toilet", "sink", "lamp", "bathtub", "object", "blanket",
)
"""RIO27 class names; the id of a class is its index + 1 (0 = none)."""

RIO7_CLASSES: tuple[str, ...] = (
    "seating", "table / cabinet", "bed / sofa", "appliances", "cushions", "items", "structure",
)
"""The seven evaluation classes of the re-localization benchmark; id = index + 1 (0 = none)."""


@dataclass(frozen=True)
class LabelInfo:
    """One row of the label table."""

    label: str
    global_id: int
    rio27_id: int
    rio7_id: int
    nyu40_id: int
    eigen13_id: int

    @property
    def rio27(self) -> str | None:
        return RIO27_CLASSES[self.rio27_id - 1] if self.rio27_id else None

    @property
    def rio7(self) -> str | None:
        return RIO7_CLASSES[self.rio7_id - 1] if self.rio7_id else None


class LabelTable:
    """Label name -> :class:`LabelInfo`, loaded once from the packaged table."""

    def __init__(self, rows: list[LabelInfo]) -> None:
        self._rows = list(rows)
        self._by_name = {r.label.lower(): r for r in rows}

    def __len__(self) -> int:
        return len(self._rows)

    def __iter__(self):
        return iter(self._rows)

    def __contains__(self, label: str) -> bool:
        return label.strip().lower() in self._by_name

    def get(self, label: str) -> LabelInfo | None:
        """The row of a label name, or None when the table does not know it."""
        return self._by_name.get(label.strip().lower())

    def __getitem__(self, label: str) -> LabelInfo:
        info = self.get(label)
        if info is None:
            raise KeyError(f"label {label!r} is not in the 3RScan label table")
        return info

    def rio7(self, label: str) -> str | None:
        """The RIO7 evaluation class of a label, or None (walls, unknown labels...)."""
        info = self.get(label)
        return info.rio7 if info else None

    def rio27(self, label: str) -> str | None:
        """The RIO27 class of a label, or None."""
        info = self.get(label)
        return info.rio27 if info else None


@lru_cache(maxsize=1)
def label_table() -> LabelTable:
    """The packaged label table (528 labels of 3RScan)."""
    text = resources.files("rio3d").joinpath("data/labels.tsv").read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    reader = csv.DictReader(lines, delimiter="\t")
    rows = [
        LabelInfo(
            label=r["label"],
            global_id=int(r["global_id"]),
            rio27_id=int(r["rio27_id"]),
            rio7_id=int(r["rio7_id"]),
            nyu40_id=int(r["nyu40_id"]),
            eigen13_id=int(r["eigen13_id"]),
        )
        for r in reader
    ]
    return LabelTable(rows)
