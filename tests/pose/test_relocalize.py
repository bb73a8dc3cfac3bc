"""The re-localizer: a target index that carries its own geometry, and each pose-stage mode
end to end on a constructed pair (the scores themselves: tests/pose/test_verify.py)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rio3d.descriptors import make_descriptor, make_descriptors
from rio3d.errors import UsageError
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
from rio3d.pose.verify import VerifyConfig
from rio3d.volumes.scene import SceneGeometry


def grid_cloud(lo, hi, step=0.02):
    axes = [np.arange(a, b + 1e-9, step) for a, b in zip(lo, hi, strict=True)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g


@pytest.mark.parametrize("verify", [VerifyConfig(), VerifyConfig("free-space", refine_top=3)])
@pytest.mark.parametrize("dof", [6, 4])
def test_localize_refines_against_the_index_it_is_given(verify, dof):
    """Index two rescans; localizing in the first uses the first's geometry, whatever was
    indexed last (the relocalizer keeps no per-target state). Every verification mode and
    hypothesis model finds the pose."""
    obj = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, 0.3)).any(1)]  # the surface of a cube
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-1, -1, -0.05), (1.5, 1.5, -0.03),
                                                        0.03)]))
    T1 = make_transform(rotation_z(0.4), [0.2, 0.1, 0.0])
    res1 = SceneGeometry(apply_transform(T1, ref.vertices))
    res2 = SceneGeometry(apply_transform(make_transform(translation=[3.0, 0, 0]),
                                         ref.vertices))
    cfg = RelocalizerConfig(verify=verify)
    cfg.ransac.dof = dof
    reloc = Relocalizer(make_descriptor("fpfh"), cfg)
    idx1 = reloc.index_target(res1)
    reloc.index_target(res2)
    assert idx1.geometry is res1
    pose = reloc.localize(ref, obj, idx1, instance=1)
    c = obj.mean(0, keepdims=True)
    assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) < 0.05
    assert pose.coarse_transform is not None and pose.correspondences is not None
    src, tgt = pose.correspondences
    assert len(src) == len(tgt) == pose.matches


def _box_turned_on_its_floor():
    """A 30 cm box's surface on a floor (the reference), and the scene turned and shifted
    (the rescan): ``(box points, reference, rescan, the transform)``."""
    obj = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, 0.3)).any(1)]
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-1, -1, -0.05), (1.5, 1.5, -0.03),
                                                        0.03)]))
    T1 = make_transform(rotation_z(-0.7), [0.3, -0.2, 0.0])
    return obj, ref, SceneGeometry(apply_transform(T1, ref.vertices)), T1


@pytest.mark.parametrize("combine", ["hypotheses", "matches"])
def test_a_combination_of_descriptors_finds_the_pose(combine):
    """fpfh+shot: both describe the same keypoints; the pose is found and the diagnostics see
    the matches of both."""
    obj, ref, res, T1 = _box_turned_on_its_floor()
    reloc = Relocalizer(make_descriptors("fpfh+shot"),
                        RelocalizerConfig(match_hubs=0.0, combine=combine,
                                          verify=VerifyConfig("free-space", refine_top=3)))
    idx = reloc.index_target(res)
    assert len(idx.all_features) == 2 and idx.all_features[1].shape[1] == 352
    kp, matches = reloc.correspondences(ref, obj, idx)
    assert len(kp) > 0
    assert len(matches) == 2
    pose = reloc.localize(ref, obj, idx, instance=2)
    c = obj.mean(0, keepdims=True)
    assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) < 0.05
    assert pose.matches == sum(len(a) for a, _ in matches)


@pytest.mark.parametrize("weigh", ["sample", "score", "both"])
def test_matches_weighed_by_how_distinctive_they_are_find_the_pose(weigh, monkeypatch):
    """With ``match_weights`` the relocalizer hands RANSAC one weight per match of each set
    (in (0, 1]), and the box on its floor is found as without them."""
    from rio3d.pose.ransac import ransac_sets

    obj, ref, res, T1 = _box_turned_on_its_floor()
    reloc = Relocalizer(make_descriptor("fpfh"),
                        RelocalizerConfig(match_hubs=0.0, match_weights=weigh))
    idx = reloc.index_target(res)
    seen = []
    monkeypatch.setattr("rio3d.pose.relocalize.ransac_sets",
                        lambda sets, *args: seen.append((sets, args)) or ransac_sets(sets, *args))
    pose = reloc.localize(ref, obj, idx, instance=2)
    (sets, args), = seen
    weights, how = args[-2], args[-1]
    assert how == weigh and len(weights) == len(sets) == 1
    assert len(weights[0]) == len(sets[0][0]) > 0
    assert (weights[0] > 0).all() and (weights[0] <= 1).all() and weights[0].std() > 0
    c = obj.mean(0, keepdims=True)
    assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) < 0.05
    # a combination whose matches join one RANSAC joins their weights too
    both = Relocalizer(make_descriptors("fpfh+shot"),
                       RelocalizerConfig(match_hubs=0.0, match_weights=weigh, combine="matches"))
    seen.clear()
    pose = both.localize(ref, obj, both.index_target(res), instance=2)
    (sets, args), = seen
    assert len(sets) == 1 and len(args[-2]) == 1 and len(args[-2][0]) == len(sets[0][0])
    assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) < 0.05
    with pytest.raises(UsageError, match="match_weights"):
        RelocalizerConfig(match_weights="ratio")
    with pytest.raises(UsageError, match="pooled"):
        RelocalizerConfig(match_weights="both", pooled_inliers=True)


def test_modes_are_validated_with_the_setting_named():
    import pytest

    from rio3d.errors import UsageError
    from rio3d.pose.config import KeypointConfig, RelocalizerConfig
    from rio3d.pose.ransac import RansacConfig
    from rio3d.volumes.scene import GeometryConfig

    with pytest.raises(UsageError, match=r"KeypointConfig\.method"):
        KeypointConfig(method="sift")
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.refine"):
        RelocalizerConfig(refine="gicp")
    with pytest.raises(UsageError, match=r"GeometryConfig\.tsdf_source"):
        GeometryConfig(tsdf_source="lidar")
    with pytest.raises(UsageError, match=r"RansacConfig\.dof"):
        RansacConfig(dof=5)
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.combine"):
        RelocalizerConfig(combine="votes")
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.fpfh_voxel"):
        RelocalizerConfig(fpfh_voxel=-0.05)
    with pytest.raises(UsageError, match="distinct"):
        make_descriptors("fpfh+fpfh")
    with pytest.raises(UsageError, match="at least one"):
        Relocalizer([])
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.candidates"):
        RelocalizerConfig(ransac=RansacConfig(candidates=5))
    cfg = RelocalizerConfig()
    cfg.refine = "nope"  # changed after it was made: the re-localizer checks it
    with pytest.raises(UsageError, match="refine"):
        Relocalizer(make_descriptor("fpfh"), cfg)


def _chair_in_a_room():
    """A chair-like L (seat and back) against a wall, on a floor: the reference, and a rescan
    in which it moved."""
    seat = grid_cloud((0, 0, 0.45), (0.4, 0.4, 0.45))
    back = grid_cloud((0, 0, 0.47), (0, 0.4, 0.85))
    obj = np.concatenate([seat, back])
    room = np.concatenate([grid_cloud((-0.6, -1, 0.02), (-0.6, 1.4, 1.5)),
                           grid_cloud((-0.5, -1, 0), (1.5, 1.4, 0))])
    T = make_transform(rotation_z(0.3), [0.1, 0.2, 0])
    ref = SceneGeometry(np.concatenate([obj, room]))
    res = SceneGeometry(np.concatenate([apply_transform(T, obj), room]))
    return obj, ref, res, T


@pytest.mark.parametrize("turns", [1, 4])
def test_turned_hypotheses_undo_a_half_turn(turns):
    """Every match agrees with the chair's pose turned half about its own vertical (the
    mistake of a descriptor that matched one face to another): only the turned hypotheses of
    ``VerifyConfig.turns`` recover the pose; without them it stays wrong (ICP alone cannot
    turn it that far)."""
    from rio3d.geometry.rotations import rotation_angle_deg
    from rio3d.geometry.transforms import turn_about

    obj, ref, res, T = _chair_in_a_room()
    c = obj.mean(axis=0)
    wrong = turn_about(apply_transform(T, c[None])[0], np.pi) @ T
    src = obj[::7]
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", turns=turns))
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
        ref, obj, [(src, apply_transform(wrong, src))], res, instance=1)
    err = float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T))
    if turns == 1:
        assert err > 20  # wrong at the benchmark's loosest threshold
    else:
        assert err < 3
        moved = apply_transform(pose.transform, c[None]) - apply_transform(T, c[None])
        assert np.linalg.norm(moved) < 0.03


@pytest.mark.parametrize("pivot", ["origin", "centroid"])
def test_icp_about_the_centroid_undoes_a_quarter_turn(pivot):
    """From the chair's pose turned a quarter about its own vertical, with no turned
    hypotheses, ICP about the chair's centroid (the default) turns it back; about the
    frame's origin, whose first-order steps misplace a turn of the chair away from it, it
    stops part of the way."""
    from rio3d.geometry.rotations import rotation_angle_deg
    from rio3d.geometry.transforms import turn_about

    obj, ref, res, T = _chair_in_a_room()
    c = obj.mean(axis=0)
    wrong = turn_about(apply_transform(T, c[None])[0], np.pi / 2) @ T
    src = obj[::7]
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", turns=1), icp_pivot=pivot)
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
        ref, obj, [(src, apply_transform(wrong, src))], res, instance=1)
    err = float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T))
    assert (err < 1) if pivot == "centroid" else (err > 20)


def test_first_per_source_keeps_the_nearest_k_of_each():
    from rio3d.pose.matching import first_per_source

    si = np.array([0, 0, 0, 2, 2, 5])
    ti = np.array([7, 8, 9, 1, 2, 3])
    a, b = first_per_source(si, ti, 2)
    assert a.tolist() == [0, 0, 2, 2, 5] and b.tolist() == [7, 8, 1, 2, 3]
    assert len(first_per_source(np.zeros(0, int), np.zeros(0, int), 3)[0]) == 0


def _two_cubes(colored: bool):
    """A red cube (the object) and a grey cube of the same shape on a floor; the rescan moved
    the red one."""
    cube = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    cube = cube[(cube == 0).any(1) | (np.isclose(cube, 0.3)).any(1)]
    floor = grid_cloud((-1, -1, -0.05), (2.5, 1.5, -0.03), 0.03)
    grey_cube = cube + [1.5, 0.5, 0]
    T = make_transform(rotation_z(0.5), [0.4, -0.3, 0.0])

    def scene(red_cube):
        pts = np.concatenate([red_cube, grey_cube, floor])
        cols = np.concatenate([np.tile([0.8, 0.1, 0.1], (len(cube), 1)),
                               np.tile([0.5, 0.5, 0.5], (len(grey_cube) + len(floor), 1))])
        return SceneGeometry(pts, colors=cols if colored else None)

    return cube, scene(cube), scene(apply_transform(T, cube)), T


@pytest.mark.parametrize("colored", [True, False])
def test_colour_gated_matching_keeps_partners_of_the_objects_colour(colored):
    """The two cubes have the same FPFH: without colour gating (or without colours) the red
    cube's keypoints also match the grey one; with it, every match lands on the red cube, and
    each keypoint keeps at most k of them."""
    from rio3d.pose.matching import MatchColorConfig

    cube, ref, res, T = _two_cubes(colored)
    plain = Relocalizer(make_descriptor("fpfh"),
                        RelocalizerConfig(match_hubs=0.0, match_color=MatchColorConfig(angle=None)))
    cfg = RelocalizerConfig(match_hubs=0.0, match_color=MatchColorConfig(angle=10))
    gated = Relocalizer(make_descriptor("fpfh"), cfg)
    on_red = cKDTree(apply_transform(T, cube))
    _, [(_, tgt_plain)] = plain.correspondences(ref, cube, plain.index_target(res))
    _, [(src, tgt)] = gated.correspondences(ref, cube, gated.index_target(res))
    red_share = np.mean(on_red.query(tgt)[0] < 0.03)
    assert np.mean(on_red.query(tgt_plain)[0] < 0.03) < 0.9
    if colored:
        assert red_share == 1.0
        _, counts = np.unique(src, axis=0, return_counts=True)
        assert counts.max() <= cfg.k
        pose = gated.localize(ref, cube, gated.index_target(res), instance=1)
        c = cube.mean(0, keepdims=True)
        assert np.linalg.norm(apply_transform(pose.transform, c) -
                              apply_transform(T, c)) < 0.05
    else:
        assert len(tgt) == len(tgt_plain)


def test_match_colour_settings_are_validated():
    from rio3d.errors import UsageError
    from rio3d.pose.matching import MatchColorConfig

    for bad in ({"angle": 0}, {"ratio": 0.9}, {"neighbours": 0}, {"radius": -1}):
        with pytest.raises(UsageError, match="MatchColorConfig"):
            RelocalizerConfig(match_color=MatchColorConfig(**bad))


def test_keypoint_colours_of_the_described_rows_only():
    """With some rows described, those get the colours of the whole computation, the rest
    none (they are never matched)."""
    _, _, res, _ = _two_cubes(True)
    reloc = Relocalizer(make_descriptor("fpfh"), RelocalizerConfig())
    kp = reloc.target_keypoints(res)
    rows = np.arange(0, len(kp), 3)
    whole = reloc.index_target(res, kp).keypoint_colors(0.03)
    part = reloc.index_target(res, kp, rows).keypoint_colors(0.03)
    np.testing.assert_array_equal(part[rows], whole[rows])
    assert np.isnan(np.delete(part, rows, axis=0)).all()


def test_described_rows_of_a_learned_rescan_restrict_its_volumes_only(monkeypatch):
    """With some rows described, a learned descriptor builds the rescan's volumes only
    around them and gives the features of the whole rescan's volumes; FPFH leaves them.
    (The fronts go by tiles both ways here, so that the features are equal to the bit: a
    box of the few rows' fronts, the default for them, equals the tiles up to rounding,
    tests/descriptors/test_dense.py.)"""
    import torch

    import rio3d.descriptors.dense as dense
    from rio3d.descriptors.learned import LearnedDescriptor

    monkeypatch.setattr(dense, "BOX_VOXELS", 0)
    from rio3d.models.networks import NetConfig, build_network

    ncfg = NetConfig.for_method("rio")
    torch.manual_seed(0)
    learned = LearnedDescriptor(build_network(ncfg).eval(), ncfg, "rio", ncfg.feature_dim,
                                evaluation="dense")
    floor = grid_cloud((-1.5, -0.3, 0.0), (1.5, 0.3, 0.0), 0.03)
    kp = floor[::11]
    rows = np.flatnonzero(kp[:, 0] > 0.9)
    whole, part = SceneGeometry(floor), SceneGeometry(floor)
    reloc = Relocalizer(learned, RelocalizerConfig())
    full = reloc.index_target(whole, kp)
    held = reloc.index_target(part, kp, rows)
    np.testing.assert_array_equal(held.features, full.features[held.described])
    assert (part.volume(0.01875).weight > 0).sum() < 0.6 * (whole.volume(0.01875).weight
                                                            > 0).sum()
    plain = SceneGeometry(floor)
    Relocalizer(make_descriptor("fpfh"), RelocalizerConfig()).index_target(plain, kp, rows)
    assert plain.content_digest() == SceneGeometry(floor).content_digest()  # whole


def random_rio60_and_a_box_on_a_floor():
    """A seeded, untrained rio-60 descriptor, and a box's faces (grid points) on a floor: the
    box's points and the whole reference."""
    import torch

    from rio3d.descriptors.learned import LearnedDescriptor
    from rio3d.models.networks import NetConfig, build_network

    ncfg = NetConfig.for_method("rio-60")
    torch.manual_seed(0)
    learned = LearnedDescriptor(build_network(ncfg), ncfg, "rio-60", ncfg.feature_dim,
                                batch_size=16)
    obj = grid_cloud((0, 0, 0), (0.3, 0.2, 0.3), 0.04)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, [0.3, 0.2, 0.3])).any(1)]
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-0.3, -0.3, -0.05),
                                                        (0.6, 0.6, -0.03), 0.04)]))
    return learned, obj, ref


