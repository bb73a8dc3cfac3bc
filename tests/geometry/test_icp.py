"""Point-to-plane ICP and mesh vertex normals."""

import numpy as np

from rio3d.geometry.icp import icp_refine, icp_refine_many, vertex_normals
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import axis_angle_matrix, rotation_angle_deg
from rio3d.geometry.transforms import apply_transform, make_transform


def corner_points(n=30):
    """Three perpendicular planes (a corner: every motion is constrained)."""
    g = np.linspace(0.0, 1.0, n)
    a, b = np.meshgrid(g, g)
    a, b = a.ravel(), b.ravel()
    z = np.zeros_like(a)
    pts = np.concatenate([np.c_[a, b, z], np.c_[a, z, b], np.c_[z, a, b]])
    nrm = np.concatenate([np.tile([0, 0, 1.0], (len(a), 1)), np.tile([0, 1.0, 0], (len(a), 1)),
                          np.tile([1.0, 0, 0], (len(a), 1))])
    return pts, nrm


def test_icp_undoes_a_known_perturbation():
    pts, nrm = corner_points()
    src = pts[::3]
    off = make_transform(axis_angle_matrix([1.0, 2.0, 3.0], np.radians(3.0)),
                         [0.02, -0.015, 0.01])
    T, fitness = icp_refine(apply_transform(off, src), pts, nrm, np.eye(4), 0.08)
    np.testing.assert_allclose(T @ off, np.eye(4), atol=1e-4)
    assert fitness == 1.0
    assert rotation_angle_deg((T @ off)[:3, :3]) < 0.01


def test_icp_is_deterministic_and_keeps_a_perfect_fit():
    pts, nrm = corner_points()
    src = pts[::5]
    T, fit = icp_refine(src, pts, nrm, np.eye(4))
    np.testing.assert_allclose(T, np.eye(4), atol=1e-9)
    assert fit == 1.0
    a = icp_refine(src + 0.01, pts, nrm, np.eye(4))[0]
    b = icp_refine(src + 0.01, pts, nrm, np.eye(4))[0]
    np.testing.assert_array_equal(a, b)
    _, f0 = icp_refine(src[:0], pts, nrm, np.eye(4))
    assert f0 == 0.0


def test_vertex_normals_of_a_square():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    np.testing.assert_allclose(vertex_normals(v, f), np.tile([0, 0, 1.0], (4, 1)))


def _plain_icp(P, Q, N, T, max_distance, iterations, tolerance=1e-6):
    """One pose at a time, one query per iteration: the definition."""
    tree = NearestTree(Q)  # the tree icp_refine_many builds (ties go its way)
    T = T.copy()
    for _ in range(iterations):
        moved = apply_transform(T, P)
        d, j = tree.query(moved, distance_upper_bound=max_distance)
        ok = np.isfinite(d)
        if ok.sum() < 6:
            break
        p, q, n = moved[ok], Q[j[ok]], N[j[ok]]
        r = np.einsum("ij,ij->i", p - q, n)
        J = np.concatenate([np.cross(p, n), n], axis=1)
        x = -np.linalg.solve(J.T @ J + 1e-9 * np.eye(6), J.T @ r)
        ang = float(np.linalg.norm(x[:3]))
        dT = make_transform(axis_angle_matrix(x[:3], ang) if ang > 0 else np.eye(3), x[3:])
        T = dT @ T
        if ang < tolerance and np.linalg.norm(x[3:]) < tolerance:
            break
    d, _ = tree.query(apply_transform(T, P), distance_upper_bound=max_distance)
    return T, float(np.isfinite(d).mean())


def test_icp_of_many_poses_equals_one_at_a_time():
    """Poses that converge, that run out of iterations and that find too few pairs (far
    off) stop at different iterations; each result is the one-pose definition's, bit for
    bit."""
    pts, nrm = corner_points()
    src = pts[::4]
    inits = [np.eye(4), make_transform(np.eye(3), [0.02, 0.01, -0.01]),
             make_transform(axis_angle_matrix([0, 0, 1.0], np.radians(4.0)), [0.03, 0, 0]),
             make_transform(np.eye(3), [5.0, 5.0, 5.0])]
    for iterations in (3, 30):
        got = icp_refine_many(src, pts, nrm, inits, 0.08, iterations)
        for (T, fit), init in zip(got, inits, strict=True):
            want_T, want_fit = _plain_icp(src, pts, nrm, init, 0.08, iterations)
            np.testing.assert_array_equal(T, want_T)
            assert fit == want_fit
    assert got[3][1] == 0.0 and np.array_equal(got[3][0], inits[3])
    assert icp_refine_many(src, pts, nrm, [], 0.08) == []


