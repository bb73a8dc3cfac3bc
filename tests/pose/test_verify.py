"""Hypothesis scores (rio3d.pose.verify) on constructed cases: the surface share, and the
free-space score's three regions (on the surface, in front of it, behind or beside it)."""

import numpy as np
import pytest

from rio3d.errors import UsageError
from rio3d.geometry.rotations import axis_angle_matrix, rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.verify import VerifyConfig, hypothesis_scores


def grid(lo, hi, step=0.02):
    axes = [np.arange(a, b + 1e-9, step) for a, b in zip(lo, hi, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


@pytest.fixture()
def floor():
    """A 4 m floor at z = 0 seen from above, and a 0.3 m patch of it as the object."""
    pts = grid((-2, -2, 0), (2, 2, 0), 0.02)
    nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    obj = grid((0, 0, 0), (0.3, 0.3, 0), 0.02)
    return pts, nrm, obj, np.tile([0.0, 0.0, 1.0], (len(obj), 1))


def poses():
    on = np.eye(4)
    above = make_transform(translation=[0, 0, 0.2])
    below = make_transform(translation=[0, 0, -0.2])
    beside = make_transform(translation=[3.0, 0, 0])
    # on the floor, upside down
    flipped = make_transform(axis_angle_matrix(np.array([1.0, 0, 0]), np.pi), [0, 0.3, 0])
    return np.stack([on, above, below, beside, flipped])


def test_surface_share_counts_points_near_the_rescan(floor):
    pts, _, obj, _ = floor
    s = hypothesis_scores(poses(), obj, None, pts, None, 0.03)
    np.testing.assert_allclose(s, [1, 0, 0, 0, 1])


def test_free_space_penalises_only_seen_empty_space(floor):
    """On the surface: 1; hovering in front of the floor: -free_weight; under it (behind the
    surface) or beside the room: unknown, 0; on it but upside down: normals disagree, 0."""
    pts, nrm, obj, on = floor
    cfg = VerifyConfig("free-space", free_weight=0.5)
    s = hypothesis_scores(poses(), obj, on, pts, nrm, 0.03, cfg)
    np.testing.assert_allclose(s, [1, -0.5, 0, 0, 0])


def test_free_range_bounds_the_space_known_to_be_empty(floor):
    pts, nrm, obj, on = floor
    s = hypothesis_scores(poses()[1:2], obj, on, pts, nrm, 0.03,
                          VerifyConfig("free-space", free_range=0.1))
    np.testing.assert_allclose(s, [0])


def test_free_space_picks_the_right_hypothesis_where_the_share_ties():
    """A chair-like L (seat and back) in front of a wall: turned by 180 degrees about the
    vertical, its seat still lies on the rescan's seat (half the points, on the surface
    either way) but its back stands in the free space in front of the true back; the
    free-space score widens the right pose's lead."""
    seat = grid((0, 0, 0.45), (0.4, 0.4, 0.45))
    back = grid((0, 0, 0.45), (0, 0.4, 0.85))
    obj = np.concatenate([seat, back])
    obj_n = np.concatenate([np.tile([0, 0, 1.0], (len(seat), 1)),
                            np.tile([1.0, 0, 0], (len(back), 1))])
    wall = grid((-0.6, -1, 0), (-0.6, 1.4, 1.5))
    rescan = np.concatenate([obj, wall])
    rescan_n = np.concatenate([obj_n, np.tile([1.0, 0, 0], (len(wall), 1))])
    c = np.array([0.2, 0.2, 0])
    R = rotation_z(np.pi)
    turned = make_transform(R, c - R @ c)  # the back now at x = 0.4, facing -x
    Ts = np.stack([turned, np.eye(4)])
    surf = hypothesis_scores(Ts, obj, None, rescan, None, 0.03)
    assert surf[0] < surf[1] and surf[0] > 0.5  # the seat: most points of both
    s = hypothesis_scores(Ts, obj, obj_n, rescan, rescan_n, 0.03, VerifyConfig("free-space"))
    assert np.argmax(s) == 1 and s[1] - s[0] > surf[1] - surf[0]
    moved = apply_transform(turned, back)
    assert np.all(moved[:, 0] > 0.35)


@pytest.mark.parametrize("kwargs", [{"score": "volume"}, {"normal_cos": 2.0},
                                    {"free_weight": -1.0}, {"refine_top": -1},
                                    {"turns": 0}, {"tie_margin": -0.1}, {"kernel": "gauss"},
                                    {"support_weight": -0.5}, {"stay": -0.1},
                                    {"feature_weight": -1.0}, {"feature_share": 0.0},
                                    {"feature_share": 1.5}, {"feature_radius": 0.0}])
def test_modes_are_validated(kwargs):
    with pytest.raises(UsageError, match="VerifyConfig"):
        VerifyConfig(**kwargs)


def test_free_space_needs_normals(floor):
    pts, _, obj, _ = floor
    with pytest.raises(UsageError, match="normals"):
        hypothesis_scores(poses(), obj, None, pts, None, 0.03, VerifyConfig("free-space"))


def test_colors_agree_under_shading_but_not_across_hues():
    from rio3d.pose.verify import colors_agree

    red = np.array([[0.8, 0.2, 0.1]])
    assert colors_agree(red, red * 0.7, 5, 2.0).all()  # darker: (nearly) the same hue
    assert not colors_agree(red, red * 0.3, 5, 2.0).any()  # beyond the brightness ratio
    assert not colors_agree(red, np.array([[0.2, 0.3, 0.8]]), 20, 2.0).any()
    black = np.array([[0.02, 0.01, 0.015]])  # noise on black: hues far apart, but dark
    assert colors_agree(black, np.array([[0.015, 0.02, 0.01]]), 10, 2.0).all()


def test_colour_tells_the_object_from_a_same_shaped_surface(floor):
    """The object is a red patch of a floor that is grey elsewhere: shape alone scores a
    pose on the grey part as high as the right one; with the colour check it scores 0, and
    where a scan has no colours the check is skipped."""
    pts, nrm, obj, on = floor
    cols = np.tile([0.5, 0.5, 0.5], (len(pts), 1))
    red = (pts[:, 0] <= 0.3 + 1e-9) & (pts[:, 0] >= -1e-9) & (pts[:, 1] >= -1e-9) & \
        (pts[:, 1] <= 0.3 + 1e-9)
    cols[red] = [0.8, 0.1, 0.1]
    obj_c = np.tile([0.75, 0.12, 0.1], (len(obj), 1))
    Ts = np.stack([np.eye(4), make_transform(translation=[-1.0, -1.0, 0])])
    plain = hypothesis_scores(Ts, obj, on, pts, nrm, 0.03, VerifyConfig("free-space"),
                              colors=obj_c, target_colors=cols)
    np.testing.assert_allclose(plain, [1, 1])
    cfg = VerifyConfig("free-space", color_angle=10)
    s = hypothesis_scores(Ts, obj, on, pts, nrm, 0.03, cfg, colors=obj_c, target_colors=cols)
    np.testing.assert_allclose(s, [1, 0])
    s = hypothesis_scores(Ts, obj, None, pts, None, 0.03, VerifyConfig("surface",
                          color_angle=10), colors=obj_c, target_colors=cols)
    np.testing.assert_allclose(s, [1, 0])
    np.testing.assert_allclose(hypothesis_scores(Ts, obj, on, pts, nrm, 0.03, cfg), [1, 1])


@pytest.mark.parametrize("bad", [{"color_angle": 0}, {"color_angle": 200},
                                 {"color_ratio": 0.5}])
def test_colour_settings_are_validated(bad):
    with pytest.raises(UsageError, match=r"VerifyConfig\.color"):
        VerifyConfig(**bad)


def test_a_near_tie_goes_to_the_pose_that_turns_the_object_least():
    """Against a pair turned 90 degrees about the vertical (the rescan's own frame): a pose
    that moved the object by 170 degrees scores best, one that moved it by 10 degrees scores
    0.05 lower. Within the margin the smaller turn wins; outside it, or with no margin, the
    best score; a near-identical pose (within 20 degrees of the best) is no tie; a tie with a
    pose that turns more changes nothing."""
    from rio3d.pose.verify import least_turned

    still = make_transform(rotation_z(np.pi / 2), [1.0, 0, 0])

    def moved(deg, t=(0, 0, 0)):
        return make_transform(rotation_z(np.radians(deg)), t) @ still

    Ts = np.stack([moved(170), moved(10, (0.2, 0, 0)), moved(165)])
    s = np.array([0.9, 0.85, 0.89])
    assert least_turned(s, Ts, still, 0.1) == 1
    assert least_turned(s, Ts, still, 0.03) == 0
    assert least_turned(s, Ts, still, 0.0) == 0
    near = np.stack([moved(170), moved(160)])  # the same pose, refined apart
    assert least_turned(np.array([0.9, 0.88]), near, still, 0.1) == 0
    more = np.stack([moved(10), moved(170)])
    assert least_turned(np.array([0.9, 0.88]), more, still, 0.1) == 0


def test_the_soft_kernel_counts_a_point_by_how_close_it_lies(floor):
    """On the floor a point counts 1 either way; 1.5 cm above it, 1 under the hard rule and
    1 - 0.5**2 under the soft one; 3 cm or more above it, 0."""
    pts, nrm, obj, on = floor
    Ts = np.stack([np.eye(4), make_transform(translation=[0, 0, 0.015]),
                   make_transform(translation=[0, 0, 0.031])])
    hard = hypothesis_scores(Ts, obj, None, pts, None, 0.03)
    soft = hypothesis_scores(Ts, obj, None, pts, None, 0.03, VerifyConfig(kernel="soft"))
    np.testing.assert_allclose(hard, [1, 1, 0])
    np.testing.assert_allclose(soft, [1, 0.75, 0], atol=1e-9)
    free = hypothesis_scores(Ts[:2], obj, on, pts, nrm, 0.03,
                             VerifyConfig("free-space", kernel="soft"))
    np.testing.assert_allclose(free, [1, 0.75], atol=1e-9)


def test_the_soft_kernel_tells_a_pocket_from_its_half_turn():
    """A box 0.3 m wide with a pocket 2.5 cm deep on its front: half turned about its own
    centre, the plain front of the body lies 2.5 cm from the rescan's pocket, which the hard
    rule within 3 cm counts as on the surface, the soft rule hardly."""
    body = np.concatenate([grid((0, 0, 0), (0.3, 0, 0.4), 0.01),        # front
                           grid((0, 0.2, 0), (0.3, 0.2, 0.4), 0.01)])   # back
    pocket = grid((0.05, -0.025, 0.05), (0.25, -0.025, 0.25), 0.01)
    obj = np.concatenate([body, pocket])
    centre = np.array([0.15, 0.1, 0.2])
    R = rotation_z(np.pi)
    turned = make_transform(R, centre - R @ centre)
    Ts = np.stack([np.eye(4), turned])
    hard = hypothesis_scores(Ts, obj, None, obj, None, 0.03)
    soft = hypothesis_scores(Ts, obj, None, obj, None, 0.03, VerifyConfig(kernel="soft"))
    assert hard[0] == 1 and hard[1] > 0.99  # the hard rule: a tie, bar a pocket edge
    # the pocket is 441 of the 2,983 points; each counts 1 - (2.5 / 3)**2 = 0.31 turned
    assert soft[0] == 1 and soft[0] - soft[1] > 0.09


def test_match_support_counts_each_object_keypoint_once():
    from rio3d.pose.verify import match_support

    src = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0.0]])
    shift = np.array([0.5, 0, 0])
    # keypoint 2 is matched twice, once right (row 3); keypoint 1's match is wrong
    tgt = np.array([src[0] + shift, [9, 9, 9], [5, 5, 5], src[3] + shift])
    Ts = np.stack([make_transform(translation=shift), np.eye(4)])
    np.testing.assert_allclose(match_support(Ts, src, tgt, 0.05), [2 / 3, 0])
    assert match_support(Ts, np.zeros((0, 3)), np.zeros((0, 3)), 0.05).tolist() == [0, 0]


