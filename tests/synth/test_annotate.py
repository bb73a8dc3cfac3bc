"""The generator's ground truth: best fit to the fused scans, then click noise."""

import numpy as np

from rio3d.geometry.rotations import axis_angle_matrix, rotation_angle_deg, rotation_z
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform
from rio3d.synth.annotate import (
    AnnotationConfig,
    FusedScan,
    annotate_rescan,
    best_fit,
    click_noise,
    spread_points,
)
from tests.conftest import box_mesh


def dense_box(centre, size, n=12):
    """A box surface sampled on a grid, as triangles (vertices, faces)."""
    v, f = box_mesh(centre, size)
    import open3d as o3d

    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    m = m.subdivide_midpoint(number_of_iterations=3)
    return np.asarray(m.vertices), np.asarray(m.triangles)


def corner_scene():
    """An object in a corner: a box on a floor against two walls (well constrained)."""
    parts = [((1.0, 1.0, -0.05), (2.0, 2.0, 0.1)), ((-0.05, 1.0, 0.5), (0.1, 2.0, 1.0)),
             ((1.0, -0.05, 0.5), (2.0, 0.1, 1.0)), ((0.6, 0.7, 0.25), (0.4, 0.3, 0.5))]
    vs, fs, ids, off = [], [], [], 0
    for i, (c, s) in enumerate(parts, start=1):
        v, f = dense_box(c, s)
        vs.append(v)
        fs.append(f + off)
        ids.append(np.full(len(v), i))
        off += len(v)
    return FusedScan(np.concatenate(vs), np.concatenate(fs), np.concatenate(ids))


def test_best_fit_undoes_a_known_perturbation():
    scan = corner_scene()
    obj = scan.vertices[scan.instance == 4]
    truth = make_transform(rotation_z(0.4), [0.5, -0.2, 0.0])
    target = apply_transform(truth, obj)
    from rio3d.geometry.icp import vertex_normals

    normals = vertex_normals(apply_transform(truth, scan.vertices),
                             scan.faces)[scan.instance == 4]
    off = make_transform(axis_angle_matrix([0.3, 0.5, 1.0], np.radians(2.0)), [0.02, -0.015,
                                                                              0.01])
    T = best_fit(obj, target, normals, off @ truth, AnnotationConfig())
    np.testing.assert_allclose(T, truth, atol=1e-4)
    # too few points: the initial pose is kept
    few = best_fit(obj[:5], target[:5], normals[:5], off @ truth, AnnotationConfig())
    np.testing.assert_array_equal(few, off @ truth)


def test_click_noise_is_small_seeded_and_off_when_zero():
    scan = corner_scene()
    pts = scan.vertices[scan.instance == 4]
    T = make_transform(rotation_z(1.0), [1.0, 2.0, 0.0])
    cfg = AnnotationConfig()
    a = click_noise(pts, T, np.random.default_rng(3), cfg)
    b = click_noise(pts, T, np.random.default_rng(3), cfg)
    np.testing.assert_array_equal(a, b)
    c = pts.mean(0, keepdims=True)
    moved = np.linalg.norm(apply_transform(a, c) - apply_transform(T, c))
    assert 0 < moved < 0.02
    assert rotation_angle_deg(a[:3, :3].T @ T[:3, :3]) < 3.0
    cfg0 = AnnotationConfig(click_noise_m=0.0)
    np.testing.assert_array_equal(click_noise(pts, T, np.random.default_rng(3), cfg0), T)


def test_spread_points_are_spread():
    pts = np.random.default_rng(0).uniform(0, 1, (2000, 3))
    s = spread_points(pts, 6, np.random.default_rng(1))
    d = np.linalg.norm(s[:, None] - s[None], axis=-1)[np.triu_indices(6, 1)]
    assert len(s) == 6 and d.min() > 0.4


def test_annotate_rescan_fits_a_drifted_scan():
    """The rescan is the reference seen through a transform, with a small extra offset that
    stands for drift: the fitted scan transform absorbs the offset, the moved object's fit
    recovers its true motion in the drifted scan."""
    ref = corner_scene()
    M_true = make_transform(rotation_z(0.3), [0.4, 0.1, 0.0])  # rescan -> reference
    drift = make_transform(rotation_z(np.radians(0.5)), [0.01, -0.008, 0.0])
    motion = make_transform(rotation_z(0.5), [0.1, 0.2, 0.0])  # object 4, in the rescan
    to_rescan = drift @ invert_transform(M_true)
    v = apply_transform(to_rescan, ref.vertices)
    obj = ref.instance == 4
    c = v[obj].mean(0)
    v[obj] = apply_transform(make_transform(motion[:3, :3], c - motion[:3, :3] @ c
                                            + motion[:3, 3]), v[obj])
    res = FusedScan(v, ref.faces, ref.instance)
    about_c = make_transform(motion[:3, :3], c - motion[:3, :3] @ c + motion[:3, 3])
    T_true = about_c @ to_rescan
    exact = about_c @ invert_transform(M_true)  # the simulation's pose, blind to the drift
    cfg = AnnotationConfig(click_noise_m=0.0)
    M, T = annotate_rescan(ref, res, M_true, {4: exact}, [1, 2, 3], np.random.default_rng(0),
                           cfg)
    np.testing.assert_allclose(M, invert_transform(to_rescan), atol=1e-4)
    np.testing.assert_allclose(T[4], T_true, atol=1e-4)
    # best_fit off: the exact poses pass through
    M0, T0 = annotate_rescan(ref, res, M_true, {4: np.eye(4)}, [1, 2, 3],
                             np.random.default_rng(0), AnnotationConfig(best_fit=False))
    np.testing.assert_array_equal(M0, M_true)
    np.testing.assert_array_equal(T0[4], np.eye(4))


def test_a_fit_that_slides_far_keeps_the_simulation_pose():
    """Where the object's fit leaves its simulation pose by more than the drift can explain
    (here its rescan vertices lie 4.5 cm off, inside ICP's reach), the fit is taken as
    degenerate and the simulation pose kept; a fit within the bounds is used."""
    from rio3d.synth.annotate import fit_is_plausible

    ref = corner_scene()
    obj = ref.instance == 4
    cfg = AnnotationConfig(click_noise_m=0.0)
    for offset, kept in ((0.045, True), (0.02, False)):
        v = ref.vertices.copy()
        v[obj] += [offset, 0.0, 0.0]
        res = FusedScan(v, ref.faces, ref.instance)
        _, T = annotate_rescan(ref, res, np.eye(4), {4: np.eye(4)}, [1, 2, 3],
                               np.random.default_rng(0), cfg)
        if kept:
            np.testing.assert_array_equal(T[4], np.eye(4))
        else:
            np.testing.assert_allclose(T[4][:3, 3], [offset, 0, 0], atol=2e-3)
    pts = ref.vertices[obj]
    assert fit_is_plausible(pts, make_transform(translation=[0.03, 0, 0]), np.eye(4), 0.04)
    assert not fit_is_plausible(pts, make_transform(translation=[0.05, 0, 0]), np.eye(4), 0.04)
    c = pts.mean(axis=0)  # a spin about the centre moves no centre (symmetric objects)
    spin = make_transform(rotation_z(1.0), c - rotation_z(1.0) @ c)
    assert fit_is_plausible(pts, spin, np.eye(4), 0.04)