def test_learned_turns_match_each_turn_on_its_own(tmp_path):
    """With learned_turns=4 a learned descriptor's object keypoints are matched four times,
    once per quarter turn, each set on its own; FPFH, invariant to turns, is matched once;
    other counts are refused."""
    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    res = SceneGeometry(apply_transform(make_transform(rotation_z(1.6), [0.2, 0.0, 0.0]),
                                        ref.vertices))
    cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=4)
    cfg.match_color.angle = None
    turned = Relocalizer(learned, cfg)
    idx = turned.index_target(res)
    _, sets = turned.correspondences(ref, obj, idx)
    assert len(sets) == 4
    # each turn's features are the turned patches' (not the unturned ones again)
    assert not np.array_equal(sets[0][1], sets[2][1])
    plain = Relocalizer(learned, RelocalizerConfig(match_hubs=0.0, learned_turns=1,
                                                   match_color=cfg.match_color))
    _, [(_, tgt0)] = plain.correspondences(ref, obj, idx)
    np.testing.assert_array_equal(sets[0][1], tgt0)  # the first is the unturned one
    # the pose stage runs on every set, and the diagnostics see every turn's matches
    pose = turned.estimate_pose(ref, obj, sets, res)
    assert pose.matches == sum(len(a) for a, _ in sets)
    np.testing.assert_array_equal(pose.correspondences[1],
                                  np.concatenate([b for _, b in sets]))
    half = Relocalizer(learned, RelocalizerConfig(match_hubs=0.0, learned_turns=2,
                                                  match_color=cfg.match_color))
    _, two = half.correspondences(ref, obj, idx)
    np.testing.assert_array_equal(two[1][1], sets[2][1])  # the half turn
    _, once = Relocalizer(make_descriptor("fpfh"), cfg).correspondences(
        ref, obj, Relocalizer(make_descriptor("fpfh"), cfg).index_target(res))
    assert len(once) == 1 and len(once[0]) == 2
    with pytest.raises(UsageError, match="learned_turns"):
        RelocalizerConfig(learned_turns=3)
    # with a feature store, a second run reads every turn back: the same matches, nothing
    # described (a new geometry each time, as a new process has: none in memory)
    from rio3d.descriptors.store import FeatureStore

    kept = []
    for _ in range(2):
        r = Relocalizer(learned, cfg, store=FeatureStore(tmp_path / "features"))
        kp, again = r.correspondences(SceneGeometry(ref.vertices), obj, idx)
        kept.append((again, r.timer.counts["descriptors"], r.timer.counts["feature_cache"]))
    for a, b in zip(kept[1][0], sets, strict=True):
        np.testing.assert_array_equal(a[1], b[1])
    assert (kept[0][1], kept[0][2]) == (4 * len(kp), 0)  # the object's own and 3 turns
    assert (kept[1][1], kept[1][2]) == (0, 4 * len(kp))


