"""Reading and writing the 3RScan format, and the conventions of its transforms.

Start with :class:`Dataset` (a dataset root) and :class:`Scan` (a scan folder); the readers
and writers of each file live in their own module, and :mod:`rio3d.dataset.conventions` is
the one place that knows how 3RScan stores and composes its transforms.
"""

from rio3d.dataset.conventions import (
    GroundTruthPose,
    ambiguity_twins,
    instance_pose_in_rescan,
    matrix_from_json,
    matrix_to_json,
    valid_ground_truth_poses,
)
from rio3d.dataset.labels import RIO7_CLASSES, RIO27_CLASSES, LabelTable, label_table
from rio3d.dataset.meta import AmbiguityPair, ObjectInfo, Rescan, RigidEntry, Scene
from rio3d.dataset.obj import Mesh, read_obj, write_obj
from rio3d.dataset.ply import LabelledMesh, read_labels_ply, write_labels_ply
from rio3d.dataset.root import Dataset
from rio3d.dataset.scan import Scan
from rio3d.dataset.semseg import OrientedBox, SegGroup, SemSeg, read_semseg, write_semseg
from rio3d.dataset.sequence import Sequence, SequenceInfo

__all__ = [
    "RIO7_CLASSES",
    "RIO27_CLASSES",
    "AmbiguityPair",
    "Dataset",
    "GroundTruthPose",
    "LabelTable",
    "LabelledMesh",
    "Mesh",
    "ObjectInfo",
    "OrientedBox",
    "Rescan",
    "RigidEntry",
    "Scan",
    "Scene",
    "SegGroup",
    "SemSeg",
    "Sequence",
    "SequenceInfo",
    "ambiguity_twins",
    "instance_pose_in_rescan",
    "label_table",
    "matrix_from_json",
    "matrix_to_json",
    "read_labels_ply",
    "read_obj",
    "read_semseg",
    "valid_ground_truth_poses",
    "write_labels_ply",
    "write_obj",
    "write_semseg",
]
