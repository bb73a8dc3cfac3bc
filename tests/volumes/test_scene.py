"""SceneGeometry: what it derives from a scan and caches."""

import numpy as np

from rio3d.descriptors.learned import LearnedDescriptor
from rio3d.models.networks import NetConfig, build_network
from rio3d.synth.primitives import box
from rio3d.volumes.scene import PATCH_VOXELS, VOLUME_MARGIN, SceneGeometry, patch_reach


def room():
    v, f = box((3.0, 0.6, 0.5), (0.0, 0.0, 0.25))
    v2, f2 = box((0.3, 0.3, 0.3), (1.2, 0.0, 0.65))
    return SceneGeometry(np.vstack([v, v2]), np.vstack([f, f2 + len(v)]))


def rio(evaluation):
    import torch

    cfg = NetConfig.for_method("rio")
    torch.manual_seed(0)
    return LearnedDescriptor(build_network(cfg).eval(), cfg, "rio", evaluation=evaluation)


def test_restricted_volumes_give_the_same_features():
    """Volumes built only around the described points give the features of the whole-scan
    volumes, per patch and dense, at a fraction of the volume."""
    whole = room()
    obj = whole.vertices[whole.vertices[:, 0] > 1.0]
    pts = obj[::7]
    for evaluation in ("dense", "patch"):
        d = rio(evaluation)
        part = room()
        part.restrict_volumes(obj)
        np.testing.assert_array_equal(d.compute(part, pts), d.compute(whole, pts))
        assert part.volume(0.01875).tsdf.size < 0.8 * whole.volume(0.01875).tsdf.size
    assert VOLUME_MARGIN >= 0.6 + 0.06  # half the largest patch, and the lattice snap


def test_volumes_near_the_points_give_the_same_features_for_less():
    """Restricted to the points' surroundings (the default), the volumes compute fewer
    voxels than over the points' box alone, and every learned network's features (dense,
    per patch, turned) at the points are those of the whole scan's volumes."""
    import torch

    from rio3d.descriptors.weights import LEARNED_METHODS
    from rio3d.models.networks import VOXEL_OF_SCALE

    whole = room()
    a = whole.vertices[whole.vertices[:, 0] < -1.2]
    b = whole.vertices[whole.vertices[:, 0] > 1.2]
    pts = np.concatenate([a[::5], b[::5]])
    for method in LEARNED_METHODS:
        cfg = NetConfig.for_method(method)
        for s in cfg.scales:  # every patch fits the reach of the grid it samples
            assert s <= PATCH_VOXELS * VOXEL_OF_SCALE[s] + 1e-9
            assert patch_reach(VOXEL_OF_SCALE[s]) >= s / 2 + 0.06
        torch.manual_seed(0)
        d = LearnedDescriptor(build_network(cfg).eval(), cfg, method)
        part = room()
        part.restrict_volumes(pts)
        np.testing.assert_array_equal(d.compute(part, pts), d.compute(whole, pts))
        for x, y in zip(d.compute_turned(part, pts[:9], [1, 2]),
                        d.compute_turned(whole, pts[:9], [1, 2]), strict=True):
            np.testing.assert_array_equal(x, y)
    boxed = room()
    boxed.restrict_volumes(pts, near=False)
    near = room()
    near.restrict_volumes(pts)
    for v in (0.01875, 0.0375):
        assert near.volume(v).shape == boxed.volume(v).shape
        assert (near.volume(v).weight > 0).sum() < 0.8 * (boxed.volume(v).weight > 0).sum()
    assert near.content_digest() != boxed.content_digest()


def test_near_points_add_up():
    """Points given again are covered; new points in the same box widen the surroundings
    and drop what was built; after a box-only call the volumes stay box-wide."""
    g = room()
    a = g.vertices[g.vertices[:, 0] < -1.2]
    b = g.vertices[g.vertices[:, 0] > 1.2]
    both = np.concatenate([a, b])
    g.restrict_volumes(both[::2])
    vol = g.volume(0.0375)
    g.restrict_volumes(both[::4])  # among the points given: kept
    assert g.volume(0.0375) is vol
    g.restrict_volumes(both[1::2])  # in the box, not among the points: built again
    wider = g.volume(0.0375)
    assert wider is not vol and wider.shape == vol.shape
    assert (wider.weight > 0).sum() >= (vol.weight > 0).sum()
    h = room()
    h.restrict_volumes(both, near=False)
    h.restrict_volumes(a)  # inside the box already built: nothing to do
    box_vol = h.volume(0.0375)
    h.restrict_volumes(a)
    assert h.volume(0.0375) is box_vol


def test_restricting_again_widens_and_drops_what_was_built():
    g = room()
    left = g.vertices[g.vertices[:, 0] < -1.0]
    right = g.vertices[g.vertices[:, 0] > 1.0]
    g.restrict_volumes(right)
    vol = g.volume(0.0375)
    rio("dense").compute(g, right[:5])
    assert any(k[0] == "dense-front" for k in g.volume_cache if isinstance(k, tuple))
    g.restrict_volumes(right[:10])  # covered: nothing changes
    assert g.volume(0.0375) is vol
    g.restrict_volumes(left)  # not covered: the region grows and the volumes go
    assert not any(isinstance(k, tuple) and k[0] in ("dense-front", "patches")
                   for k in g.volume_cache)
    wider = g.volume(0.0375)
    assert wider is not vol and wider.shape[0] > vol.shape[0]
    unrestricted = room()
    unrestricted.volume(0.0375)
    unrestricted.restrict_volumes(right)  # already whole: stays whole
    assert unrestricted.volume(0.0375).shape == room().volume(0.0375).shape


