"""Rotational symmetry about an object's up axis, and the symmetry-aware rotation error.

3RScan labels each changed object with a symmetry code about its up axis, the +z axis of
the reference scan through the object: 0 none, 1 C2 (180 degree steps), 2 C4 (90 degree
steps), 3 C-infinity (any turn). Two poses of a symmetric object that differ by such a turn
(applied in the reference frame, before the object's motion) are the same pose.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from rio3d.geometry.rotations import rotation_angle_deg, rotation_z, tilt_angle_deg


class Symmetry(IntEnum):
    """3RScan symmetry codes."""

    NONE = 0
    C2 = 1
    C4 = 2
    CINF = 3

    @property
    def order(self) -> int | None:
        """Number of equivalent turns (1, 2, 4), or None for C-infinity."""
        return {0: 1, 1: 2, 2: 4, 3: None}[int(self)]

    @property
    def short_name(self) -> str:
        return {0: "none", 1: "C2", 2: "C4", 3: "Cinf"}[int(self)]

    @classmethod
    def parse(cls, code: int | None) -> Symmetry:
        """Accept an int code; ``None`` (a missing label) means no symmetry."""
        if code is None:
            return cls.NONE
        try:
            return cls(int(code))
        except ValueError as exc:
            raise ValueError(f"unknown symmetry code {code!r} (expected 0, 1, 2 or 3)") from exc


def closest_symmetric_rotation(R_pred: np.ndarray, R_gt: np.ndarray,
                               symmetry: Symmetry | int) -> np.ndarray:
    """The rotation ``R_gt @ Rz(a)``, equivalent to ``R_gt`` under the symmetry, closest to
    ``R_pred``.

    For C2 and C4 this is the best of the discrete turns, for C-infinity the best turn in
    closed form: ``a = atan2(Q01 - Q10, Q00 + Q11)`` with ``Q = R_pred^T R_gt`` maximises
    ``trace(Q Rz(a))``.
    """
    sym = Symmetry.parse(int(symmetry))
    R_pred = np.asarray(R_pred, dtype=np.float64)
    R_gt = np.asarray(R_gt, dtype=np.float64)
    if sym is Symmetry.NONE:
        return R_gt
    if sym is Symmetry.CINF:
        Q = R_pred.T @ R_gt
        a = np.arctan2(Q[0, 1] - Q[1, 0], Q[0, 0] + Q[1, 1])
        return R_gt @ rotation_z(a)
    n = sym.order
    cands = R_gt @ rotation_z(2 * np.pi * np.arange(n) / n)
    errs = rotation_angle_deg(np.swapaxes(cands, -1, -2) @ R_pred)
    return cands[int(np.argmin(errs))]


def symmetric_rotation_error_deg(R_pred: np.ndarray, R_gt: np.ndarray,
                                 symmetry: Symmetry | int) -> float:
    """Rotation error in degrees, the angle of ``R_pred^-1 R_gt`` minimised over the symmetry.

    For C-infinity only the tilt between the predicted and true up axes counts.
    """
    sym = Symmetry.parse(int(symmetry))
    if sym is Symmetry.CINF:
        Q = np.asarray(R_pred, dtype=np.float64).T @ np.asarray(R_gt, dtype=np.float64)
        return float(tilt_angle_deg(Q))
    R_best = closest_symmetric_rotation(R_pred, R_gt, sym)
    return float(rotation_angle_deg(np.asarray(R_pred).T @ R_best))