def test_hub_penalised_sets_follow_the_plain_ones():
    """With match_hubs, every view's features are matched twice: the plain sets first, as
    without it, then each view again with the hub penalty, as sets of their own; the pose
    stage runs on all of them; a negative weight is refused."""
    from rio3d.pose.matching import gated_matches

    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    res = SceneGeometry(apply_transform(make_transform(rotation_z(1.6), [0.2, 0.0, 0.0]),
                                        ref.vertices))
    plain_cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=2)
    plain_cfg.match_color.angle = None
    hub_cfg = RelocalizerConfig(learned_turns=2, match_hubs=1.0, match_color=plain_cfg.match_color)
    plain, hubbed = Relocalizer(learned, plain_cfg), Relocalizer(learned, hub_cfg)
    idx = plain.index_target(res)
    kp, sets = plain.correspondences(ref, obj, idx)
    _, both = hubbed.correspondences(ref, obj, idx)
    assert len(sets) == 2 and len(both) == 4
    for a, b in zip(sets, both[:2], strict=True):
        np.testing.assert_array_equal(a[1], b[1])
    # the third set is the unturned view matched with the penalty
    feats = plain._views(learned, ref, kp, None)[0]
    si, ti, _ = gated_matches(feats, idx.features, hub_cfg.k, hub_cfg.k, idx.keypoints, None,
                              None, hub=1.0)
    np.testing.assert_array_equal(both[2][0], kp[si])
    np.testing.assert_array_equal(both[2][1], idx.keypoints[ti])
    pose = hubbed.estimate_pose(ref, obj, both, res)
    assert pose.matches == sum(len(a) for a, _ in both)
    fpfh = Relocalizer(make_descriptor("fpfh"), hub_cfg)
    assert len(fpfh.correspondences(ref, obj, fpfh.index_target(res))[1]) == 2
    with pytest.raises(UsageError, match="match_hubs"):
        RelocalizerConfig(match_hubs=-1.0)


