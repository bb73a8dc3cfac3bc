import numpy as np
import pytest

from rio3d.geometry.rotations import random_rotation, rotation_angle_deg, rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.matching import match_features
from rio3d.pose.ransac import RansacConfig, inlier_masks, ransac_rigid, ransac_sets


def data(seed=0, n=200, outliers=0.5, noise=0.005, upright=False):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, (n, 3))
    R = rotation_z(0.7) if upright else random_rotation(rng)
    T = make_transform(R, [1.0, -2.0, 0.5])
    Q = apply_transform(T, P) + rng.normal(0, noise, (n, 3))
    k = int(n * outliers)
    Q[:k] = rng.uniform(-3, 3, (k, 3))
    return P, Q, T, k


@pytest.mark.parametrize("outliers", [0.0, 0.5, 0.8])
def test_recovers_known_transform_with_outliers(outliers):
    P, Q, T, k = data(outliers=outliers)
    res = ransac_rigid(P, Q, RansacConfig(threshold=0.03))
    assert res.success
    assert rotation_angle_deg(res.transform[:3, :3].T @ T[:3, :3]) < 1.0
    assert np.linalg.norm(res.transform[:3, 3] - T[:3, 3]) < 0.02
    assert res.inliers[k:].mean() > 0.95
    assert k == 0 or res.inliers[:k].mean() < 0.05


def test_same_seed_same_pose_any_thread_count():
    import torch

    P, Q, _, _ = data(outliers=0.7, seed=3)
    a = ransac_rigid(P, Q, RansacConfig(seed=5))
    torch.set_num_threads(1)
    b = ransac_rigid(P, Q, RansacConfig(seed=5))
    torch.set_num_threads(2)
    np.testing.assert_array_equal(a.transform, b.transform)
    np.testing.assert_array_equal(a.inliers, b.inliers)


def test_inlier_masks_by_groups_equal_the_whole_batch_at_once():
    """Group by group (the last one short) the masks are those of one array of every
    hypothesis's moved points, to the last bit of each distance; points exactly at the
    threshold are outliers."""
    rng = np.random.default_rng(4)
    P, Q, _, _ = data(outliers=0.5, seed=4, n=300)
    Ts = np.stack([make_transform(random_rotation(rng), rng.normal(0, 1, 3))
                   for _ in range(75)])
    Ts[0] = np.eye(4)
    whole = ((apply_transform(Ts, P[None]) - Q[None]) ** 2).sum(-1)
    thr2 = float(np.sort(whole.ravel())[9000])
    got = inlier_masks(Ts, P, Q, thr2)
    assert got.shape == (75, 300) and got.dtype == bool
    np.testing.assert_array_equal(got, whole < thr2)
    assert 0 < got.sum() == 9000
    assert inlier_masks(Ts[:0], P, Q, thr2).shape == (0, 300)


def test_four_dof():
    P, Q, T, _ = data(outliers=0.6, upright=True)
    res = ransac_rigid(P, Q, RansacConfig(dof=4, threshold=0.03))
    np.testing.assert_allclose(res.transform, T, atol=0.02)
    assert abs(res.transform[2, 2] - 1) < 1e-9  # no tilt


def test_failure_modes():
    res = ransac_rigid(np.zeros((2, 3)), np.zeros((2, 3)))
    assert not res.success and res.iterations == 0
    rng = np.random.default_rng(0)
    junk = ransac_rigid(rng.normal(size=(30, 3)), rng.normal(size=(30, 3)) * 10,
                        RansacConfig(threshold=0.001, min_inliers=5))
    assert not junk.success


def test_matching_nearest_and_mutual():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(50, 16))
    b = np.concatenate([a + 1e-3, rng.normal(size=(20, 16))])
    si, ti, d = match_features(a, b, k=1)
    np.testing.assert_array_equal(si, ti)
    assert np.all(d < 0.01)
    si3, ti3, _ = match_features(a, b, k=3)
    assert len(si3) == 150 and np.all(ti3[::3] == np.arange(50))
    sm, tm, _ = match_features(a, b, k=3, mutual=True)
    assert set(zip(range(50), range(50), strict=True)) <= set(zip(sm, tm, strict=True))
    from rio3d.pose.matching import pairwise_sq_distances

    nearest_source = pairwise_sq_distances(a, b).argmin(axis=0)
    np.testing.assert_array_equal(nearest_source[tm], sm)
    e = match_features(np.zeros((0, 16)), b)
    assert all(len(x) == 0 for x in e)


