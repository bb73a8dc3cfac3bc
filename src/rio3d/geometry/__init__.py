"""Rigid-body geometry shared by every stage: transforms, Kabsch, rotation errors."""

from rio3d.geometry.procrustes import kabsch
from rio3d.geometry.rotations import (
    axis_angle_matrix,
    rotation_angle_deg,
    rotation_z,
    tilt_angle_deg,
)
from rio3d.geometry.symmetry import (
    Symmetry,
    closest_symmetric_rotation,
    symmetric_rotation_error_deg,
)
from rio3d.geometry.transforms import (
    apply_transform,
    invert_transform,
    make_transform,
    transform_normals,
)

__all__ = [
    "Symmetry",
    "apply_transform",
    "axis_angle_matrix",
    "closest_symmetric_rotation",
    "invert_transform",
    "kabsch",
    "make_transform",
    "rotation_angle_deg",
    "rotation_z",
    "symmetric_rotation_error_deg",
    "tilt_angle_deg",
    "transform_normals",
]