def test_aligned_turns_describe_the_object_on_the_turned_reference():
    """With the target's ``aligned`` reference (the room's turn less its quarter turns), every
    turn of a learned descriptor is described there, at the object keypoints turned alike,
    and matched from the reference's own keypoints: for a rescan that is the reference turned
    by that remainder, the first turn's features are the rescan's own, so each keypoint's
    nearest match is its turned self; without it they are not. The verifier's evidence
    keeps the unturned features, and FPFH is described once as before."""
    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    angle = 0.35
    R = rotation_z(angle)
    res = ref.turned(angle)
    cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=4, k=1)
    cfg.match_color.angle = None
    cfg.verify.feature_weight = 0.5  # (the evidence is kept)
    reloc = Relocalizer(learned, cfg)
    kp = reloc.object_keypoints(ref, obj)
    idx = reloc.index_target(res, kp @ R.T)
    _, plain = reloc.correspondences(ref, obj, idx)
    idx.aligned = (ref.turned(angle), R)
    kp2, sets, evidence, _ = reloc.matches_and_evidence(ref, obj, idx)
    np.testing.assert_array_equal(kp, kp2)
    assert len(sets) == len(plain) == 4
    # every match its turned self (but where two places have the same surroundings; dense:
    # keypoints that share a lattice point share features)
    from rio3d.volumes.patches import lattice_points

    def turned_selves(a, b):
        return np.mean(np.all(np.isclose(lattice_points(b), lattice_points(a @ R.T)), axis=1))

    assert turned_selves(*sets[0]) > 0.98
    assert turned_selves(*plain[0]) < 0.5
    np.testing.assert_array_equal(evidence.features[0], learned.compute(ref, kp))
    fpfh = Relocalizer(make_descriptor("fpfh"), cfg)
    fidx = fpfh.index_target(res)
    fidx.aligned = idx.aligned
    assert len(fpfh.correspondences(ref, obj, fidx)[1]) == 1


