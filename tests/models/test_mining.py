"""Mining keypoint pairs on moved objects: the one miner of training and Table 2."""

import numpy as np

from rio3d.dataset.root import Dataset
from rio3d.geometry.rotations import yaw_rad
from rio3d.geometry.transforms import apply_transform
from rio3d.models.mining import moved_object_pairs
from rio3d.volumes.keypoints import HarrisConfig, harris_response
from rio3d.volumes.scene import SceneGeometry


def test_moved_object_pairs_follow_the_ground_truth(tiny_dataset):
    ds = Dataset(tiny_dataset)
    scene, rescan = next((s, r) for s, r in ds.pairs() if r.rigid)
    G0 = SceneGeometry.from_scan(ds.scan(scene.reference))
    G1 = SceneGeometry.from_scan(ds.scan(rescan.scan_id))
    h = HarrisConfig(nms_radius=0.05, max_object=20, min_object=10)
    v0, v1 = G0.keypoint_volume(), G1.keypoint_volume()
    r0, r1 = harris_response(v0, h), harris_response(v1, h)
    labels = ds.scan(scene.reference).labels
    A, P, T = moved_object_pairs(v0, r0, v1, r1, labels, rescan, h, 20, 0.05)
    assert len(A) == len(P) == len(T) > 0
    # each pair's turn is its object's ground-truth turn about the vertical
    turns = {round(yaw_rad(e.transform[:3, :3]), 6) for e in rescan.rigid}
    assert {round(float(t), 6) for t in T} <= turns
    # every anchor lies on a moved object, every positive near its carried anchor
    carried = np.concatenate([apply_transform(e.transform, A) for e in rescan.rigid])
    d = np.linalg.norm(carried.reshape(len(rescan.rigid), len(A), 3) - P[None], axis=2)
    assert np.all(d.min(axis=0) <= 0.05 + v1.voxel_size * np.sqrt(3))
    # the shift filter keeps a subset, each within the bound
    A2, P2, _ = moved_object_pairs(v0, r0, v1, r1, labels, rescan, h, 20, 0.05,
                                   max_shift=0.03)
    assert len(A2) == len(P2) <= len(A)
    # no moved object: nothing to mine
    empty = type(rescan)(rescan.scan_id, rescan.transform, [], [], [])
    A3, P3, T3 = moved_object_pairs(v0, r0, v1, r1, labels, empty, h, 20, 0.05)
    assert A3.shape == (0, 3) and P3.shape == (0, 3) and T3.shape == (0,)


