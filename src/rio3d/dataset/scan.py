"""One scan folder of a 3RScan dataset, its files loaded lazily on first use."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np

from rio3d.dataset.obj import Mesh, read_obj
from rio3d.dataset.ply import LabelledMesh, read_labels_ply
from rio3d.dataset.semseg import OrientedBox, SemSeg, read_semseg
from rio3d.dataset.sequence import Sequence
from rio3d.errors import DatasetError

MESH_FILE = "mesh.refined.v2.obj"
MTL_FILE = "mesh.refined.mtl"
LABELS_FILE = "labels.instances.annotated.v2.ply"
SEMSEG_FILE = "semseg.v2.json"
SEQUENCE_DIR = "sequence"
SEQUENCE_ZIP = "sequence.zip"


class Scan:
    """A scan folder: ``mesh.refined.v2.obj``, the labels PLY, ``semseg.v2.json``, the sequence.

    Nothing is read until an attribute is used; each file is read once.
    """

    def __init__(self, path: str | Path, scan_id: str | None = None) -> None:
        self.path = Path(path)
        self.scan_id = scan_id or self.path.name

    def __repr__(self) -> str:
        return f"Scan({self.scan_id!r}, path={str(self.path)!r})"

    @property
    def exists(self) -> bool:
        return self.path.is_dir()

    def _require(self) -> None:
        if not self.path.is_dir():
            raise DatasetError(self.path, "scan folder not found")

    @cached_property
    def mesh(self) -> Mesh:
        """``mesh.refined.v2.obj`` (a mesh, or a point cloud when it has no faces)."""
        self._require()
        return read_obj(self.path / MESH_FILE)

    @cached_property
    def vertex_colors(self) -> np.ndarray | None:
        """``(N, 3)`` uint8 colours of the mesh's vertices: the OBJ's own, else sampled from
        its texture (``mesh.refined.mtl`` and the image it names), else None."""
        from rio3d.dataset.texture import mesh_vertex_colors

        return mesh_vertex_colors(self.mesh, self.path, MTL_FILE)

    @cached_property
    def labels(self) -> LabelledMesh:
        """``labels.instances.annotated.v2.ply`` with every vertex property."""
        self._require()
        return read_labels_ply(self.path / LABELS_FILE)

    @cached_property
    def semseg(self) -> SemSeg:
        """``semseg.v2.json``."""
        self._require()
        return read_semseg(self.path / SEMSEG_FILE)

    @property
    def has_sequence(self) -> bool:
        return (self.path / SEQUENCE_DIR).is_dir() or (self.path / SEQUENCE_ZIP).is_file()

    def sequence(self) -> Sequence:
        """Open the RGB-D sequence (``sequence/`` or ``sequence.zip``)."""
        self._require()
        return Sequence.open(self.path)

    def instance_labels(self) -> dict[int, str]:
        """Instance id -> label name, from ``semseg.v2.json``."""
        return {g.object_id: g.label for g in self.semseg.groups}

    def instance_box(self, instance: int) -> OrientedBox | None:
        """The annotated oriented box of an instance (``segGroups[].obb``), or None when its
        group has no box or the scan does not annotate the instance."""
        for g in self.semseg.groups:
            if g.object_id == instance and g.obb is not None:
                return g.obb
        return None

    def instance_points(self, instance: int) -> np.ndarray:
        """The labelled vertices of one instance, ``(M, 3)`` float64."""
        return self.labels.instance_points(instance)

    def instance_centre(self, instance: int) -> np.ndarray:
        """Mean of the instance's labelled vertices.

        Raises:
            DatasetError: the instance has no labelled vertex in this scan.
        """
        pts = self.instance_points(instance)
        if len(pts) == 0:
            raise DatasetError(self.path / LABELS_FILE, f"instance {instance} has no labelled "
                                                        "vertex")
        return pts.mean(axis=0)
