"""The predictions file: what a method submits to the evaluator.

::

    {"predictions": [
        {"reference": "<reference scan id>", "rescan": "<rescan id>", "instance": 12,
         "transform": [16 numbers, column-major, reference-to-rescan as in 3RScan.json],
         "score": 0.83}
    ]}

``score`` is optional (higher is more confident). Where a file holds several predictions for
one (rescan, instance), the one with the highest score counts (the first, without scores).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rio3d.dataset.conventions import matrix_from_json, matrix_to_json
from rio3d.errors import DatasetError
from rio3d.utils.io import load_json, write_json_atomic


@dataclass
class Prediction:
    """One predicted pose."""

    reference: str
    rescan: str
    instance: int
    transform: np.ndarray
    score: float | None = None

    def to_json(self) -> dict:
        d = {"reference": self.reference, "rescan": self.rescan, "instance": int(self.instance),
             "transform": matrix_to_json(self.transform)}
        if self.score is not None:
            d["score"] = float(self.score)
        return d


def parse_predictions(data: object, path: Path) -> list[Prediction]:
    """Parse the decoded content of a predictions file."""
    if not isinstance(data, dict) or not isinstance(data.get("predictions"), list):
        raise DatasetError(path, "expected an object with a 'predictions' list")
    out = []
    for i, p in enumerate(data["predictions"]):
        w = f"predictions[{i}]"
        if not isinstance(p, dict):
            raise DatasetError(path, f"{w}: expected an object")
        for k, kind in (("reference", str), ("rescan", str)):
            if not isinstance(p.get(k), kind):
                raise DatasetError(path, f"{w}.{k}: expected a scan id string")
        inst = p.get("instance")
        if isinstance(inst, bool) or not isinstance(inst, int):
            raise DatasetError(path, f"{w}.instance: expected an integer instance id")
        T = matrix_from_json(p.get("transform"), path=path, where=f"{w}.transform")
        score = p.get("score")
        if score is not None and (isinstance(score, bool) or not isinstance(score, int | float)
                                  or not np.isfinite(score)):
            raise DatasetError(path, f"{w}.score: expected a number")
        out.append(Prediction(p["reference"], p["rescan"], inst, T,
                              None if score is None else float(score)))
    return out


def read_predictions(path: str | Path) -> list[Prediction]:
    """Read a predictions file."""
    path = Path(path)
    return parse_predictions(load_json(path), path)


def write_predictions(path: str | Path, predictions: list[Prediction]) -> None:
    """Write a predictions file atomically."""
    write_json_atomic(path, {"predictions": [p.to_json() for p in predictions]}, indent=1)