def test_targets_squared_norms_given_once_are_the_same_bits():
    """Several feature sets matched to the same targets take the targets' squared norms
    once: the distances and matches are the same to the bit as computed for each set."""
    from rio3d.pose.matching import gated_matches, pairwise_sq_distances, squared_norms

    rng = np.random.default_rng(4)
    b = rng.standard_normal((700, 24)).astype(np.float32)
    b_sq = squared_norms(b)
    for n in (5, 1100):  # one chunk, and two (the norms serve every chunk)
        a = rng.standard_normal((n, 24)).astype(np.float32)
        assert np.array_equal(pairwise_sq_distances(a, b, b_sq), pairwise_sq_distances(a, b))
        for got, want in zip(match_features(a, b, k=3, chunk=1024, target_sq=b_sq),
                             match_features(a, b, k=3, chunk=1024), strict=True):
            assert np.array_equal(got, want)
        pos = rng.random((700, 3))
        for got, want in zip(gated_matches(a, b, 5, 5, pos, None, None, target_sq=b_sq),
                             gated_matches(a, b, 5, 5, pos, None, None), strict=True):
            assert np.array_equal(got, want) if got is not None else want is None


def test_views_pooled_into_their_unit_mean():
    """:func:`mean_view`: each row the mean of the views' rows, at unit length, in their
    dtype (a zero mean stays zero); :func:`pooled_views` gives it for ``mean`` and more than
    one view, the views as they are otherwise; the same bits on every call."""
    from rio3d.pose.matching import mean_view, pooled_views

    rng = np.random.default_rng(5)
    views = [rng.standard_normal((40, 16)).astype(np.float32) for _ in range(4)]
    views[1][0] = -views[0][0]
    views[3][0] = -views[2][0]  # row 0 sums to zero
    m = mean_view(views)
    assert m.dtype == np.float32 and m.shape == (40, 16)
    want = np.mean(np.stack(views).astype(np.float64), axis=0)[1:]
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(m[1:], want, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(m[1:], axis=1), 1.0, atol=1e-6)
    assert np.all(m[0] == 0)
    assert np.array_equal(mean_view(views), m)
    assert [len(pooled_views(views, p)) for p in ("sets", "mean")] == [4, 1]
    assert np.array_equal(pooled_views(views, "mean")[0], m)
    assert pooled_views(views[:1], "mean")[0] is views[0]


def test_descriptor_distances_same_bits_for_any_thread_count(monkeypatch):
    """OpenBLAS's products differ in the last bits between thread counts; the matching's
    distances must not (they decide which matches RANSAC sees)."""
    from threadpoolctl import ThreadpoolController

    from rio3d.pose.matching import pairwise_sq_distances

    rng = np.random.default_rng(1)
    a = rng.standard_normal((1004, 32)).astype(np.float32)
    b = rng.standard_normal((5011, 32)).astype(np.float32)
    outs = []
    for n in (1, 2):
        monkeypatch.setenv("OMP_NUM_THREADS", str(n))
        with ThreadpoolController().limit(limits=n, user_api="blas"):
            outs.append(pairwise_sq_distances(a, b))
    assert np.array_equal(outs[0], outs[1])
    exact = ((a[:, None].astype(np.float64) - b[None]) ** 2).sum(-1)
    np.testing.assert_allclose(outs[0], exact, rtol=1e-4, atol=1e-3)


def test_spread_keeps_k_places_not_one_place_k_times():
    from rio3d.pose.matching import first_per_source, spread_per_source

    # source 0's four nearest: two at one place (5 cm apart), then two at another, 1 m off;
    # source 1's: two places; source 2 has one match
    positions = np.array([[0, 0, 0], [0.05, 0, 0], [1, 0, 0], [1.02, 0, 0], [3, 0, 0.0]])
    si = np.array([0, 0, 0, 0, 1, 1, 2])
    ti = np.array([0, 1, 2, 3, 4, 0, 1])
    s2, t2 = spread_per_source(si, ti, positions, 2, 0.1)
    assert s2.tolist() == [0, 0, 1, 1, 2] and t2.tolist() == [0, 2, 4, 0, 1]
    # a wider spread than any gap keeps each source's first match only
    s3, t3 = spread_per_source(si, ti, positions, 2, 5.0)
    assert s3.tolist() == [0, 1, 2] and t3.tolist() == [0, 4, 1]
    # spread 0 is the k nearest, as before
    for k in (1, 2, 3):
        a, b = spread_per_source(si, ti, positions, k, 0.0)
        c, d = first_per_source(si, ti, k)
        assert a.tolist() == c.tolist() and b.tolist() == d.tolist()
    e = spread_per_source(np.zeros(0, np.int64), np.zeros(0, np.int64), positions, 2, 0.1)
    assert len(e[0]) == len(e[1]) == 0