def test_near_points_lie_in_the_near_band():
    from rio3d.models.mining import NEAR_NEGATIVES, near_points

    rng = np.random.default_rng(0)
    cand = rng.uniform(0, 3, (4000, 3))
    centres = rng.uniform(0.5, 2.5, (50, 3))
    got = near_points(cand, centres, np.random.default_rng(1))
    d = np.linalg.norm(got - centres, axis=1)
    assert np.all((d >= NEAR_NEGATIVES[0]) & (d <= NEAR_NEGATIVES[1]))
    assert all(any(np.array_equal(g, c) for c in cand) for g in got[:5])  # candidates only
    # the same seed, the same draws
    np.testing.assert_array_equal(got, near_points(cand, centres, np.random.default_rng(1)))
    # nothing in the band: the nearest candidate beyond its inner radius
    far = np.array([[0.0, 0, 0], [0.05, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    np.testing.assert_array_equal(near_points(far, np.zeros((1, 3)),
                                              np.random.default_rng(0)), [[2.0, 0, 0]])


def test_uniform_object_pairs_are_the_pipelines_true_matches(tiny_dataset):
    from scipy.spatial import cKDTree

    from rio3d.models.mining import uniform_object_pairs
    from rio3d.volumes.keypoints import uniform_keypoints

    ds = Dataset(tiny_dataset)
    scene, rescan = next((s, r) for s, r in ds.pairs() if r.rigid)
    G1 = SceneGeometry.from_scan(ds.scan(rescan.scan_id))
    labels = ds.scan(scene.reference).labels
    target = uniform_keypoints(G1.vertices, 0.05)
    A, P, T = uniform_object_pairs(labels, rescan, target, 15, 0.06,
                                   np.random.default_rng(0))
    assert len(A) == len(P) == len(T) > 0
    assert len(A) <= 15 * len(rescan.rigid)
    tree = cKDTree(target)
    for e in rescan.rigid:  # one object at a time
        one = type(rescan)(rescan.scan_id, rescan.transform, [e], [], [])
        a, p, t = uniform_object_pairs(labels, one, target, 15, 0.06,
                                       np.random.default_rng(0))
        assert len(a) <= 15
        np.testing.assert_allclose(t, yaw_rad(e.transform[:3, :3]))
        # each anchor is a keypoint of the object on the 4 cm grid...
        grid = uniform_keypoints(labels.instance_points(e.instance_reference).astype(float),
                                 0.04)
        assert all((np.abs(grid - x).sum(1) == 0).any() for x in a)
        # ...and its positive the rescan keypoint nearest where the ground truth carries
        # it, within the radius
        d, j = tree.query(apply_transform(e.transform, a))
        np.testing.assert_array_equal(target[j], p)
        assert len(d) == 0 or d.max() <= 0.06
    # the same draws for the same seed, none without keypoints in the rescan
    A2, P2, T2 = uniform_object_pairs(labels, rescan, target, 15, 0.06,
                                      np.random.default_rng(0))
    np.testing.assert_array_equal(A, A2)
    np.testing.assert_array_equal(P, P2)
    np.testing.assert_array_equal(T, T2)
    A3, _, _ = uniform_object_pairs(labels, rescan, np.zeros((0, 3)), 15, 0.06,
                                    np.random.default_rng(0))
    assert A3.shape == (0, 3)


def test_pair_settings_are_validated_and_match_the_pipelines_keypoints():
    import pytest

    from rio3d.errors import UsageError
    from rio3d.models.mining import PairConfig
    from rio3d.pose.config import KeypointConfig

    kc = KeypointConfig()
    assert PairConfig().uniform_spacing == (kc.source_spacing, kc.target_spacing)
    with pytest.raises(UsageError, match="dynamic_keypoints"):
        PairConfig(dynamic_keypoints="sift")
    with pytest.raises(UsageError, match="uniform_spacing"):
        PairConfig(uniform_spacing=(0.04, 0.0))


def test_lattice_patches_are_the_patches_at_the_lattice_points(tiny_dataset):
    from rio3d.models.mining import PairConfig, _patches
    from rio3d.volumes.patches import lattice_points

    ds = Dataset(tiny_dataset)
    G = SceneGeometry.from_scan(ds.scan(ds.scenes[0].reference))
    vols = {v: G.volume(v) for v in (0.01875, 0.0375)}
    pts = G.vertices[:: max(1, len(G.vertices) // 20)][:20].astype(np.float64)
    on = _patches(vols, PairConfig(lattice=True), pts)
    off = _patches(vols, PairConfig(), lattice_points(pts))
    assert on.keys() == off.keys()
    for k in on:
        np.testing.assert_array_equal(on[k], off[k])
    plain = _patches(vols, PairConfig(), pts)
    assert any(not np.array_equal(on[k], plain[k]) for k in on)


def test_object_anchors_hold_the_objects_own_surface_alone(tiny_dataset):
    """``anchor_context="object"``: each anchor patch comes from the volumes of its own
    object alone, so it equals the patch of that object's part (and not the scene's, which
    also holds what lay around it); the cache key keeps its former form for the default."""
    import pytest

    from rio3d.errors import UsageError
    from rio3d.models.mining import PairConfig, _patches, dynamic_pairs, object_patches

    ds = Dataset(tiny_dataset)
    scene = ds.scenes[0]
    rescan = next(r for r in scene.scans if r.rigid)
    cfg = PairConfig(dynamic_keypoints="uniform", near_negatives=False, lattice=True)
    obj = PairConfig(dynamic_keypoints="uniform", near_negatives=False, lattice=True,
                     anchor_context="object")
    a_scene, pos_scene, _, places = dynamic_pairs(ds, scene, rescan, cfg, {}, None,
                                                  np.random.default_rng(0))
    a_obj, pos_obj, _, places2 = dynamic_pairs(ds, scene, rescan, obj, {}, None,
                                               np.random.default_rng(0))
    np.testing.assert_array_equal(places["anchor"], places2["anchor"])
    for k in a_scene:
        np.testing.assert_array_equal(pos_scene[k], pos_obj[k])  # the rescan as scanned
    assert any(not np.array_equal(a_scene[k], a_obj[k]) for k in a_scene)
    labels = ds.scan(scene.reference).labels
    G = SceneGeometry.from_scan(ds.scan(scene.reference))
    inst = rescan.rigid[0].instance_reference
    part = G.part(labels.instance_points(inst))
    pts = places["anchor"].astype(np.float64)[:5]
    alone = _patches({v: part.volume(v) for v in (0.01875, 0.0375)}, obj, pts)
    got = object_patches(G, labels, pts, obj)
    for k in got:
        np.testing.assert_array_equal(got[k], alone[k])
    assert "anchor_context" not in cfg.key() and obj.key()["anchor_context"] == "object"
    with pytest.raises(UsageError, match="anchor_context"):
        PairConfig(anchor_context="room")