def test_stay_hypotheses_are_the_still_pose_and_its_nudge():
    """A corner (floor and two walls) nudged 4 cm and turned 3 degrees in the rescan, whose
    frame the alignment maps the reference to: the first hypothesis is the alignment itself,
    the second finds the nudge by ICP; each carries the mask of the matches it agrees with."""
    from rio3d.pose.verify import stay_hypotheses

    corner = np.concatenate([grid((0, 0, 0), (0.4, 0.4, 0)), grid((0, 0, 0), (0, 0.4, 0.4)),
                             grid((0, 0, 0), (0.4, 0, 0.4))])
    align = make_transform(rotation_z(0.5), [1.0, -2.0, 0.0])
    nudge = make_transform(rotation_z(np.radians(3)), [0.04, -0.02, 0.0])
    truth = align @ nudge
    rescan = apply_transform(truth, corner)
    normals = np.zeros_like(corner)
    normals[:441, 2], normals[441:882, 0], normals[882:, 1] = 1, 1, 1
    src = corner[:3]
    tgt = np.concatenate([apply_transform(truth, src[:2]), apply_transform(align, src[2:])])
    (still, m0), (found, m1) = stay_hypotheses(corner, align, rescan, normals @ truth[:3, :3].T,
                                               0.1, src, tgt, 0.02)
    np.testing.assert_array_equal(still, align)
    np.testing.assert_allclose(found, truth, atol=2e-3)
    assert m0.tolist() == [False, False, True] and m1.tolist() == [True, True, False]