def test_spread_setting_is_checked():
    from rio3d.errors import UsageError
    from rio3d.pose.relocalize import RelocalizerConfig

    with pytest.raises(UsageError, match="match_spread"):
        RelocalizerConfig(match_spread=-0.1)


def test_candidates_hold_each_consistent_motion_once():
    # two groups of correspondences, each consistent with its own motion: the second best
    # distinct hypothesis is the other motion, not a copy of the best
    rng = np.random.default_rng(4)
    P = rng.uniform(-1, 1, (120, 3))
    T1 = make_transform(rotation_z(0.3), [1.0, 0.0, 0.0])
    T2 = make_transform(rotation_z(-1.2), [-2.0, 1.0, 0.0])
    Q = np.concatenate([apply_transform(T1, P[:70]), apply_transform(T2, P[70:])])
    res = ransac_rigid(P, Q, RansacConfig(threshold=0.02, candidates=5))
    assert 2 <= len(res.candidates) <= 5
    np.testing.assert_array_equal(res.candidates[0][0], res.transform)
    np.testing.assert_array_equal(res.candidates[0][1], res.inliers)
    assert res.inliers[:70].all() and not res.inliers[70:].any()
    second_T, second_inl = res.candidates[1]
    assert rotation_angle_deg(second_T[:3, :3].T @ T2[:3, :3]) < 0.5
    assert second_inl[70:].all()
    # one candidate is plain RANSAC
    one = ransac_rigid(P, Q, RansacConfig(threshold=0.02))
    np.testing.assert_array_equal(one.transform, res.transform)


def test_min_iterations_find_a_pose_of_few_matches_that_confidence_stops_short_of():
    """200 matches agree on a wrong pose (a look-alike surface), 10 on the true one, 290 are
    outliers. The wrong pose's inlier ratio satisfies the confidence after the first batch,
    where a sample of two true matches (4 in 10,000) is unlikely; with at least 50,000
    hypotheses drawn, the true pose is among the candidates."""
    rng = np.random.default_rng(4)
    P = rng.uniform(-0.3, 0.3, (500, 3))
    wrong = make_transform(rotation_z(2.0), [1.0, 0.5, 0.0])
    true = make_transform(rotation_z(0.3), [-1.0, 0.2, 0.0])
    Q = rng.uniform(-2, 2, (500, 3))
    Q[:200] = apply_transform(wrong, P[:200])
    Q[200:210] = apply_transform(true, P[200:210])

    def found(cfg):
        res = ransac_rigid(P, Q, cfg)
        return res.iterations, any(
            rotation_angle_deg(T[:3, :3].T @ true[:3, :3]) < 2 and
            np.linalg.norm(T[:3, 3] - true[:3, 3]) < 0.02 for T, _ in res.candidates)

    base = dict(dof=4, threshold=0.03, batch=200, candidates=10, seed=1)
    n, hit = found(RansacConfig(**base))
    assert n == 200 and not hit
    n, hit = found(RansacConfig(**base, min_iterations=50000))
    assert n == 50000 and hit
    with pytest.raises(Exception, match="min_iterations"):
        RansacConfig(min_iterations=-1)


def test_local_refits_let_noisy_true_matches_beat_exact_false_ones():
    """40 true matches, each 3 cm off (a sample of two fits a pose a few degrees wrong, which
    keeps fewer of them), against 30 exact matches of a wrong pose and 400 outliers. Fitting
    each batch's best hypotheses again to their inliers finds the true pose for more of 10
    seeds, and keeps it wherever the plain ranking found it."""

    def right(seed, lo):
        rng = np.random.default_rng(seed)
        P = rng.uniform(-0.2, 0.2, (470, 3))
        true = make_transform(rotation_z(0.4), [1.0, 0.0, 0.0])
        wrong = make_transform(rotation_z(2.5), [-1.0, 0.5, 0.0])
        Q = rng.uniform(-2, 2, (470, 3))
        Q[:40] = apply_transform(true, P[:40]) + rng.normal(0, 0.03, (40, 3))
        Q[40:70] = apply_transform(wrong, P[40:70])
        r = ransac_rigid(P, Q, RansacConfig(dof=4, threshold=0.06, seed=seed,
                                            local_refits=lo))
        return rotation_angle_deg(r.transform[:3, :3].T @ true[:3, :3]) < 5

    plain = [right(s, 0) for s in range(10)]
    refit = [right(s, 50) for s in range(10)]
    assert sum(refit) >= sum(plain) + 2
    assert all(b for a, b in zip(plain, refit, strict=True) if a)
    with pytest.raises(Exception, match="local_refits"):
        RansacConfig(local_refits=-1)