def test_colours_are_read_on_first_use_and_scaled_to_one():
    import pytest

    calls = []

    def source():
        calls.append(1)
        return np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255]], np.uint8)

    G = SceneGeometry(np.eye(3), colors=source)
    assert not calls
    np.testing.assert_allclose(G.colors[[0, 2]], [[1, 0, 0], [0, 0, 1]])
    # balanced by the grey world: every channel's mean is already 1/3 here
    np.testing.assert_allclose(G.colors_at(np.array([[0.9, 0.1, 0], [0, 0, 1.1]])),
                               [[1, 0, 0], [0, 0, 1]])
    G.colors_at(np.zeros((1, 3)))
    assert len(calls) == 1
    assert SceneGeometry(np.eye(3)).colors_at(np.zeros((1, 3))) is None
    assert SceneGeometry(np.eye(3)).cloud_colors() is None
    with pytest.raises(ValueError, match="2 colours for 3 vertices"):
        _ = SceneGeometry(np.eye(3), colors=np.ones((2, 3))).colors


def test_balanced_colours_undo_a_scans_exposure_and_white_balance():
    rng = np.random.default_rng(0)
    c = rng.uniform(0.1, 0.9, (50, 3))
    v = rng.normal(size=(50, 3))
    a = SceneGeometry(v, colors=c)
    b = SceneGeometry(v, colors=c * 0.7 * np.array([1.1, 0.95, 0.9]))
    np.testing.assert_allclose(a.colors_at(v), b.colors_at(v) * (a.colors.mean() /
                                                                 b.colors.mean()))
    from rio3d.pose.verify import colors_agree

    assert colors_agree(a.mean_colors(v, 0.0), b.mean_colors(v, 0.0), 3, 1.5).all()


def test_volumes_prepared_together_equal_those_built_one_at_a_time(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    together, alone = room(), room()
    together.prepare_volumes([0.01875, 0.0375, 0.0375])
    for v in (0.01875, 0.0375):
        a, b = together.volume(v), alone.volume(v)
        np.testing.assert_array_equal(a.tsdf, b.tsdf)
        np.testing.assert_array_equal(a.origin, b.origin)
    built = together.volume(0.0375)
    together.prepare_volumes([0.0375])  # nothing left to build: the same volume
    assert together.volume(0.0375) is built


def test_a_scan_turned_by_a_quarter_turn_has_its_patches_turned_features():
    """:meth:`SceneGeometry.turned` by a quarter turn gives, at the turned points, the
    features of the scan's own patches turned by one quarter turn (``compute_turned``, the
    exact turn of the patch grid), dense and per patch, to float rounding; the other quarter
    turn is far from it. So a turn of the scan and a turn of its patches agree in sign."""
    from rio3d.geometry.rotations import rotation_z

    G = room()
    rng = np.random.default_rng(0)
    pts = np.array([1.2, 0.0, 0.65]) + rng.uniform(-0.17, 0.17, (40, 3))
    T = G.turned(np.pi / 2)
    np.testing.assert_allclose(T.vertices, G.vertices @ rotation_z(np.pi / 2).T)
    np.testing.assert_array_equal(T.faces, G.faces)
    assert T.name != G.name and T.content_digest() != G.content_digest()
    for evaluation in ("dense", "patch"):
        d = rio(evaluation)
        a = d.compute(T, pts @ rotation_z(np.pi / 2).T)
        one, three = d.compute_turned(G, pts, [1, 3])
        assert np.abs(a - one).max() < 3e-4
        assert np.abs(a - three).max() > 10 * np.abs(a - one).max()


def test_a_turned_point_cloud_keeps_its_normals_turned_and_a_sequence_is_refused():
    import pytest

    from rio3d.geometry.rotations import rotation_z

    rng = np.random.default_rng(1)
    v = rng.normal(size=(200, 3))
    n = v / np.linalg.norm(v, axis=1, keepdims=True)
    G = SceneGeometry(v, normals=n)
    T = G.turned(0.4)
    np.testing.assert_allclose(T.vertex_normals(), n @ rotation_z(0.4).T)
    G.sequence = object()
    with pytest.raises(ValueError, match="sequence"):
        G.turned(0.4)


def test_the_part_at_an_objects_vertices_holds_its_own_surface_alone():
    """``part``: the vertices at the points and the faces among them, reindexed (a mesh), or
    the vertices with the whole scan's normals (a point cloud); made once; None where the
    points are not the scan's vertices."""
    v, f = box((3.0, 0.6, 0.5), (0.0, 0.0, 0.25))
    v2, f2 = box((0.3, 0.3, 0.3), (1.2, 0.0, 0.65))
    G = SceneGeometry(np.vstack([v, v2]), np.vstack([f, f2 + len(v)]))
    part = G.part(v2.astype(np.float32))  # (labels are float32)
    np.testing.assert_array_equal(part.vertices, v2)
    np.testing.assert_array_equal(part.faces, f2)
    assert G.part(v2) is G.part(v2)
    assert G.part(v2 + 0.01) is None
    cloud = SceneGeometry(G.vertices, normals=G.vertex_normals())
    cp = cloud.part(v2)
    assert cp.faces is None
    np.testing.assert_array_equal(cp.vertex_normals(), G.vertex_normals()[len(v):])