@pytest.mark.parametrize("turns", [1, 4])
def test_learned_context_describes_the_object_alone_or_both(turns):
    """``learned_context``: ``object`` describes every view on the object's own surface
    (:meth:`SceneGeometry.part`), ``both`` the scene's views and then the object's, each set
    matched on its own; FPFH is described once whatever it says; other modes are refused."""
    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    res = SceneGeometry(apply_transform(make_transform(rotation_z(0.4), [0.5, 0.1, 0.0]),
                                        ref.vertices))
    found = {}
    for context in ("scene", "object", "both"):
        cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=turns, learned_context=context)
        cfg.match_color.angle = None
        reloc = Relocalizer(learned, cfg)
        found[context] = reloc.correspondences(ref, obj, reloc.index_target(res))[1]
    assert [len(found[c]) for c in ("scene", "object", "both")] == [turns, turns, 2 * turns]
    for a, b in zip(found["both"], found["scene"] + found["object"], strict=True):
        np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(found["scene"][0][1], found["object"][0][1])
    part = ref.part(obj)
    assert len(part.vertices) == len(obj)
    cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=turns, learned_context="both")
    fpfh = Relocalizer(make_descriptor("fpfh"), cfg)
    assert len(fpfh.correspondences(ref, obj, fpfh.index_target(res))[1]) == 1
    with pytest.raises(UsageError, match="learned_context"):
        RelocalizerConfig(learned_context="room")


@pytest.mark.parametrize("context", ["scene", "both"])
def test_pooled_turns_match_the_views_mean_as_one_set(context):
    """``learned_pool="mean"``: the turned views of each context become one set, the matches
    of their mean features (:func:`~rio3d.pose.matching.mean_view`); the verifier's
    evidence keeps the unturned features; one view, or FPFH, is matched as before; other
    modes are refused."""
    from rio3d.pose.matching import gated_matches, mean_view

    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    res = SceneGeometry(apply_transform(make_transform(rotation_z(0.4), [0.5, 0.1, 0.0]),
                                        ref.vertices))
    found = {}
    for pool in ("sets", "mean"):
        cfg = RelocalizerConfig(match_hubs=0.0, learned_turns=4, learned_pool=pool,
                                learned_context=context,
                                k=2)
        cfg.match_color.angle = None
        cfg.verify.feature_weight = 0.5  # (the evidence is kept)
        reloc = Relocalizer(learned, cfg)
        idx = reloc.index_target(res)
        found[pool] = reloc.matches_and_evidence(ref, obj, idx)
    kp, sets, evidence, _ = found["sets"]
    kp2, pooled, evidence2, _ = found["mean"]
    np.testing.assert_array_equal(kp, kp2)
    groups = 2 if context == "both" else 1
    assert (len(sets), len(pooled)) == (4 * groups, groups)
    # the scene's views as matched by hand: their mean, matched to the rescan's features
    views = [learned.compute(ref, kp)] + learned.compute_turned(ref, kp, [1, 2, 3])
    rows = reloc._target_rows(idx, 0)
    si, ti, _ = gated_matches(mean_view(views), reloc._target_features(idx, rows)[0], 2, 2,
                              idx.keypoints, rows, None)
    np.testing.assert_array_equal(pooled[0][0], kp[si])
    np.testing.assert_array_equal(pooled[0][1], idx.keypoints[ti])
    assert not np.array_equal(pooled[0][1], sets[0][1])
    for a, b in zip(evidence.features, evidence2.features, strict=True):
        np.testing.assert_array_equal(a, b)
    one = RelocalizerConfig(match_hubs=0.0, learned_turns=1, learned_pool="mean",
                            learned_context=context)
    one.match_color.angle = None
    reloc = Relocalizer(learned, one)
    assert len(reloc.correspondences(ref, obj, reloc.index_target(res))[1]) == groups
    fpfh = Relocalizer(make_descriptor("fpfh"),
                       RelocalizerConfig(match_hubs=0.0, learned_pool="mean"))
    assert len(fpfh.correspondences(ref, obj, fpfh.index_target(res))[1]) == 1
    with pytest.raises(UsageError, match="learned_pool"):
        RelocalizerConfig(learned_pool="max")


