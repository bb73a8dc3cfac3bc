import numpy as np
import pytest

from rio3d.geometry.rotations import axis_angle_matrix, rotation_z
from rio3d.geometry.symmetry import (
    Symmetry,
    closest_symmetric_rotation,
    symmetric_rotation_error_deg,
)


def test_codes():
    assert [Symmetry(c).short_name for c in range(4)] == ["none", "C2", "C4", "Cinf"]
    assert Symmetry.parse(None) is Symmetry.NONE
    with pytest.raises(ValueError):
        Symmetry.parse(7)


@pytest.mark.parametrize(("sym", "turn", "expected"), [
    (Symmetry.NONE, 90, 90), (Symmetry.C2, 180, 0), (Symmetry.C2, 90, 90),
    (Symmetry.C4, 90, 0), (Symmetry.C4, 270, 0), (Symmetry.C4, 100, 10),
    (Symmetry.C2, 170, 10), (Symmetry.CINF, 123, 0),
])
def test_turns_about_up_axis(sym, turn, expected):
    R_gt = axis_angle_matrix([0.2, 1.0, 0.3], 0.7)
    R_pred = R_gt @ rotation_z(np.radians(turn))
    assert symmetric_rotation_error_deg(R_pred, R_gt, sym) == pytest.approx(expected, abs=1e-6)


def test_cinf_counts_only_tilt():
    R_gt = rotation_z(0.4)
    R_pred = R_gt @ rotation_z(2.0) @ axis_angle_matrix([1, 0, 0], np.radians(15))
    assert symmetric_rotation_error_deg(R_pred, R_gt, Symmetry.CINF) == pytest.approx(15)
    best = closest_symmetric_rotation(R_pred, R_gt, Symmetry.CINF)
    # the closest equivalent rotation is exactly the tilt away
    from rio3d.geometry.rotations import rotation_angle_deg

    assert rotation_angle_deg(R_pred.T @ best) == pytest.approx(15)