def _split_sets(seed=0):
    """Two sets of matches of one object: each holds 4 true matches (of ``T``) and 6 that
    agree with a look-alike pose of its own, so each set alone prefers its look-alike."""
    rng = np.random.default_rng(seed)
    T = make_transform(rotation_z(0.4), [1.0, 0.5, 0.0])
    sets = []
    for j in range(2):
        W = make_transform(rotation_z(2.0 + j), [-1.0 - j, 2.0, 0.0])
        P = rng.uniform(-0.5, 0.5, (10, 3))
        Q = np.concatenate([apply_transform(T, P[:4]), apply_transform(W, P[4:])])
        sets.append((P, Q))
    return sets, T


def test_sets_pooled_count_inliers_over_every_set():
    sets, T = _split_sets()
    cfg = RansacConfig(dof=4, threshold=0.03)
    own = ransac_sets(sets, cfg, instance=3, candidates=1)
    for r in own:  # alone, each set's look-alike wins (6 inliers against 4)
        assert r.num_inliers == 6 and len(r.inliers) == 10
        assert np.linalg.norm(r.transform[:3, 3] - T[:3, 3]) > 0.5
    pooled = ransac_sets(sets, cfg, instance=3, candidates=1, pooled=True)
    for r in pooled:  # the true pose has 8 inliers over both sets
        assert r.num_inliers == 8 and len(r.inliers) == 20
        np.testing.assert_allclose(r.transform, T, atol=1e-6)
        assert r.inliers[[0, 1, 2, 3, 10, 11, 12, 13]].all()


def test_sets_pooled_draws_only_from_its_own_rows():
    sets, _ = _split_sets(1)
    P = np.concatenate([a for a, _ in sets])
    Q = np.concatenate([b for _, b in sets])
    # drawn from rows the true pose has none of, RANSAC cannot find it, however it counts
    res = ransac_rigid(P, Q, RansacConfig(dof=4, threshold=0.03), sample=np.arange(4, 10))
    assert res.num_inliers == 6 and len(res.inliers) == 20
    assert not res.inliers[:4].any()


def test_sets_one_set_is_the_same_either_way():
    sets, _ = _split_sets(2)
    cfg = RansacConfig(dof=4, threshold=0.03, seed=4)
    a = ransac_sets(sets[:1], cfg, instance=5, candidates=3)
    b = ransac_sets(sets[:1], cfg, instance=5, candidates=3, pooled=True)
    np.testing.assert_array_equal(a[0].transform, b[0].transform)
    np.testing.assert_array_equal(a[0].inliers, b[0].inliers)


def _look_alike_case(seed=0):
    """An object's matches: 12 true ones, and 40 that a single wrong pose (a look-alike
    surface 2 m away, turned) carries within the threshold, plus noise matches."""
    rng = np.random.default_rng(seed)
    T_true = make_transform(rotation_z(0.4), [1.0, 0.5, 0.0])
    T_wrong = make_transform(rotation_z(-1.1), [-1.5, 2.0, 0.0])
    P = rng.uniform(-0.4, 0.4, (80, 3))
    Q = rng.uniform(-3, 3, (80, 3))
    Q[:12] = apply_transform(T_true, P[:12]) + rng.normal(0, 0.003, (12, 3))
    Q[12:52] = apply_transform(T_wrong, P[12:52]) + rng.normal(0, 0.003, (40, 3))
    w = np.full(80, 0.05)
    w[:12] = 0.9  # the true matches distinctive, the look-alike's and the noise's not
    return P, Q, w, T_true, T_wrong


def test_scored_by_weights_the_few_distinctive_matches_win():
    P, Q, w, T_true, T_wrong = _look_alike_case()
    cfg = RansacConfig(dof=4, threshold=0.03, seed=0)
    plain = ransac_rigid(P, Q, cfg)
    np.testing.assert_allclose(plain.transform, T_wrong, atol=0.02)
    weighted = ransac_rigid(P, Q, cfg, score_weights=w)
    np.testing.assert_allclose(weighted.transform, T_true, atol=0.02)
    assert weighted.inliers[:12].all() and not weighted.inliers[12:52].any()
    again = ransac_rigid(P, Q, cfg, score_weights=w)
    np.testing.assert_array_equal(again.transform, weighted.transform)  # seeded