@pytest.mark.parametrize("context", ["scene", "object"])
def test_the_evidence_holds_every_view_for_the_nearest_views_agreement(context):
    """``verify.feature_views="nearest"``: the verifier's evidence holds each learned
    descriptor's views (the unturned first, then the turned ones, as matched, and pooled or
    not), each at offset 0; ``unturned`` holds none, and FPFH's one view is read alike."""
    learned, obj, ref = random_rio60_and_a_box_on_a_floor()
    res = SceneGeometry(apply_transform(make_transform(rotation_z(0.4), [0.5, 0.1, 0.0]),
                                        ref.vertices))
    got = {}
    for views in ("unturned", "nearest"):
        cfg = RelocalizerConfig(learned_turns=4, learned_pool="mean", learned_context=context,
                                k=2)
        cfg.match_color.angle = None
        cfg.verify.feature_weight, cfg.verify.feature_views = 0.5, views
        reloc = Relocalizer(learned, cfg)
        got[views] = reloc.matches_and_evidence(ref, obj, reloc.index_target(res))
    kp, _, plain, _ = got["unturned"]
    _, _, near, _ = got["nearest"]
    assert plain.views == () and plain.offsets == ()
    assert len(near.views) == 1 and len(near.views[0]) == 4 and near.offsets == (0.0,)
    scene = ref.part(obj) if context == "object" else ref
    want = [learned.compute(scene, kp)] + learned.compute_turned(scene, kp, [1, 2, 3])
    for a, b in zip(near.views[0], want, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    np.testing.assert_array_equal(near.features[0], plain.features[0])
    cfg = RelocalizerConfig()
    cfg.verify.feature_weight, cfg.verify.feature_views = 0.5, "nearest"
    fpfh = Relocalizer(make_descriptor("fpfh"), cfg)
    _, _, ev, _ = fpfh.matches_and_evidence(ref, obj, fpfh.index_target(res))
    assert len(ev.views) == 1 and len(ev.views[0]) == 1


def test_a_near_tie_with_the_half_turn_goes_to_the_smaller_turn():
    """A box, symmetric under a half turn about the vertical, moved and turned by 20 degrees
    in a rescan whose frame is turned by 90: every match agrees with the half-turned pose,
    which the geometry cannot tell from the right one. With the pair's alignment (the
    change masks') and a tie margin, the pose that turns the box least against the room
    wins; without a margin the matches' half turn stays."""
    from rio3d.geometry.rotations import rotation_angle_deg
    from rio3d.geometry.transforms import turn_about
    from rio3d.pose.changes import SceneChanges

    box = grid_cloud((0, 0, 0), (0.4, 0.3, 0.2), 0.02)
    box = box[np.isclose(box, 0).any(1) | np.isclose(box, [0.4, 0.3, 0.2]).any(1)]
    floor = grid_cloud((-1, -1, -0.02), (1.5, 1.5, -0.02), 0.03)
    still = make_transform(rotation_z(np.pi / 2), [2.0, 0.5, 0.0])
    T = still @ make_transform(rotation_z(np.radians(20)), [0.3, 0.1, 0.0])
    ref = SceneGeometry(np.concatenate([box, floor]))
    res = SceneGeometry(apply_transform(still, floor))
    res = SceneGeometry(np.concatenate([apply_transform(T, box), res.vertices]))
    flipped = turn_about(apply_transform(T, box.mean(0, keepdims=True))[0], np.pi) @ T
    src = box[::5]
    n = len(res.cloud()[0])
    changes = SceneChanges(still, 1.0, np.zeros(0, int), np.full(n, -1))
    errs = []
    for margin in (0.0, 0.1):
        cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                    tie_margin=margin))
        pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
            ref, box, [(src, apply_transform(flipped, src))], res, instance=1,
            changes=changes)
        errs.append(float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T)))
    assert errs[0] > 170 and errs[1] < 3


@pytest.mark.parametrize("weight", [0.0, 1.0])
def test_feature_agreement_tells_a_box_from_its_half_turn(weight):
    """A box symmetric under a half turn, every match agreeing with the half-turned pose,
    which the geometry scores as the right one. The keypoints' features tell the two ends
    apart (each its own, as a descriptor that sees the box's surroundings would): with the
    feature agreement the right pose wins, without it the matches' half turn stays."""
    from rio3d.geometry.rotations import rotation_angle_deg

    box, ref, res, T, matches, evidence = _box_and_its_half_turn()
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                feature_weight=weight))
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
        ref, box, matches, res, instance=1, evidence=evidence)
    err = float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T))
    assert (err < 3) if weight else (err > 170)


def test_localize_hands_the_features_to_the_verifier_only_when_weighted():
    """The object's unturned features and the rescan rows it may be matched to reach the
    verifier with a feature weight, and nothing is gathered without one."""
    obj = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, 0.3)).any(1)]
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-1, -1, -0.05), (1.5, 1.5, -0.03),
                                                        0.03)]))
    T1 = make_transform(rotation_z(0.4), [0.2, 0.1, 0.0])
    res = SceneGeometry(apply_transform(T1, ref.vertices))
    for weight in (0.0, 1.0):
        cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                    feature_weight=weight))
        reloc = Relocalizer(make_descriptor("fpfh"), cfg)
        idx = reloc.index_target(res)
        kp, _, evidence, _ = reloc.matches_and_evidence(ref, obj, idx, 1)
        if not weight:
            assert evidence is None
            continue
        np.testing.assert_array_equal(evidence.keypoints, kp)
        np.testing.assert_array_equal(evidence.target_keypoints, idx.keypoints)
        np.testing.assert_array_equal(evidence.target_features[0], idx.features)
        assert evidence.features[0].shape == (len(kp), idx.features.shape[1])
        pose = reloc.localize(ref, obj, idx, instance=1)
        c = obj.mean(0, keepdims=True)
        assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) \
            < 0.05


