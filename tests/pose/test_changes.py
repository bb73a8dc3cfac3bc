"""The change masks (rio3d.pose.changes) on constructed rooms: the alignment of two scans,
which reference instance explains each rescan point, and a moved box that its unmoved twin
no longer steals."""

import numpy as np
import pytest

from rio3d.errors import UsageError
from rio3d.geometry.rotations import rotation_angle_deg, rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.changes import (
    UNEXPLAINED,
    ChangeConfig,
    SceneChanges,
    align_scans,
    detect_changes,
    explaining_instance,
    reference_side,
)


def box(lo, hi, step=0.02, inward=False):
    """Points on the faces of an axis-aligned box and their outward (or inward) normals."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts, nrm = [], []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        u = np.arange(lo[others[0]], hi[others[0]] + 1e-9, step)
        v = np.arange(lo[others[1]], hi[others[1]] + 1e-9, step)
        g = np.stack(np.meshgrid(u, v, indexing="ij"), -1).reshape(-1, 2)
        for side, value in ((-1, lo[axis]), (1, hi[axis])):
            p = np.zeros((len(g), 3))
            p[:, others[0]], p[:, others[1]], p[:, axis] = g[:, 0], g[:, 1], value
            n = np.zeros((len(g), 3))
            n[:, axis] = -side if inward else side
            pts.append(p)
            nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm)


def room():
    """A 4 x 3 m room (walls, floor and ceiling, instance 1) with a cabinet (2), a table
    top (3), a shelf (4) and two identical boxes (5 and 6); ``parts[i] = (points, normals,
    instance)``."""
    parts = [(*box((0, 0, 0), (4, 3, 2.5), 0.05, inward=True), 1),
             (*box((0.2, 0.2, 0), (0.8, 0.7, 0.9)), 2),
             (*box((2.0, 1.8, 0.7), (3.2, 2.6, 0.75)), 3),
             (*box((3.5, 0.2, 0), (3.9, 1.4, 1.8)), 4),
             (*box((1.2, 0.4, 0), (1.5, 0.6, 0.25)), 5),
             (*box((2.2, 0.4, 0), (2.5, 0.6, 0.25)), 6)]
    return parts


def cloud(parts):
    return (np.concatenate([p for p, _, _ in parts]), np.concatenate([n for _, n, _ in parts]),
            np.concatenate([np.full(len(p), i) for p, _, i in parts]))


def test_the_alignment_of_two_scans_is_found():
    pts, nrm, _ = cloud(room())
    T = make_transform(rotation_z(0.7), [0.4, -1.1, 0.02])
    found, fit = align_scans(pts, nrm, apply_transform(T, pts), nrm @ T[:3, :3].T)
    assert fit > 0.95
    assert rotation_angle_deg(found[:3, :3] @ T[:3, :3].T) < 0.5
    assert np.abs(found[:3, 3] - T[:3, 3]).max() < 0.01


@pytest.mark.parametrize("max_matches", [0, 300])
@pytest.mark.parametrize("mutual", [False, True])
def test_the_alignment_needs_few_matches(max_matches, mutual, monkeypatch):
    """A seeded choice of at most ``max_matches`` of the reference's coarse points is
    matched (0: all) and RANSAC sees only their matches; the room's alignment is found
    either way."""
    import rio3d.pose.changes as changes

    seen = []
    real = changes.ransac_rigid
    monkeypatch.setattr(changes, "ransac_rigid",
                        lambda a, b, cfg: seen.append(len(a)) or real(a, b, cfg))
    pts, nrm, _ = cloud(room())
    T = make_transform(rotation_z(-0.4), [0.3, 0.8, -0.01])
    cfg = ChangeConfig(max_matches=max_matches, mutual=mutual)
    found, fit = align_scans(pts, nrm, apply_transform(T, pts), nrm @ T[:3, :3].T, cfg)
    assert fit > 0.95
    assert rotation_angle_deg(found[:3, :3] @ T[:3, :3].T) < 0.5
    assert np.abs(found[:3, 3] - T[:3, 3]).max() < 0.01
    if max_matches:
        assert seen[0] <= max_matches
    else:
        assert seen[0] > 300
    again = align_scans(pts, nrm, apply_transform(T, pts), nrm @ T[:3, :3].T, cfg)
    assert np.array_equal(again[0], found)  # the choice is seeded


def test_merged_candidates_and_a_looser_tolerance_keep_the_alignment():
    """The defaults (candidates merged at 5 mm, the fine rounds stopping at 1e-5) give the
    alignment of candidates each refined to its own end at 1e-6, within 0.05 mm and 0.01
    degrees, with the same fitness to 1e-4."""
    pts, nrm, _ = cloud(room())
    T = make_transform(rotation_z(0.3), [-0.2, 0.5, 0.01])
    args = (pts, nrm, apply_transform(T, pts), nrm @ T[:3, :3].T)
    full, full_fit = align_scans(*args, ChangeConfig(merge=0.0, icp_tolerance=1e-6))
    found, fit = align_scans(*args)
    assert rotation_angle_deg(found[:3, :3] @ full[:3, :3].T) < 0.01
    moved = apply_transform(found, pts) - apply_transform(full, pts)
    assert np.linalg.norm(moved, axis=1).max() < 5e-5
    assert abs(fit - full_fit) < 1e-4


def test_labels_are_found_in_the_references_frame_as_in_the_rescans():
    """A rescan point is labelled in the reference's frame (by a tree of the reference built
    once for all its rescans): the labels equal those of the reference carried into the
    rescan's frame, for a turned and shifted alignment, with the tree given or not. (The
    points are jittered, as a scan's are: the room's faces share their edge points, and
    which of two equally near points is nearest is not defined.)"""
    from scipy.spatial import cKDTree

    parts = room()
    ref_pts, ref_nrm, ref_ids = cloud(parts)
    ref_pts = ref_pts + np.random.default_rng(0).normal(0, 0.002, ref_pts.shape)
    T = make_transform(rotation_z(0.9), [1.3, -0.4, 0.02])
    moved_box = apply_transform(make_transform(translation=[0, 1.5, 0]), parts[4][0])
    pts = apply_transform(T, np.concatenate([ref_pts[::3], moved_box])
                          + np.random.default_rng(1).normal(0, 0.005, (len(ref_pts[::3]) +
                                                                       len(moved_box), 3)))
    nrm = np.concatenate([ref_nrm[::3], parts[4][1]]) @ T[:3, :3].T
    cfg = ChangeConfig()
    moved, moved_n = apply_transform(T, ref_pts), ref_nrm @ T[:3, :3].T
    d, j = cKDTree(moved).query(pts, distance_upper_bound=cfg.distance)
    jj = np.where(np.isfinite(d), j, 0)
    agree = np.einsum("ij,ij->i", nrm, moved_n[jj]) >= cfg.normal_cos
    expected = np.where(np.isfinite(d) & agree, ref_ids[jj], UNEXPLAINED)
    assert 0 < np.mean(expected == UNEXPLAINED) < 0.5
    got = explaining_instance(pts, nrm, T, ref_pts, ref_nrm, ref_ids, cfg)
    side = reference_side(ref_pts, ref_nrm, cfg)
    again = explaining_instance(pts, nrm, T, ref_pts, ref_nrm, ref_ids, cfg, side.tree)
    assert np.array_equal(got, expected) and np.array_equal(again, expected)


def test_a_references_side_gives_the_alignment_computed_from_nothing():
    pts, nrm, ids = cloud(room())
    T = make_transform(rotation_z(-0.6), [0.2, 0.7, 0.0])
    args = (pts, nrm, apply_transform(T, pts), nrm @ T[:3, :3].T)
    side = reference_side(pts, nrm)
    plain, plain_fit = align_scans(*args)
    found, fit = align_scans(*args, reference=side)
    assert np.array_equal(found, plain) and fit == plain_fit
    kp, kn = args[2][::7], args[3][::7]
    a = detect_changes(pts, nrm, ids, *args[2:], kp, kn)
    b = detect_changes(pts, nrm, ids, *args[2:], kp, kn, reference=side)
    assert a is not None and b is not None
    assert np.array_equal(a.cloud_labels, b.cloud_labels)
    assert np.array_equal(a.keypoint_labels, b.keypoint_labels)


def test_each_rescan_point_is_labelled_by_what_explains_it():
    """Box 5 moved: its new faces are unexplained, box 6 is explained by itself (but for
    its bottom, where the floor's points are nearer and face the other way); turned inside
    out, it is not explained."""
    parts = room()
    ref_pts, ref_nrm, ref_ids = cloud(parts)
    move = make_transform(translation=[0, 1.5, 0])
    moved = apply_transform(move, parts[4][0])
    lab = explaining_instance(moved, parts[4][1], np.eye(4), ref_pts, ref_nrm, ref_ids)
    assert np.mean(lab == UNEXPLAINED) > 0.9  # a few floor-level points meet the floor
    lab6 = explaining_instance(parts[5][0], parts[5][1], np.eye(4), ref_pts, ref_nrm, ref_ids)
    assert np.mean(lab6 == 6) > 0.8 and set(np.unique(lab6)) == {UNEXPLAINED, 6}
    lab_flipped = explaining_instance(parts[5][0], -parts[5][1], np.eye(4), ref_pts, ref_nrm,
                                      ref_ids)
    assert np.mean(lab_flipped == UNEXPLAINED) > 0.75
    changes = SceneChanges(np.eye(4), 1.0, lab6, np.r_[lab, lab6])
    assert changes.allowed_keypoints(6).all()
    assert changes.allowed_keypoints(5).sum() == (lab6 == UNEXPLAINED).sum()
    assert changes.allowed_cloud(5).sum() == (lab == UNEXPLAINED).sum() + \
        (lab6 == UNEXPLAINED).sum()


def test_a_moved_box_is_kept_off_its_unmoved_twin():
    """Box 5 moved 1.5 m in a rescan with its own frame; its twin 6 stayed. The twin's
    place fits the box as well as its own new place; with the masks, the verifier counts
    none of the twin's surface for box 5, and box 5's matches mostly avoid the twin."""
    from rio3d.descriptors import make_descriptor
    from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
    from rio3d.pose.verify import VerifyConfig, hypothesis_scores
    from rio3d.volumes.scene import SceneGeometry

    parts = room()
    ref_pts, ref_nrm, ref_ids = cloud(parts)
    T_rescan = make_transform(rotation_z(0.3), [0.5, 0.2, 0])  # the rescan's own frame
    move = make_transform(translation=[0, 1.5, 0])
    res_parts = [(p if i != 5 else apply_transform(move, p), n, i) for p, n, i in parts]
    res_pts, res_nrm, _ = cloud(res_parts)
    res_pts, res_nrm = apply_transform(T_rescan, res_pts), res_nrm @ T_rescan[:3, :3].T
    G_ref = SceneGeometry(ref_pts, normals=ref_nrm)
    G_res = SceneGeometry(res_pts, normals=res_nrm)
    reloc = Relocalizer(make_descriptor("fpfh"), RelocalizerConfig(match_hubs=0.0))
    target = reloc.index_target(G_res)
    rpts, rnrm = G_res.cloud()
    changes = detect_changes(*G_ref.cloud(), _ids_of(G_ref.cloud()[0], ref_pts, ref_ids),
                             rpts, rnrm, target.keypoints, G_res.normals_at(target.keypoints))
    assert changes is not None and changes.fitness > 0.9
    assert rotation_angle_deg(changes.alignment[:3, :3] @ T_rescan[:3, :3].T) < 0.5

    obj, obj_n = parts[4][0], parts[4][1]
    true = T_rescan @ move
    to_twin = T_rescan @ make_transform(translation=[1.0, 0, 0])
    Ts = np.stack([true, to_twin])
    vc = VerifyConfig("free-space")
    plain = hypothesis_scores(Ts, obj, obj_n, rpts, rnrm, 0.03, vc)
    masked = hypothesis_scores(Ts, obj, obj_n, rpts, rnrm, 0.03, vc,
                               allowed=changes.allowed_cloud(5))
    assert plain.min() > 0.6 and abs(plain[0] - plain[1]) < 0.1
    assert masked[0] > 0.6 and masked[1] < 0.1

    twin = apply_transform(T_rescan, parts[5][0])

    def on_twin(tgt):
        from scipy.spatial import cKDTree

        return int((cKDTree(twin).query(tgt)[0] < 0.03).sum())

    _, [(_, tgt_plain)] = reloc.correspondences(G_ref, obj, target, 5)
    target.changes = changes
    _, [(_, tgt_masked)] = reloc.correspondences(G_ref, obj, target, 5)
    # (the few left are floor keypoints at the twin's foot, and its bottom edge)
    assert on_twin(tgt_plain) > 50 and on_twin(tgt_masked) < on_twin(tgt_plain) / 4
    _, [(_, tgt_twin)] = reloc.correspondences(G_ref, parts[5][0], target, 6)
    assert on_twin(tgt_twin) > 0  # the twin itself may still match its own surface


def _ids_of(points, ref_pts, ref_ids):
    from scipy.spatial import cKDTree

    return ref_ids[cKDTree(ref_pts).query(points)[1]]


@pytest.mark.parametrize("kwargs", [{"mode": "on"}, {"voxel": 0}, {"min_fitness": 2},
                                    {"normal_cos": -2}, {"max_matches": -1},
                                    {"coarse_spacing": 0}, {"merge": -0.001},
                                    {"icp_tolerance": 0}])
def test_settings_are_validated(kwargs):
    with pytest.raises(UsageError, match="ChangeConfig"):
        ChangeConfig(**kwargs)


def test_only_the_keypoints_an_object_may_match_are_described():
    """With the masks, the rescan's index describes the keypoints where the objects to
    find may lie, and nothing else; their matches are those of an index that described
    every keypoint. Another object is matched only to described keypoints; a cap on the
    described keypoints keeps a seeded choice of them."""
    from rio3d.descriptors import make_descriptor
    from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
    from rio3d.utils.timing import Timer
    from rio3d.volumes.scene import SceneGeometry

    parts = room()
    ref_pts, ref_nrm, ref_ids = cloud(parts)
    move = make_transform(translation=[0, 1.5, 0])
    res_pts, res_nrm, _ = cloud([(p if i != 5 else apply_transform(move, p), n, i)
                                 for p, n, i in parts])
    G_ref = SceneGeometry(ref_pts, normals=ref_nrm)
    G_res = SceneGeometry(res_pts, normals=res_nrm)
    timer = Timer()
    reloc = Relocalizer(make_descriptor("shot"), RelocalizerConfig(match_hubs=0.0), timer)
    kp = reloc.target_keypoints(G_res)
    rpts, rnrm = G_res.cloud()
    changes = detect_changes(*G_ref.cloud(), _ids_of(G_ref.cloud()[0], ref_pts, ref_ids),
                             rpts, rnrm, kp, G_res.normals_at(kp))
    rows = changes.allowed_rows([5])
    assert 0 < len(rows) < 0.5 * len(kp)
    np.testing.assert_array_equal(rows, np.flatnonzero(changes.allowed_keypoints(5)))
    full = reloc.index_target(G_res, kp)
    part = reloc.index_target(G_res, kp, rows)
    assert timer.counts["descriptors"] == len(kp) + len(rows)
    np.testing.assert_array_equal(part.described, rows)
    assert len(part.features) == len(rows)
    np.testing.assert_allclose(part.features, full.features[rows])
    full.changes = part.changes = changes
    _, [(s_full, t_full)] = reloc.correspondences(G_ref, parts[4][0], full, 5)
    _, [(s_part, t_part)] = reloc.correspondences(G_ref, parts[4][0], part, 5)
    np.testing.assert_array_equal(s_part, s_full)
    np.testing.assert_array_equal(t_part, t_full)
    # box 6 may lie on its own surface too, which was not described: only described rows
    _, [(_, t_six)] = reloc.correspondences(G_ref, parts[5][0], part, 6)
    assert len(t_six) and np.isin(t_six, kp[rows]).all(axis=1).all()
    # a cap on what is described
    reloc.cfg.keypoints.max_target = len(rows) // 2
    capped = reloc.index_target(G_res, kp, rows)
    assert len(capped.described) == len(rows) // 2 and np.isin(capped.described, rows).all()
    np.testing.assert_array_equal(capped.described,
                                  reloc.index_target(G_res, kp, rows).described)