def test_corner_sums_equal_the_add_at_loop():
    """Bit for bit the sums of adding each face's value to its first, second and third
    corners in turn (vertices in many faces, one in none)."""
    from rio3d.geometry.icp import corner_sums

    rng = np.random.default_rng(4)
    faces = rng.integers(0, 30, (200, 3))
    values = rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-3, 4, (200, 1))
    want = np.zeros((31, 3))
    for k in range(3):
        np.add.at(want, faces[:, k], values)
    np.testing.assert_array_equal(corner_sums(faces, values, 31), want)


def cylinder_points(centre, radius=0.1, height=0.3, n=40):
    """A vase-like surface: the side of an upright cylinder (any turn about its axis fits
    as well), with its outward normals."""
    a, z = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False), np.linspace(0, height, n))
    a, z = a.ravel(), z.ravel()
    nrm = np.c_[np.cos(a), np.sin(a), np.zeros_like(a)]
    return np.asarray(centre) + np.c_[radius * nrm[:, :2], z], nrm


def test_icp_about_the_centroid_keeps_a_free_turn_in_place():
    """A cylinder metres from the origin, started 1 cm and 3 degrees off: about the
    centroid, ICP keeps it on its axis (every pose it ends in puts the axis within 1 cm and
    2 degrees of the truth); the result is a rigid transform."""
    rng = np.random.default_rng(0)
    pts, nrm = cylinder_points([4.0, 1.0, 0.8])
    src = pts[rng.permutation(len(pts))[:300]] + rng.normal(0, 0.002, (300, 3))
    centre = pts.mean(axis=0)
    for axis in ([1.0, 0, 0], [0, 1.0, 0.5]):
        turn = axis_angle_matrix(axis, np.radians(3.0))
        off = make_transform(turn, centre - turn @ centre + [0.01, 0.0, 0.0])
        T, fit = icp_refine(apply_transform(off, src), pts, nrm, np.eye(4), 0.05, 30,
                            pivot="centroid")
        both = T @ off
        np.testing.assert_allclose(both[:3, :3] @ both[:3, :3].T, np.eye(3), atol=1e-9)
        up = both[:3, :3] @ [0, 0, 1.0]
        assert np.degrees(np.arccos(np.clip(up[2], -1, 1))) < 2.0
        moved = apply_transform(both, centre[None])[0]
        assert np.linalg.norm(moved[:2] - centre[:2]) < 0.01
        assert fit > 0.95


def test_icp_pivots_agree_where_every_motion_is_constrained():
    """On the corner both pivots undo the same perturbation to the same pose; an unknown
    pivot is refused."""
    pts, nrm = corner_points()
    src = pts[::3] + [3.0, -2.0, 1.0]
    target = pts + [3.0, -2.0, 1.0]
    turn, centre = axis_angle_matrix([1.0, 2.0, 3.0], np.radians(3.0)), src.mean(axis=0)
    off = make_transform(turn, centre - turn @ centre + [0.02, -0.015, 0.01])
    for pivot in ("origin", "centroid"):
        T, fit = icp_refine(apply_transform(off, src), target, nrm, np.eye(4), 0.08,
                            pivot=pivot)
        np.testing.assert_allclose(T @ off, np.eye(4), atol=1e-5)
        assert fit == 1.0
    import pytest

    from rio3d.errors import UsageError

    with pytest.raises(UsageError, match="pivot"):
        icp_refine(src, target, nrm, np.eye(4), pivot="middle")


def test_icp_hold_keeps_the_free_turn_of_its_start():
    """With ``hold``, a cylinder started turned 20 degrees about its own axis (which fits
    as well) and 1 cm off keeps that turn within 0.15 degree (damped steps alone let it
    drift 0.3, about the origin 2.5), and comes back onto its axis; on the corner, where
    every motion is constrained, the hold costs under 0.1 degree and 1 mm; a hold without
    the centroid pivot, or below 0, is refused."""
    import pytest

    from rio3d.errors import UsageError

    rng = np.random.default_rng(1)
    pts, nrm = cylinder_points([4.0, 1.0, 0.8])
    src = pts[rng.permutation(len(pts))[:300]] + rng.normal(0, 0.002, (300, 3))
    centre = pts.mean(axis=0)
    spin = axis_angle_matrix([0, 0, 1.0], np.radians(20.0))
    start = make_transform(spin, centre - spin @ centre + [0.01, 0.0, 0.0])
    T, fit = icp_refine(src, pts, nrm, start, 0.05, 30, pivot="centroid", hold=3e-3)
    turn = np.degrees(np.arctan2(T[1, 0], T[0, 0]))
    assert abs(turn - 20.0) < 0.15
    moved = apply_transform(T, centre[None])[0]
    assert np.linalg.norm(moved[:2] - centre[:2]) < 0.002 and fit > 0.95

    pts, nrm = corner_points()
    src = pts[::3] + [3.0, -2.0, 1.0]
    target = pts + [3.0, -2.0, 1.0]
    turn3, c = axis_angle_matrix([1.0, 2.0, 3.0], np.radians(3.0)), src.mean(axis=0)
    off = make_transform(turn3, c - turn3 @ c + [0.02, -0.015, 0.01])
    T, _ = icp_refine(apply_transform(off, src), target, nrm, np.eye(4), 0.08,
                      pivot="centroid", hold=3e-3)
    both = T @ off
    angle = np.degrees(np.arccos(np.clip((np.trace(both[:3, :3]) - 1) / 2, -1, 1)))
    assert angle < 0.1 and np.linalg.norm(apply_transform(both, c[None])[0] - c) < 0.001
    for pivot, hold in (("origin", 1e-3), ("centroid", -1.0)):
        with pytest.raises(UsageError, match="hold"):
            icp_refine(src, target, nrm, np.eye(4), pivot=pivot, hold=hold)


