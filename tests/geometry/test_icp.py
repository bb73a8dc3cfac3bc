"""Point-to-plane ICP and mesh vertex normals."""

import numpy as np

from rio3d.geometry.icp import icp_refine, vertex_normals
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
