"""``semseg.v2.json``: the instance annotations (segGroups with labels and oriented boxes)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rio3d.errors import DatasetError
from rio3d.utils.io import load_json, write_json_atomic


@dataclass
class OrientedBox:
    """An oriented bounding box.

    Attributes:
        centroid: ``(3,)`` centre.
        axes_lengths: ``(3,)`` full side lengths along the axes.
        axes: ``(3, 3)`` with the unit axes as COLUMNS. The file's ``normalizedAxes`` holds the
            three axes one after another, so ``axes = reshape(normalizedAxes, (3, 3)).T``.
    """

    centroid: np.ndarray
    axes_lengths: np.ndarray
    axes: np.ndarray

    def to_json(self) -> dict:
        return {"centroid": [float(x) for x in self.centroid],
                "axesLengths": [float(x) for x in self.axes_lengths],
                "normalizedAxes": [float(x) for x in np.asarray(self.axes).T.reshape(9)]}

    @staticmethod
    def from_points(points: np.ndarray) -> OrientedBox:
        """The gravity-aligned box of points: vertical axis +z, the other two from the
        principal directions of the points' footprint."""
        p = np.asarray(points, dtype=np.float64)
        xy = p[:, :2] - p[:, :2].mean(axis=0)
        if len(p) >= 3:
            w, V = np.linalg.eigh(xy.T @ xy)
            a = V[:, int(np.argmax(w))]
        else:
            a = np.array([1.0, 0.0])
        ax = np.array([a[0], a[1], 0.0])
        ay = np.array([-a[1], a[0], 0.0])
        axes = np.stack([ax, ay, [0.0, 0.0, 1.0]], axis=1)
        local = p @ axes
        lo, hi = local.min(axis=0), local.max(axis=0)
        return OrientedBox(axes @ ((lo + hi) / 2), hi - lo, axes)


@dataclass
class SegGroup:
    """One annotated instance of a scan."""

    id: int
    object_id: int
    label: str
    segments: list[int] = field(default_factory=list)
    obb: OrientedBox | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class SemSeg:
    """The content of ``semseg.v2.json``."""

    scan_id: str
    groups: list[SegGroup]
    extra: dict[str, Any] = field(default_factory=dict)

    def by_object_id(self) -> dict[int, SegGroup]:
        return {g.object_id: g for g in self.groups}

    def label_of(self, object_id: int) -> str | None:
        g = self.by_object_id().get(object_id)
        return None if g is None else g.label


def _vec(v: Any, n: int, path: Path, where: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        raise DatasetError(path, f"{where}: expected {n} numbers")
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise DatasetError(path, f"{where}: expected {n} numbers") from None
    if not np.all(np.isfinite(a)):
        raise DatasetError(path, f"{where}: not finite")
    return a


def parse_semseg(data: Any, path: Path) -> SemSeg:
    """Parse the decoded content of ``semseg.v2.json``."""
    if not isinstance(data, dict):
        raise DatasetError(path, "expected a JSON object")
    groups_raw = data.get("segGroups")
    if not isinstance(groups_raw, list):
        raise DatasetError(path, "missing 'segGroups' list")
    groups = []
    for i, g in enumerate(groups_raw):
        w = f"segGroups[{i}]"
        if not isinstance(g, dict):
            raise DatasetError(path, f"{w}: expected an object")
        oid = g.get("objectId", g.get("id"))
        if isinstance(oid, bool) or not isinstance(oid, int):
            raise DatasetError(path, f"{w}: missing integer 'objectId'")
        gid = g.get("id", oid)
        if isinstance(gid, bool) or not isinstance(gid, int):
            raise DatasetError(path, f"{w}.id: expected an integer")
        label = g.get("label", "")
        if not isinstance(label, str):
            raise DatasetError(path, f"{w}.label: expected a string")
        segs = g.get("segments", [])
        if not isinstance(segs, list):
            raise DatasetError(path, f"{w}.segments: expected a list")
        obb = None
        if "obb" in g:
            o = g["obb"]
            if not isinstance(o, dict):
                raise DatasetError(path, f"{w}.obb: expected an object")
            for k in ("centroid", "axesLengths", "normalizedAxes"):
                if k not in o:
                    raise DatasetError(path, f"{w}.obb: missing {k!r}")
            obb = OrientedBox(_vec(o["centroid"], 3, path, f"{w}.obb.centroid"),
                              _vec(o["axesLengths"], 3, path, f"{w}.obb.axesLengths"),
                              _vec(o["normalizedAxes"], 9, path,
                                   f"{w}.obb.normalizedAxes").reshape(3, 3).T)
        extra = {k: v for k, v in g.items()
                 if k not in ("id", "objectId", "label", "segments", "obb")}
        groups.append(SegGroup(gid, oid, label, segs, obb, extra))
    scan_id = data.get("scan_id", data.get("sceneId", ""))
    if not isinstance(scan_id, str):
        raise DatasetError(path, "'scan_id' must be a string")
    extra = {k: v for k, v in data.items() if k not in ("scan_id", "segGroups")}
    return SemSeg(scan_id, groups, extra)


def read_semseg(path: str | Path) -> SemSeg:
    """Read ``semseg.v2.json``."""
    path = Path(path)
    return parse_semseg(load_json(path), path)


def semseg_to_json(s: SemSeg) -> dict:
    groups = []
    for g in s.groups:
        d: dict[str, Any] = {"id": g.id, "objectId": g.object_id, "label": g.label,
                             "segments": list(g.segments)}
        if g.obb is not None:
            d["obb"] = g.obb.to_json()
        d.update(g.extra)
        groups.append(d)
    return {"scan_id": s.scan_id, **s.extra, "segGroups": groups}


def write_semseg(path: str | Path, s: SemSeg) -> None:
    """Write ``semseg.v2.json`` atomically."""
    write_json_atomic(path, semseg_to_json(s), indent=None)
