import numpy as np
import pytest

from rio3d.benchmark.metrics import PoseError, best_pose_error, pose_error, summarize
from rio3d.dataset.conventions import GroundTruthPose
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.symmetry import Symmetry
from rio3d.geometry.transforms import make_transform


def about(c, deg, shift=(0, 0, 0)):
    R = rotation_z(np.radians(deg))
    return make_transform(R, np.asarray(c) - R @ np.asarray(c) + np.asarray(shift))


def test_c4_turned_90_has_zero_error_in_both_modes():
    c = np.array([5.0, 3.0, 0.4])
    gt = about(c, 30, (1, 0, 0))
    pred = gt @ about(c, 90)  # the object turned by a quarter about its own up axis
    for mode in ("centre", "literal"):
        r, t = pose_error(pred, gt, Symmetry.C4, c, mode)
        assert r == pytest.approx(0, abs=1e-6) and t == pytest.approx(0, abs=1e-9)
    r, t = pose_error(pred, gt, Symmetry.NONE, c, "centre")
    assert r == pytest.approx(90)


def test_literal_and_centre_differ_far_from_origin():
    c = np.array([10.0, 0.0, 0.0])  # 10 m from the origin
    gt = np.eye(4)
    pred = about(c, 5)  # 5 degrees about the object's own centre
    r, t_centre = pose_error(pred, gt, Symmetry.NONE, c, "centre")
    _, t_lit = pose_error(pred, gt, Symmetry.NONE, c, "literal")
    assert r == pytest.approx(5)
    assert t_centre == pytest.approx(0, abs=1e-9)
    assert t_lit == pytest.approx(2 * 10 * np.sin(np.radians(2.5)))  # about 0.87 m
    # a pure translation error is the same in both modes
    shift = make_transform(translation=[0.05, 0, 0])
    assert pose_error(shift, gt, 0, c, "centre")[1] == pytest.approx(0.05)
    assert pose_error(shift, gt, 0, c, "literal")[1] == pytest.approx(0.05)
    with pytest.raises(ValueError):
        pose_error(shift, gt, 0, c, "nope")


def test_twin_pose_counts_as_correct():
    c = np.zeros(3)
    own = make_transform(translation=[1, 0, 0])
    twin = make_transform(translation=[0, 1, 0])
    gts = [GroundTruthPose(own, 2), GroundTruthPose(twin, 3)]
    e = best_pose_error(twin, gts, Symmetry.NONE, c)
    assert e.via == 3 and e.translation_m == 0 and e.correct((0.1, 10))
    with pytest.raises(ValueError):
        best_pose_error(twin, [], 0, c)


def test_summary_format_and_medians():
    errs = [PoseError(5, 0.05, 1), PoseError(15, 0.15, 2), PoseError(30, 0.01, 3), None]
    classes = ["seating", "seating", "items", None]
    s = summarize(errs, classes)
    assert s["instances"] == 4
    assert s["at_10cm_10deg"] == {"recall": 25.0, "mre_deg": 5.0, "mte_m": 0.05}
    assert s["at_20cm_20deg"]["recall"] == 50.0
    assert s["at_20cm_20deg"]["mre_deg"] == pytest.approx(10.0)
    per = s["per_class_at_20cm_20deg"]
    assert list(per) == ["seating", "table / cabinet", "bed / sofa", "appliances", "cushions",
                         "items", "structure", "average"]
    assert per["seating"] == 100.0 and per["items"] == 0.0 and per["bed / sofa"] is None
    assert per["average"] == 50.0
    empty = summarize([], [])
    assert empty["at_10cm_10deg"] == {"recall": 0.0, "mre_deg": None, "mte_m": None}
