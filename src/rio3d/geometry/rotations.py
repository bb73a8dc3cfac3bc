"""Rotation matrices, their angles, and the tilt of the vertical axis."""

from __future__ import annotations

import numpy as np

UP = np.array([0.0, 0.0, 1.0])


def rotation_z(angle_rad: float | np.ndarray) -> np.ndarray:
    """Rotation about +z by ``angle_rad`` (a scalar gives 3x3, an array gives ``(N, 3, 3)``)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((*a.shape, 3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s
    R[..., 1, 0] = s
    R[..., 1, 1] = c
    R[..., 2, 2] = 1.0
    return R


def yaw_rad(R: np.ndarray) -> float:
    """The turn about +z of a rotation that (nearly) keeps the vertical: the angle of the
    image of +x in the horizontal plane, in radians, in (-pi, pi]."""
    R = np.asarray(R, dtype=np.float64)
    return float(np.arctan2(R[1, 0], R[0, 0]))


def quarter_residual_rad(angle_rad: float) -> float:
    """``angle_rad`` less the nearest multiple of a quarter turn: in [-pi/4, pi/4)."""
    q = np.pi / 2
    return float((angle_rad + q / 2) % q - q / 2)


def axis_angle_matrix(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation about a (not necessarily unit) axis by ``angle_rad``, by Rodrigues' formula."""
    axis = np.asarray(axis, dtype=np.float64)
    n = np.linalg.norm(axis)
    if n < 1e-12:
        return np.eye(3)
    k = axis / n
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1 - np.cos(angle_rad)) * (K @ K)


def rotation_angle_deg(R: np.ndarray) -> np.ndarray | float:
    """Angle in degrees of a rotation (or a batch ``(..., 3, 3)``), in [0, 180].

    Computed as ``atan2(|axis * sin|, cos)`` from the skew and trace parts, which stays
    accurate for angles near 0 and 180 degrees, unlike ``arccos`` of the trace alone.
    """
    R = np.asarray(R, dtype=np.float64)
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    skew = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                     R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    sin = np.linalg.norm(skew, axis=-1) / 2.0
    ang = np.degrees(np.arctan2(sin, cos))
    return float(ang) if np.ndim(ang) == 0 else ang


def tilt_angle_deg(R: np.ndarray) -> np.ndarray | float:
    """Angle in degrees by which a rotation tilts the vertical axis +z."""
    R = np.asarray(R, dtype=np.float64)
    z = R[..., :, 2]  # the image of +z
    ang = np.degrees(np.arctan2(np.hypot(z[..., 0], z[..., 1]), z[..., 2]))
    return float(ang) if np.ndim(ang) == 0 else ang


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation drawn uniformly from SO(3) (via a random unit quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
