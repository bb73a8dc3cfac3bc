"""Homogeneous 4x4 rigid transforms on numpy arrays.

A transform ``T`` maps a point ``p`` (a row of an ``(N, 3)`` array) to ``R @ p + t`` with
``R = T[:3, :3]`` and ``t = T[:3, 3]``. Every stage of rio3d uses these helpers rather than
writing the matrix products again.
"""

from __future__ import annotations

import numpy as np

from rio3d.geometry.rotations import rotation_z


def make_transform(rotation: np.ndarray | None = None, translation: np.ndarray | None = None
                   ) -> np.ndarray:
    """Build a 4x4 transform from a 3x3 rotation and a 3-vector (either may be omitted)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=np.float64)
    if translation is not None:
        T[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
    return T


def apply_transform(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform (or a batch ``(..., 4, 4)``) to ``(..., N, 3)`` points.

    The result has the dtype of ``points`` when it is floating point, float64 otherwise.
    """
    T = np.asarray(T)
    pts = np.asarray(points)
    out_dtype = pts.dtype if np.issubdtype(pts.dtype, np.floating) else np.float64
    R = T[..., :3, :3]
    t = T[..., None, :3, 3]
    out = np.matmul(pts.astype(np.float64, copy=False), np.swapaxes(R, -1, -2)) + t
    return out.astype(out_dtype, copy=False)


def transform_normals(T: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Rotate ``(N, 3)`` direction vectors by the rotation part of a rigid transform."""
    n = np.asarray(normals)
    out_dtype = n.dtype if np.issubdtype(n.dtype, np.floating) else np.float64
    return (n.astype(np.float64, copy=False) @ np.asarray(T)[:3, :3].T).astype(out_dtype)


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Invert a rigid transform (or a batch of them) without a general matrix inverse."""
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def is_rigid(T: np.ndarray, tol: float = 1e-4) -> bool:
    """True when ``T`` is a proper rigid transform (orthonormal rotation with det +1, last row
    0 0 0 1)."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return bool(
        np.allclose(R @ R.T, np.eye(3), atol=tol)
        and abs(np.linalg.det(R) - 1.0) < tol
        and np.allclose(T[3], [0, 0, 0, 1], atol=tol)
    )


def turn_about(centre: np.ndarray, angle: float) -> np.ndarray:
    """The 4x4 turn by ``angle`` (radians) about the vertical through ``centre``."""
    R = rotation_z(angle)
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    return make_transform(R, c - R @ c)