def test_an_objects_features_are_described_once_per_scan():
    """The same object of the same reference, localized again (in its next rescan), is not
    described again: its features come from the reference's memory, the same bytes, counted
    as reused; once the reference's volumes cover another region, they are described anew."""
    obj = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, 0.3)).any(1)]
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-1, -1, -0.05), (1.5, 1.5, -0.03),
                                                        0.03)]))
    res = SceneGeometry(apply_transform(make_transform(rotation_z(0.4), [0.2, 0.1, 0.0]),
                                        ref.vertices))
    reloc = Relocalizer(make_descriptor("fpfh"))
    idx = reloc.index_target(res)
    described = reloc.timer.counts["descriptors"]
    kp, first = reloc.correspondences(ref, obj, idx)
    assert reloc.timer.counts["descriptors"] == described + len(kp)
    _, again = reloc.correspondences(ref, obj, idx)
    assert reloc.timer.counts["descriptors"] == described + len(kp)
    assert reloc.timer.counts["feature_cache"] == len(kp)
    for (a, b), (c, d) in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
    ref.restrict_volumes(obj)  # another region: other volumes, described anew
    reloc.correspondences(ref, obj, idx)
    assert reloc.timer.counts["descriptors"] == described + 2 * len(kp)


@pytest.mark.parametrize("keep", [False, True])
def test_keep_coarse_lets_a_hypothesis_beat_its_refinement(monkeypatch, keep):
    """Where ICP slides every refined pose off the object (simulated: refinement moves each
    pose 0.3 m), the hypotheses before refinement score higher; with
    ``VerifyConfig.keep_coarse`` the right one as RANSAC fitted it wins, without it a slid
    pose does."""
    import rio3d.pose.relocalize as R

    obj, ref, res, T = _chair_in_a_room()

    def slide(points, target, normals, inits, distance, iterations=30, tree=None, **kw):
        return [(make_transform(translation=[0.3, 0, 0]) @ T0, 0.5) for T0 in inits]

    monkeypatch.setattr(R, "icp_refine_many", slide)
    src = obj[::7]
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                keep_coarse=keep))
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
        ref, obj, [(src, apply_transform(T, src))], res, instance=1)
    c = obj.mean(axis=0, keepdims=True)
    off = float(np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T, c)))
    assert (off < 0.02) if keep else (off > 0.25)
    # the poses scored: 3 hypotheses (or fewer) at 4 turns, refined, and with keep_coarse
    # the hypotheses themselves
    assert pose.scored is not None and len(pose.scored) % (5 if keep else 4) == 0


@pytest.mark.parametrize("settings", [{"icp_pivot": "origin"}, {"icp_pivot": "centroid"},
                                      {"icp_pivot": "centroid", "icp_hold": 3e-3}])
def test_icp_settings_reach_the_refinement(monkeypatch, settings):
    """``RelocalizerConfig.icp_pivot`` and ``icp_hold`` are the pivot and the hold of every
    refinement of the pose stage; an unknown pivot, a hold below 0 and a hold with the
    origin pivot are refused."""
    import rio3d.pose.relocalize as R

    obj, ref, res, T = _chair_in_a_room()
    seen = []
    real = R.icp_refine_many

    def spy(*args, **kw):
        seen.append((kw.get("pivot"), kw.get("hold")))
        return real(*args, **kw)

    monkeypatch.setattr(R, "icp_refine_many", spy)
    src = obj[::7]
    cfg = RelocalizerConfig(**settings)
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
        ref, obj, [(src, apply_transform(T, src))], res, instance=1)
    assert seen and set(seen) == {(settings["icp_pivot"], settings.get("icp_hold", 0.0))}
    c = obj.mean(axis=0, keepdims=True)
    assert float(np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T, c))) \
        < 0.02
    for bad, name in (({"icp_pivot": "middle"}, "icp_pivot"), ({"icp_hold": -1.0}, "icp_hold"),
                      ({"icp_hold": 1e-3, "icp_pivot": "origin"}, "icp_hold")):
        with pytest.raises(UsageError, match=name):
            RelocalizerConfig(**bad)


def test_stay_finds_a_nudged_object_that_the_matches_miss():
    """The chair nudged 4 cm from the wall and turned 2 degrees about its corner (the
    motions its planes pin down), and every match pointing 1.2 m away along the wall (a
    look-alike): RANSAC's pose is wrong; with ``VerifyConfig.stay`` the pose where the chair
    was, refined by ICP, joins the hypotheses and wins."""
    from rio3d.pose.changes import SceneChanges

    obj, ref, _, _ = _chair_in_a_room()
    room = ref.vertices[len(obj):]
    T = make_transform(rotation_z(np.radians(2)), [0.04, 0.0, 0.0])
    res = SceneGeometry(np.concatenate([apply_transform(T, obj), room]))
    wrong = make_transform(translation=[0.0, 1.2, 0.0])
    src = obj[::7]
    changes = SceneChanges(np.eye(4), 1.0, np.zeros(0, int), np.full(len(res.cloud()[0]), -1))
    errs = []
    for stay in (0.0, 0.1):
        cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                    stay=stay))
        pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
            ref, obj, [(src, apply_transform(wrong, src))], res, instance=1, changes=changes)
        c = obj.mean(axis=0, keepdims=True)
        errs.append(float(np.linalg.norm(apply_transform(pose.transform, c)
                                         - apply_transform(T, c))))
    assert errs[0] > 0.5 and errs[1] < 0.01