def test_samples_drawn_in_proportion_to_the_weights():
    from rio3d.pose.ransac import _sample_weighted

    rng = np.random.default_rng(0)
    w = np.array([0.0, 1.0, 3.0, 0.0, 6.0])
    idx = _sample_weighted(rng, np.cumsum(w) / w.sum(), 2, 20000)
    assert (idx[:, 0] != idx[:, 1]).all()
    assert not np.isin(idx, [0, 3]).any()  # rows of weight 0 are never drawn
    share = np.bincount(idx.ravel(), minlength=5) / idx.size
    # pairs of distinct rows: row 4 less often than its 0.6 alone, row 1 more than 0.1
    assert share[4] > share[2] > share[1] > 0.1
    a = _sample_weighted(np.random.default_rng(3), np.cumsum(w) / w.sum(), 2, 50)
    b = _sample_weighted(np.random.default_rng(3), np.cumsum(w) / w.sum(), 2, 50)
    np.testing.assert_array_equal(a, b)


def test_weights_are_checked():
    from rio3d.errors import UsageError

    P, Q, w, _, _ = _look_alike_case()
    with pytest.raises(UsageError, match="weights"):
        ransac_rigid(P, Q, RansacConfig(dof=4), np.zeros(len(P)))
    with pytest.raises(UsageError, match="score_weights"):
        ransac_rigid(P, Q, RansacConfig(dof=4), score_weights=w[:5])
    with pytest.raises(UsageError, match="pooled"):
        ransac_sets([(P, Q), (P, Q)], RansacConfig(dof=4), 0, 3, pooled=True,
                    weights=[w, w])


@pytest.mark.parametrize("weigh", ["sample", "score", "both"])
def test_sets_with_weights_find_the_distinctive_pose(weigh):
    P, Q, w, T_true, _ = _look_alike_case(1)
    res = ransac_sets([(P, Q)], RansacConfig(dof=4, threshold=0.03), 2, 3, weights=[w],
                      weigh=weigh)
    if weigh == "sample":  # drawn mostly from the true matches, but counted by number
        assert any(np.allclose(T, T_true, atol=0.02) for T, _ in res[0].candidates)
    else:
        np.testing.assert_allclose(res[0].transform, T_true, atol=0.02)


def test_match_weights_tell_a_distinctive_match_from_a_crowd():
    from rio3d.pose.matching import match_weights, source_scale

    # source 0: its nearest far nearer than its last looked-at neighbour; source 1: a crowd
    si = np.array([0, 0, 0, 1, 1, 1])
    d = np.array([0.1, 0.8, 1.0, 0.95, 0.97, 1.0])
    scale = source_scale(si, d, 3)
    np.testing.assert_allclose(scale, [1.0, 1.0, 0.0])
    w = match_weights(d[[0, 3]], si[[0, 3]], scale)
    np.testing.assert_allclose(w, [0.9, 0.05])
    assert match_weights(np.array([1.0, 0.3]), np.array([0, 2]), scale).tolist() == [0.01, 0.01]


def test_candidates_at_distinct_places():
    """With ``distinct_radius`` a hypothesis that puts the object's centre near where a
    better one puts it is dropped whatever its rotation; without, only the same pose is."""
    from rio3d.pose.ransac import _distinct_best

    centre = np.zeros(3)
    Ts = np.stack([make_transform(rotation_z(a), t) for a, t in
                   ((0.0, [0, 0, 0]), (1.2, [0.05, 0, 0]), (0.0, [0.5, 0, 0]),
                    (2.0, [0.55, 0.05, 0]), (0.0, [2.0, 0, 0]))])
    counts = np.array([50, 40, 30, 20, 10])
    assert _distinct_best(Ts, counts, 5, centre, 0.06) == [0, 1, 2, 3, 4]
    assert _distinct_best(Ts, counts, 5, centre, 0.06, radius=0.2) == [0, 2, 4]
    assert _distinct_best(Ts, counts, 2, centre, 0.06, radius=0.2) == [0, 2]
    # RANSAC's candidates: the look-alike's and the truth's places both among them, and no
    # two within the radius
    P, Q, _, T_true, T_wrong = _look_alike_case()
    res = ransac_rigid(P, Q, RansacConfig(dof=4, threshold=0.03, candidates=5,
                                          distinct_radius=0.3))
    X = np.array([apply_transform(T, P.mean(axis=0)[None])[0] for T, _ in res.candidates])
    gaps = np.linalg.norm(X[:, None] - X[None], axis=2)[np.triu_indices(len(X), 1)]
    assert (gaps >= 0.3 - 1e-9).all()
    np.testing.assert_allclose(res.candidates[0][0], T_wrong, atol=0.02)
    assert any(np.allclose(T, T_true, atol=0.02) for T, _ in res.candidates)
    with pytest.raises(Exception, match="distinct_radius"):
        RansacConfig(distinct_radius=-1.0)
