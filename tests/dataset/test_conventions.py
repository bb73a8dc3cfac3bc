import numpy as np
import pytest

from rio3d.dataset.conventions import (
    ambiguity_twins,
    instance_pose_in_rescan,
    matrix_from_json,
    matrix_to_json,
    pose_from_text,
    pose_to_text,
    valid_ground_truth_poses,
)
from rio3d.dataset.meta import AmbiguityPair, Rescan, RigidEntry, Scene
from rio3d.errors import DatasetError
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform


def test_column_major_reads_back_as_the_motion():
    # A motion of +2 m along x, written column-major: translation at indices 12, 13, 14.
    values = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 0, 0, 1]
    T = matrix_from_json(values)
    np.testing.assert_allclose(apply_transform(T, np.zeros((1, 3))), [[2, 0, 0]])
    assert matrix_to_json(T) == [float(v) for v in values]


def test_column_major_rotation_direction():
    T = make_transform(rotation_z(np.pi / 2), [1, 2, 3])
    back = matrix_from_json(matrix_to_json(T))
    np.testing.assert_allclose(back, T)
    # read row-major by mistake, the translation would vanish: guard against that bug
    wrong = np.asarray(matrix_to_json(T)).reshape(4, 4)
    assert np.allclose(wrong[:3, 3], 0)


@pytest.mark.parametrize("bad", [[1] * 15, "x", [1] * 15 + ["a"], [1] * 15 + [float("nan")],
                                 None, [True] * 16])
def test_matrix_errors_name_the_file(bad, tmp_path):
    with pytest.raises(DatasetError) as ei:
        matrix_from_json(bad, path=tmp_path / "3RScan.json", where="scans[0].transform")
    assert "3RScan.json" in str(ei.value)
    assert "scans[0].transform" in str(ei.value)


def test_pose_text_roundtrip():
    T = make_transform(rotation_z(0.3), [1, -2, 0.5])
    np.testing.assert_allclose(pose_from_text(pose_to_text(T)), T, atol=1e-8)
    # row-major: translation in the last column of the text rows
    assert pose_to_text(T).splitlines()[0].split()[-1] == "1"
    with pytest.raises(DatasetError):
        pose_from_text("1 2 3")


def _scene():
    M = make_transform(rotation_z(0.5), [1, 2, 0])
    moved = make_transform(rotation_z(1.0), [3, 0, 0])
    A = make_transform(translation=[0.5, 0, 0])  # maps 2 onto 3
    B = make_transform(translation=[0, 0.5, 0])  # maps 2 onto 4
    resc = Rescan("r", M, [RigidEntry(2, 2, transform=moved)], nonrigid=[7], removed=[4])
    return Scene("ref", "train", [resc], [[AmbiguityPair(2, 3, A), AmbiguityPair(2, 4, B)]]), \
        M, moved, A, B


def test_unmoved_object_pose_is_inverse_scan_transform():
    scene, M, *_ = _scene()
    np.testing.assert_allclose(instance_pose_in_rescan(scene.scans[0], 9), invert_transform(M))
    assert instance_pose_in_rescan(scene.scans[0], 4) is None  # removed
    assert instance_pose_in_rescan(scene.scans[0], 7) is None  # non-rigid


def test_ambiguity_graph_composes_paths():
    scene, _, _, A, B = _scene()
    twins = ambiguity_twins(scene, 3)
    # 3 -> 2 is inv(A); 3 -> 4 is B @ inv(A)
    np.testing.assert_allclose(twins[2], invert_transform(A))
    np.testing.assert_allclose(twins[4], B @ invert_transform(A))


def test_valid_poses_include_twins_present_in_rescan():
    scene, M, moved, A, _ = _scene()
    poses = valid_ground_truth_poses(scene, scene.scans[0], 3)
    vias = [p.via for p in poses]
    assert vias == [3, 2]  # twin 4 was removed
    np.testing.assert_allclose(poses[0].transform, invert_transform(M))
    # placing 3 where 2 went: 3 -> 2 (inv A), then 2's motion
    np.testing.assert_allclose(poses[1].transform, moved @ invert_transform(A))


def test_stripped_transforms_give_no_ground_truth():
    resc = Rescan("r", None, [RigidEntry(2, 2)])
    scene = Scene("ref", "test", [resc])
    assert valid_ground_truth_poses(scene, resc, 2) == []
    assert valid_ground_truth_poses(scene, resc, 5) == []