class _CountingTree(NearestTree):
    """A KD-tree that counts the points it is queried with."""

    queried = 0

    def query(self, x, *args, **kwargs):
        type(self).queried += len(x)
        return super().query(x, *args, **kwargs)


def test_icp_merge_stops_poses_that_reach_a_better_ones_end():
    """Four starts in one basin of the corner, and one far off (too few pairs): with
    ``merge`` the near ones end where the first ends (within ``merge`` of their own ends
    without it), with its fitness, for fewer queried points; the far one is left alone;
    ``merge=0`` is the plain result; a merge below 0, or with a hold, is refused."""
    import pytest

    from rio3d.errors import UsageError

    pts, nrm = corner_points()
    src = pts[::4]
    turn = axis_angle_matrix([0, 0, 1.0], np.radians(2.0))
    inits = [make_transform(np.eye(3), [0.02, 0.01, -0.01]),
             make_transform(turn, [0.03, 0, 0]),
             make_transform(np.eye(3), [5.0, 5.0, 5.0]),
             make_transform(turn.T, [-0.01, 0.02, 0.0]),
             make_transform(np.eye(3), [0.0, 0.0, 0.03])]
    plain_tree, merged_tree = _CountingTree(pts), _CountingTree(pts)
    plain = icp_refine_many(src, pts, nrm, inits, 0.08, 30, tree=plain_tree)
    plain_queried = _CountingTree.queried
    _CountingTree.queried = 0
    merged = icp_refine_many(src, pts, nrm, inits, 0.08, 30, tree=merged_tree, merge=1e-3)
    assert _CountingTree.queried < plain_queried
    for h in (0, 1, 3, 4):
        np.testing.assert_array_equal(merged[h][0], merged[0][0])
        assert merged[h][1] == merged[0][1] == 1.0
        moved = apply_transform(merged[h][0], src) - apply_transform(plain[h][0], src)
        assert np.linalg.norm(moved, axis=1).max() < 1e-3
    np.testing.assert_array_equal(merged[2][0], inits[2])
    assert merged[2][1] == 0.0
    for (T, fit), (want_T, want_fit) in zip(
            icp_refine_many(src, pts, nrm, inits, 0.08, 30, merge=0.0), plain, strict=True):
        np.testing.assert_array_equal(T, want_T)
        assert fit == want_fit
    for merge, more in ((-1e-3, {}), (1e-3, {"pivot": "centroid", "hold": 1e-3})):
        with pytest.raises(UsageError, match="merge"):
            icp_refine_many(src, pts, nrm, inits, merge=merge, **more)


def test_icp_merge_follows_a_chain_to_its_end():
    """A pose merged into one that is itself merged later takes the end of the last."""
    from rio3d.geometry.icp import _unmerged

    Ts = [make_transform(np.eye(3), [0.0, 0.0, z]) for z in (0.0, 0.8e-3, 1.6e-3)]
    c = np.zeros(3)
    follows: dict[int, int] = {}
    assert _unmerged([1, 2], Ts, c, 1.0, 1e-3, follows) == [1] and follows == {2: 1}
    assert _unmerged([0, 1], Ts, c, 1.0, 1e-3, follows) == [0] and follows == {2: 1, 1: 0}


def test_the_jacobian_rows_are_numpys_cross_products():
    from rio3d.geometry.icp import _jacobian

    rng = np.random.default_rng(3)
    arm, nrm = rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    np.testing.assert_array_equal(_jacobian(arm, nrm),
                                  np.concatenate([np.cross(arm, nrm), nrm], axis=1))
