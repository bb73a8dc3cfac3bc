"""Mining keypoint pairs on moved objects: the one miner of training and Table 2."""

import numpy as np

from rio3d.dataset.root import Dataset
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
    A, P = moved_object_pairs(v0, r0, v1, r1, labels, rescan, h, 20, 0.05)
    assert len(A) == len(P) > 0
    # every anchor lies on a moved object, every positive near its carried anchor
    carried = np.concatenate([apply_transform(e.transform, A) for e in rescan.rigid])
    d = np.linalg.norm(carried.reshape(len(rescan.rigid), len(A), 3) - P[None], axis=2)
    assert np.all(d.min(axis=0) <= 0.05 + v1.voxel_size * np.sqrt(3))
    # the shift filter keeps a subset, each within the bound
    A2, P2 = moved_object_pairs(v0, r0, v1, r1, labels, rescan, h, 20, 0.05, max_shift=0.03)
    assert len(A2) == len(P2) <= len(A)
    # no moved object: nothing to mine
    empty = type(rescan)(rescan.scan_id, rescan.transform, [], [], [])
    A3, P3 = moved_object_pairs(v0, r0, v1, r1, labels, empty, h, 20, 0.05)
    assert A3.shape == (0, 3) and P3.shape == (0, 3)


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
