"""FPFH and SHOT: shapes, rotation invariance, and matching a transformed copy."""

import numpy as np
import pytest

from rio3d.descriptors import FPFH, SHOT, make_descriptor
from rio3d.geometry.rotations import random_rotation
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.matching import match_features
from rio3d.synth.furniture import make_model
from rio3d.volumes.scene import SceneGeometry


def scene_of(models_and_offsets, T=None):
    T = np.eye(4) if T is None else T
    vs, fs, off = [], [], 0
    for fam, seed, t in models_and_offsets:
        v, f, _ = make_model(fam, seed).geometry()
        vs.append(v + t)
        fs.append(f + off)
        off += len(v)
    from rio3d.volumes.tsdf import sample_mesh_surface

    v, f = np.concatenate(vs), np.concatenate(fs)
    pts, nrm = sample_mesh_surface(v, f, 0.01)
    return SceneGeometry(apply_transform(T, pts), None, nrm @ T[:3, :3].T)


@pytest.fixture(scope="module")
def pair():
    layout = [("chair", 1, [0, 0, 0]), ("table_rect", 2, [1.2, 0, 0]), ("box_item", 3,
                                                                      [0, 1.0, 0])]
    T = make_transform(random_rotation(np.random.default_rng(0)), [0.5, -1.0, 2.0])
    return scene_of(layout), scene_of(layout, T), T


@pytest.mark.parametrize("desc", [FPFH(), SHOT()])
def test_shapes_and_finite(pair, desc):
    a, _, _ = pair
    kp = a.cloud()[0][::50]
    f = desc.compute(a, kp)
    assert f.shape == (len(kp), desc.dim) and f.dtype == np.float32
    assert np.all(np.isfinite(f))
    none = desc.compute(a, np.zeros((0, 3)))  # a rescan with nothing to match
    assert none.shape == (0, desc.dim) and none.dtype == np.float32
    with pytest.raises(ValueError):
        desc.compute(a, np.zeros((3, 2)))


def test_shot_is_rotation_invariant(pair):
    a, b, T = pair
    kp = a.cloud()[0][::40]
    fa = SHOT().compute(a, kp)
    fb = SHOT().compute(b, apply_transform(T, kp))
    sim = np.sum(fa * fb, axis=1)
    assert np.median(sim) > 0.9
    assert np.allclose(np.linalg.norm(fa[np.linalg.norm(fa, axis=1) > 0], axis=1), 1, atol=1e-5)


@pytest.mark.parametrize("name", ["fpfh", "shot"])
def test_corresponding_points_match(pair, name):
    a, b, T = pair
    desc = make_descriptor(name)
    kp = a.cloud()[0][::30]
    fa = desc.compute(a, kp)
    fb = desc.compute(b, apply_transform(T, kp))
    si, ti, _ = match_features(fa, fb, k=5)
    hit = np.zeros(len(kp), bool)
    hit[si[si == ti]] = True
    assert hit.mean() > 0.3  # the true partner among the 5 nearest for many keypoints


@pytest.mark.parametrize("cls", [FPFH, SHOT])
def test_a_descriptor_on_a_cloud_of_its_own(pair, cls):
    """With ``voxel``, the features are those of the scan's vertices down-sampled at it (a
    keypoint's FPFH is its nearest point's there), not those of the scan's cloud, and their
    cache key says so; a voxel of 0 is refused."""
    from scipy.spatial import cKDTree

    from rio3d.descriptors.fpfh import fpfh_features
    from rio3d.errors import UsageError
    from rio3d.volumes.scene import voxel_down

    a, _, _ = pair
    kp = a.cloud()[0][::50]
    own = cls(voxel=0.04)
    pts, nrm = voxel_down(a.vertices, a.vertex_normals(), 0.04)
    assert len(pts) < 0.6 * len(a.cloud()[0])
    got = own.compute(a, kp)
    if cls is FPFH:
        want = fpfh_features(pts, nrm, own.radius, own.max_nn)[cKDTree(pts).query(kp)[1]]
    else:
        want = SHOT().describe(pts, nrm, kp)
    assert got.shape == (len(kp), own.dim) and np.abs(want).max() > 0
    np.testing.assert_allclose(got, want, atol=1e-4)
    np.testing.assert_array_equal(own.compute(a, kp), got)  # the cloud kept on the scene
    assert np.abs(got - cls().compute(a, kp)).max() > 0.1
    assert own.identity() != cls().identity() == cls(voxel=None).identity()
    with pytest.raises(UsageError, match=rf"{cls.__name__}\.voxel"):
        cls(voxel=0.0)


def test_unknown_descriptor():
    with pytest.raises(ValueError):
        make_descriptor("sift")


def test_fpfh_on_the_support_equals_the_whole_cloud():
    # a few objects far apart: features of one object are computed on its surroundings only
    layout = [("chair", 1, [0, 0, 0]), ("table_rect", 2, [3.0, 0, 0]),
              ("box_item", 3, [0, 3.0, 0]), ("sofa", 4, [3.0, 3.0, 0])]
    scene = scene_of(layout)
    cpts, _ = scene.cloud()
    pts = cpts[np.linalg.norm(cpts[:, :2], axis=1) < 0.4][::7]
    fp = FPFH()
    part = fp.compute(scene, pts)
    assert fp._cache_key not in scene.cache  # the whole cloud was not needed
    nearest = scene.cloud_tree().query(pts)[1]
    whole = fp.cloud_features(scene)[1][nearest]  # now cached: later calls use it
    assert np.abs(whole).max() > 1
    np.testing.assert_allclose(part, whole, atol=1e-3)
    np.testing.assert_allclose(fp.compute(scene, pts), whole)


def test_the_fpfh_support_is_every_point_within_the_distance():
    from scipy.spatial.distance import cdist

    from rio3d.descriptors.fpfh import support_of

    pts = np.random.default_rng(3).uniform(0, 2, (3000, 3))
    rows = np.array([5, 17, 17, 900])
    near = np.flatnonzero(cdist(pts, pts[rows]).min(axis=1) <= 0.3)
    np.testing.assert_array_equal(support_of(pts, rows, 0.3), near)


def test_fpfh_features_equal_open3d_legacy_implementation():
    """The tensor implementation gives the features of Open3D's older one (a cloud with no
    two neighbours at one distance), and none for an empty cloud."""
    import open3d as o3d

    from rio3d.descriptors.fpfh import fpfh_features

    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 1, (1500, 3))
    nrm = rng.normal(size=(1500, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc.normals = o3d.utility.Vector3dVector(nrm)
    legacy = np.asarray(o3d.pipelines.registration.compute_fpfh_feature(
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=0.15, max_nn=30)).data).T
    got = fpfh_features(pts, nrm, 0.15, 30)
    assert got.shape == (1500, 33) and got.dtype == np.float32
    assert np.abs(legacy).max() > 1
    np.testing.assert_allclose(got, legacy, atol=1e-3)
    assert fpfh_features(np.zeros((0, 3)), np.zeros((0, 3)), 0.15).shape == (0, 33)