def test_feature_agreement_counts_the_keypoints_whose_features_agree_where_they_land():
    """Each object keypoint agrees where the pose puts it on a rescan keypoint of its own
    feature; off by more than the radius, or on keypoints of other features, it does not."""
    from rio3d.geometry.rotations import rotation_z
    from rio3d.geometry.transforms import make_transform
    from rio3d.pose.verify import feature_agreement, feature_quantiles

    rng = np.random.default_rng(3)
    kp = rng.uniform(0, 0.5, (60, 3))
    feats = rng.normal(size=(60, 16))
    T = make_transform(rotation_z(0.7), [1.0, 0.2, 0.0])
    tk = apply_transform(T, kp)
    away = make_transform(translation=[0.2, 0, 0]) @ T  # lands on no rescan keypoint
    swapped = feats.copy()
    swapped[:30] = rng.normal(size=(30, 16))  # half the rescan keypoints look different
    s = feature_agreement(np.stack([T, away]), kp, feats, tk, feats, share=0.1, radius=0.02)
    np.testing.assert_allclose(s, [1.0, 0.0])
    half = feature_agreement(T[None], kp, feats, tk, swapped, share=0.1, radius=0.02)[0]
    assert 0.5 <= half < 0.6  # the other 30 agree only by chance (a tenth at most)
    # the scale of the features does not matter: the rule is a quantile of each keypoint's
    np.testing.assert_allclose(
        feature_agreement(T[None], kp, 100 * feats, tk, 100 * swapped, 0.1, 0.02), [half])
    assert feature_agreement(T[None], kp, feats, tk[:0], feats[:0]).tolist() == [0.0]
    # the quantiles, computed once per object, give the same counts when handed in
    q = feature_quantiles(feats, swapped, 0.1)
    np.testing.assert_array_equal(
        feature_agreement(T[None], kp, feats, tk, swapped, 0.1, 0.02, quantiles=q), [half])


