"""A 3RScan dataset root: metadata opened eagerly (fast), scans lazily."""

from __future__ import annotations

from collections import OrderedDict
from functools import cached_property
from pathlib import Path

from rio3d.dataset.meta import (
    SPLIT_FILES,
    SPLITS,
    ObjectInfo,
    Rescan,
    Scene,
    load_json,
    parse_objects,
    read_scenes,
    read_split_file,
)
from rio3d.dataset.scan import Scan
from rio3d.errors import DatasetError, UsageError

META_FILE = "3RScan.json"
OBJECTS_FILE = "objects.json"
SPLITS_DIR = "splits"

OPEN_SCANS = 4
"""How many :class:`Scan` objects a :class:`Dataset` keeps open (the most recently asked
for): enough for a scene's reference and its rescans, so that what a scan has read (its
mesh, its labels) is read once while its scene is worked on, and memory stays bounded over
a long run."""

SPLIT_NAMES = (*SPLITS, "val", "all")
"""Every split name :meth:`Dataset.scenes_in` accepts (``val`` is ``validation``, ``all``
every scene)."""


class Dataset:
    """A dataset root holding ``3RScan.json``, optionally ``objects.json`` and ``splits/``,
    and one folder per scan (folders may be absent: the metadata alone can be inspected).

    Example:
        >>> ds = Dataset("/data/3RScan")                     # doctest: +SKIP
        >>> for scene, rescan in ds.pairs("validation"):      # doctest: +SKIP
        ...     ref = ds.scan(scene.reference)
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(self.root, "dataset root not found (expected a folder holding "
                                          f"{META_FILE})")
        self.scenes: list[Scene] = read_scenes(self.root / META_FILE)
        self._scene_of: dict[str, Scene] = {}
        self._rescan_of: dict[str, Rescan] = {}
        self._open: OrderedDict[str, Scan] = OrderedDict()
        for sc in self.scenes:
            self._scene_of[sc.reference] = sc
            for r in sc.scans:
                self._scene_of[r.scan_id] = sc
                self._rescan_of[r.scan_id] = r

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, scenes={len(self.scenes)})"

    # ids ------------------------------------------------------------------------------------
    @property
    def scan_ids(self) -> list[str]:
        """Every scan id (references and rescans) in file order."""
        return [sid for sc in self.scenes for sid in sc.scan_ids]

    def __contains__(self, scan_id: str) -> bool:
        return scan_id in self._scene_of

    def scene_of(self, scan_id: str) -> Scene:
        """The scene a scan id belongs to."""
        try:
            return self._scene_of[scan_id]
        except KeyError:
            raise DatasetError(self.root / META_FILE, f"unknown scan id {scan_id!r}") from None

    def rescan(self, scan_id: str) -> Rescan:
        """The ``scans`` entry of a rescan id."""
        try:
            return self._rescan_of[scan_id]
        except KeyError:
            where = "a reference scan, not a rescan" if scan_id in self._scene_of else "unknown"
            raise DatasetError(self.root / META_FILE, f"scan id {scan_id!r} is {where}") from None

    def is_reference(self, scan_id: str) -> bool:
        return scan_id in self._scene_of and scan_id not in self._rescan_of

    def scan(self, scan_id: str) -> Scan:
        """The lazily loaded scan folder of an id listed in ``3RScan.json``; the same object
        for the :data:`OPEN_SCANS` most recently asked for, so that their files are read
        once."""
        self.scene_of(scan_id)
        scan = self._open.pop(scan_id, None)
        if scan is None:
            scan = Scan(self.root / scan_id, scan_id)
        self._open[scan_id] = scan
        while len(self._open) > OPEN_SCANS:
            self._open.popitem(last=False)
        return scan

    # splits ---------------------------------------------------------------------------------
    def scenes_in(self, split: str | None = None) -> list[Scene]:
        """Scenes of a split (``train``, ``validation``, ``test``; None or ``all`` for all)."""
        if split in (None, "all"):
            return list(self.scenes)
        split = "validation" if split == "val" else split
        if split not in SPLITS:
            raise UsageError(f"unknown split {split!r}, expected one of "
                             f"{', '.join(SPLIT_NAMES)}")
        return [s for s in self.scenes if s.split == split]

    def pairs(self, split: str | None = None) -> list[tuple[Scene, Rescan]]:
        """Every (scene, rescan) pair of a split, in file order."""
        return [(s, r) for s in self.scenes_in(split) for r in s.scans]

    @cached_property
    def split_files(self) -> dict[str, list[str]]:
        """The optional ``splits/`` files: split -> reference ids (empty when absent)."""
        folder = self.root / SPLITS_DIR
        out: dict[str, list[str]] = {}
        if folder.is_dir():
            for split, name in SPLIT_FILES.items():
                if (folder / name).is_file():
                    out[split] = read_split_file(folder / name)
        return out

    # objects.json ---------------------------------------------------------------------------
    @cached_property
    def objects(self) -> dict[str, list[ObjectInfo]]:
        """The optional ``objects.json`` (scan id -> objects); empty when absent."""
        path = self.root / OBJECTS_FILE
        if not path.is_file():
            return {}
        return parse_objects(load_json(path), path)

    def instance_label(self, scan_id: str, instance: int) -> str | None:
        """The label of an instance of a scan: from its ``semseg.v2.json``, else from
        ``objects.json``; None when neither names it."""
        scan = self.scan(scan_id)
        try:
            label = scan.semseg.label_of(instance)
        except DatasetError:
            label = None
        if label is None:
            for o in self.objects.get(scan_id, []):
                if o.id == instance:
                    return o.label
        return label