def _box_and_its_half_turn():
    """A box symmetric under a half turn, every match agreeing with the half-turned pose;
    its keypoints' features tell the two ends apart (as in the feature agreement's test)."""
    from rio3d.geometry.transforms import turn_about
    from rio3d.pose.verify import FeatureEvidence

    box = grid_cloud((0, 0, 0), (0.4, 0.3, 0.2), 0.02)
    box = box[np.isclose(box, 0).any(1) | np.isclose(box, [0.4, 0.3, 0.2]).any(1)]
    floor = grid_cloud((-1, -1, -0.02), (1.5, 1.5, -0.02), 0.03)
    T = make_transform(rotation_z(np.radians(20)), [0.3, 0.1, 0.0])
    ref = SceneGeometry(np.concatenate([box, floor]))
    res = SceneGeometry(np.concatenate([apply_transform(T, box), floor]))
    flipped = turn_about(apply_transform(T, box.mean(0, keepdims=True))[0], np.pi) @ T
    src = box[::5]
    kp = box[::3]
    feats = np.random.default_rng(0).normal(size=(len(kp), 8))
    evidence = FeatureEvidence(kp, (feats,), apply_transform(T, kp), (feats,))
    return box, ref, res, T, [(src, apply_transform(flipped, src))], evidence


def test_recording_the_rankers_inputs_leaves_the_pose_as_it_was():
    from rio3d.pose.ranker import FEATURES

    box, ref, res, _, matches, evidence = _box_and_its_half_turn()
    poses = []
    for record in (False, True):
        cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                    record=record))
        poses.append(Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
            ref, box, matches, res, instance=1, evidence=evidence))
    plain, kept = poses
    np.testing.assert_array_equal(plain.transform, kept.transform)
    assert plain.scored_features is None
    assert kept.scored_features.shape == (len(kept.scored), len(FEATURES))
    np.testing.assert_array_equal(kept.scored[kept.chosen], kept.transform)
    assert plain.chosen == kept.chosen


def test_a_ranker_that_reads_the_features_agreement_picks_the_right_end(tmp_path):
    """The geometry's choice is the half turn; a ranker that weighs only the features'
    agreement (a file like rio3d train-verifier's) chooses the right pose."""
    import json

    from rio3d.geometry.rotations import rotation_angle_deg
    from rio3d.pose.ranker import FEATURES, INPUTS, Ranker

    box, ref, res, T, matches, evidence = _box_and_its_half_turn()
    w = np.zeros(len(INPUTS))
    w[FEATURES.index("features")] = 1.0
    path = tmp_path / "ranker.json"
    path.write_text(json.dumps(Ranker(w, np.zeros(len(w)), np.ones(len(w))).to_json()))
    errs = []
    for ranker in ("off", str(path)):
        cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                    ranker=ranker))
        pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(
            ref, box, matches, res, instance=1, evidence=evidence)
        errs.append(float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T)))
    assert errs[0] > 170 and errs[1] < 3


@pytest.mark.parametrize("each_set", [False, True])
def test_each_sets_best_is_refined(monkeypatch, each_set):
    """Two sets of matches (as two turns of a learned descriptor give): one agrees with the
    chair's pose turned half about its vertical (its seat lies where the seat is), one with
    its pose shifted 4 cm out and 3.5 cm up (no point within the verifier's 3 cm, so it
    scores lower before ICP; ICP brings it home, and no turn can undo a half turn). With
    ``refine_top=1`` only the best-scored hypothesis is refined, and the pose stays turned;
    ``VerifyConfig.each_set`` also refines the other set's best, which wins. With one set
    (the same matches joined) it refines nothing more."""
    import rio3d.pose.relocalize as R
    from rio3d.geometry.rotations import rotation_angle_deg
    from rio3d.geometry.transforms import turn_about

    obj, ref, res, T = _chair_in_a_room()
    src = obj[::7]
    wrong = turn_about(apply_transform(T, obj.mean(0, keepdims=True))[0], np.pi) @ T
    near = make_transform(translation=[0.04, 0.0, 0.035]) @ T
    sets = [(src, apply_transform(wrong, src)), (src, apply_transform(near, src))]
    inits = []
    real = R.icp_refine_many

    def spy(points, target, normals, starts, *a, **kw):
        inits.append(len(starts))
        return real(points, target, normals, starts, *a, **kw)

    monkeypatch.setattr(R, "icp_refine_many", spy)
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=1, turns=1,
                                                each_set=each_set))
    reloc = Relocalizer(make_descriptor("fpfh"), cfg)
    pose = reloc.estimate_pose(ref, obj, sets, res, instance=1)
    assert inits == [2 if each_set else 1]
    err = float(rotation_angle_deg(pose.transform[:3, :3] @ T[:3, :3].T))
    c = obj.mean(axis=0, keepdims=True)
    off = float(np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T, c)))
    assert (err < 2 and off < 0.02) if each_set else err > 170
    inits.clear()
    joined = (np.concatenate([a for a, _ in sets]), np.concatenate([b for _, b in sets]))
    reloc.estimate_pose(ref, obj, [joined], res, instance=1)
    assert inits == [1]