def test_nearest_view_names_the_view_of_each_poses_own_turn():
    """View ``i`` of ``n`` is the object turned by ``offset + 2 pi i / n``: a pose's turn
    about the vertical picks the nearest, half-way the later, and one view is always 0."""
    from rio3d.pose.verify import nearest_view

    Ts = np.stack([make_transform(rotation_z(np.radians(a)))
                   for a in (0, 30, 44, 46, 90, 134, 136, 180, -90, -46, -44, 359)])
    assert nearest_view(Ts, 4).tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 3, 3, 0, 0]
    assert nearest_view(Ts, 2).tolist() == [0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0]
    assert nearest_view(Ts, 1).tolist() == [0] * len(Ts)
    # views that start 40 degrees on: a pose at 0 degrees is nearest the first, at 180 the
    # third (220), at -90 the last (310)
    got = nearest_view(Ts, 4, np.radians(40))
    assert got[[0, 7, 8]].tolist() == [0, 2, 3]
    # a tilt of a few degrees does not change the view
    tilted = Ts[3] @ make_transform(axis_angle_matrix([1, 0, 0], np.radians(8)))
    assert nearest_view(tilted[None], 4).tolist() == [1]


def test_the_feature_agreement_of_each_pose_reads_the_view_of_its_turn():
    """An object whose features differ in each of four views, in a rescan where it sits
    turned by a quarter turn with view 1's features: with its views, the right pose agrees
    fully, and the same place at the other turns reads the other views (which agree with
    nothing); with the unturned features alone, the right pose agrees with nothing. Each
    pose's agreement is ``feature_agreement`` with its own view's features."""
    from rio3d.geometry.transforms import turn_about
    from rio3d.pose.verify import FeatureEvidence, feature_agreement

    rng = np.random.default_rng(5)
    kp = rng.uniform(-0.25, 0.25, (50, 3))
    views = tuple(rng.normal(size=(50, 16)) for _ in range(4))
    T = make_transform(rotation_z(np.pi / 2), [1.0, 0.5, 0.0])
    tk = apply_transform(T, kp)
    centre = apply_transform(T, np.zeros((1, 3)))[0]
    poses_ = np.stack([turn_about(centre, q * np.pi / 2) @ T for q in range(4)])
    near = FeatureEvidence(kp, (views[0],), tk, (views[1],), (views,), (0.0,))
    got = near.agreement(poses_, 0.1, 0.02)
    assert got[0] == 1.0 and got[1:].max() <= 0.3
    for h, T_h in enumerate(poses_):
        want = feature_agreement(T_h[None], kp, views[(1 + h) % 4], tk, views[1], 0.1, 0.02)
        assert got[h] == want[0]
    plain = FeatureEvidence(kp, (views[0],), tk, (views[1],))
    assert plain.agreement(poses_[:1], 0.1, 0.02)[0] <= 0.3
    with pytest.raises(ValueError, match="one offset per descriptor"):
        FeatureEvidence(kp, (views[0],), tk, (views[1],), (views,), ())
    # the mode is checked with a clear error
    with pytest.raises(UsageError, match="feature_views"):
        VerifyConfig(feature_views="all")


