import numpy as np
import pytest

from rio3d.synth.primitives import box
from rio3d.volumes.keypoints import (
    HarrisConfig,
    detect_keypoints,
    farthest_points,
    harris_response,
    object_keypoints,
    refine_keypoints,
    uniform_keypoints,
)
from rio3d.volumes.tsdf import tsdf_from_mesh

CORNERS = np.array([[x, y, z] for x in (-0.3, 0.3) for y in (-0.3, 0.3) for z in (0.0, 0.6)])


@pytest.fixture(scope="module")
def cube():
    v, f = box((0.6, 0.6, 0.6), (0.0, 0.0, 0.3))
    vol = tsdf_from_mesh(v, f, 0.02, 0.06)
    return v, f, vol, harris_response(vol, HarrisConfig())


def test_harris_finds_the_corners(cube):
    _, _, vol, resp = cube
    assert resp.shape == vol.shape and resp.dtype == np.float32
    kp = detect_keypoints(vol, resp, HarrisConfig(nms_radius=0.1), max_points=8)
    assert len(kp) == 8
    d = np.linalg.norm(kp[:, None] - CORNERS[None], axis=2)
    assert np.all(d.min(axis=1) < 0.07)  # each keypoint near a corner
    assert len(set(d.argmin(axis=1))) == 8  # one per corner
    # a flat face scores below a corner
    face = vol.world_to_index(np.array([[0.3, 0.0, 0.3]])).round().astype(int)[0]
    corner = vol.world_to_index(kp[:1]).round().astype(int)[0]
    assert resp[tuple(face)] < resp[tuple(corner)]


def test_refine_on_another_volume(cube):
    v, f, _, _ = cube
    shifted = v + np.array([0.04, 0.0, 0.0])
    vol2 = tsdf_from_mesh(shifted, f, 0.02, 0.06)
    resp2 = harris_response(vol2)
    start = CORNERS[:4] + np.array([0.01, 0.01, 0.0])
    out, score = refine_keypoints(vol2, resp2, start, radius=0.08)
    assert out.shape == start.shape and np.all(score > 0)
    assert np.all(np.linalg.norm(out - (CORNERS[:4] + [0.04, 0, 0]), axis=1) < 0.05)
    far, s0 = refine_keypoints(vol2, resp2, np.array([[5.0, 5.0, 5.0]]), radius=0.05)
    assert s0[0] == 0 and np.allclose(far, [[5.0, 5.0, 5.0]])


def test_object_keypoints_are_capped_and_topped_up(cube):
    v, _, vol, resp = cube
    cfg = HarrisConfig(max_object=5, min_object=12)
    pts = v[:4]  # four corners: a small "object"
    kp = object_keypoints(vol, resp, np.repeat(pts, 10, axis=0) + 1e-3, cfg)
    assert 4 <= len(kp) <= 12


def test_uniform_keypoints_cover_the_surface():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, (20000, 3)) * [2, 2, 0]
    kp = uniform_keypoints(pts, 0.1)
    assert 350 <= len(kp) <= 420  # one per 10 cm cell of a 2 m square
    from scipy.spatial import cKDTree

    d, _ = cKDTree(kp).query(pts)
    assert d.max() < 0.1 * np.sqrt(2)
    assert len(uniform_keypoints(pts, 0.1, max_points=50)) == 50
    np.testing.assert_array_equal(uniform_keypoints(pts, 0.1), uniform_keypoints(pts, 0.1))


def test_farthest_points_spread():
    pts = np.random.default_rng(1).uniform(size=(500, 3))
    sel = farthest_points(pts, 10)
    assert sel.shape == (10, 3)
    d = np.linalg.norm(sel[:, None] - sel[None], axis=2) + np.eye(10) * 9
    assert d.min() > 0.2


def test_a_cap_keeps_a_seeded_choice_of_rows():
    from rio3d.volumes.keypoints import capped_rows

    np.testing.assert_array_equal(capped_rows(5, None), np.arange(5))
    np.testing.assert_array_equal(capped_rows(5, 9), np.arange(5))
    rows = capped_rows(100, 30, seed=2)
    assert len(rows) == 30 and np.all(np.diff(rows) > 0) and rows.max() < 100
    np.testing.assert_array_equal(rows, capped_rows(100, 30, seed=2))
    pts = np.random.default_rng(0).uniform(0, 1, (4000, 3))
    every = uniform_keypoints(pts, 0.1)
    np.testing.assert_array_equal(uniform_keypoints(pts, 0.1, max_points=50),
                                  every[capped_rows(len(every), 50)])


def _uniform_reference(pts: np.ndarray, spacing: float) -> np.ndarray:
    """The plain definition: cells in lexicographic order, in each the point nearest the
    cell's centroid (the first one on a tie)."""
    cell = np.floor(pts / spacing).astype(np.int64)
    _, inv = np.unique(cell, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    out = []
    for c in range(inv.max() + 1):
        rows = np.flatnonzero(inv == c)
        cen = pts[rows].sum(axis=0) / len(rows)
        d = np.linalg.norm(pts[rows] - cen, axis=1)
        out.append(pts[rows[np.flatnonzero(d == d.min())[0]]])
    return np.array(out)


@pytest.mark.parametrize(("scale", "spacing"), [(0.01, 0.02), (1.0, 0.3), (1e6, 1e-9)])
def test_uniform_keypoints_equal_the_plain_definition(scale, spacing):
    """Ties (points on a lattice), an ordinary cloud, and an extent too wide for one integer
    key per cell (the other path)."""
    rng = np.random.default_rng(3)
    pts = (rng.integers(0, 6, (400, 3)) if scale == 0.01 else rng.normal(size=(400, 3))) * scale
    np.testing.assert_array_equal(uniform_keypoints(pts, spacing),
                                  _uniform_reference(pts, spacing))