@pytest.mark.parametrize("score", ["surface", "free-space"])
def test_the_colour_term_from_the_same_queries_equals_its_own_pass(floor, score):
    """``also_color``'s share is the on-surface share with that colour rule in place of the
    verifier's own: half the floor is red, the object grey; the two first terms are those
    without it, and without colours the third is 0."""
    from dataclasses import replace

    from rio3d.pose.verify import hypothesis_terms

    pts, nrm, obj, on = floor
    colors = np.where((pts[:, :1] > 0.15), [0.9, 0.1, 0.1], [0.5, 0.5, 0.5])
    obj_c = np.full((len(obj), 3), 0.5)
    cfg = VerifyConfig(score, color_angle=20.0)
    a, b, c = hypothesis_terms(poses(), obj, on, pts, nrm, 0.03, cfg, colors=obj_c,
                               target_colors=colors, also_color=(10.0, 2.0))
    plain = hypothesis_terms(poses(), obj, on, pts, nrm, 0.03, cfg, colors=obj_c,
                             target_colors=colors)
    alone, _ = hypothesis_terms(poses(), obj, on, pts, nrm, 0.03,
                                replace(cfg, color_angle=10.0), colors=obj_c,
                                target_colors=colors)
    np.testing.assert_array_equal(a, plain[0])
    np.testing.assert_array_equal(b, plain[1])
    np.testing.assert_array_equal(c, alone)
    assert 0 < c[0] < 1  # part of the object lands on red floor
    *_, none = hypothesis_terms(poses(), obj, on, pts, nrm, 0.03, cfg, also_color=(10.0, 2.0))
    np.testing.assert_array_equal(none, 0.0)


def test_refined_first_adds_each_sets_best_in_score_order():
    from rio3d.pose.verify import refined_first

    order = np.array([3, 1, 0, 4, 2])  # best first
    sets = [0, 0, 1, 0, 2]  # hypothesis -> its set of matches
    assert refined_first(order, 2) == [3, 1]
    assert refined_first(order, 2, sets) == [3, 1, 4, 2]  # set 2's best (4), then set 1's
    assert refined_first(order, 5, sets) == [3, 1, 0, 4, 2]
    assert refined_first(order, 1, [0] * 5) == [3]  # one set: nothing more
