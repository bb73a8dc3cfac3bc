"""The re-localizer: re-ranking of RANSAC hypotheses, and a target index that carries its own
geometry."""

import numpy as np

from rio3d.descriptors import make_descriptor
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.relocalize import Relocalizer
from rio3d.volumes.scene import SceneGeometry


def grid_cloud(lo, hi, step=0.02):
    axes = [np.arange(a, b + 1e-9, step) for a, b in zip(lo, hi, strict=True)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g


def test_reranking_prefers_the_pose_that_puts_the_object_on_the_surface():
    """Two hypotheses: the first (more RANSAC inliers) puts the object where the rescan is
    empty, the second onto the rescan's copy of it; re-ranking picks the second."""
    obj = grid_cloud((0, 0, 0), (0.4, 0.3, 0.02))
    right = make_transform(rotation_z(0.3), [2.0, 1.0, 0.0])
    wrong = make_transform(rotation_z(1.2), [-3.0, 0.5, 0.0])
    rescan = SceneGeometry(np.concatenate([apply_transform(right, obj),
                                           grid_cloud((5, 5, 0), (6, 6, 0.02))]))
    n = 50
    cands = [(wrong, np.ones(n, bool)), (right, np.arange(n) < 10)]
    T, mask = Relocalizer._best_on_surface(rescan, obj, cands, 0.03)
    np.testing.assert_array_equal(T, right)
    assert mask.sum() == 10


def test_localize_refines_against_the_index_it_is_given():
    """Index two rescans; localizing in the first uses the first's geometry, whatever was
    indexed last (the relocalizer keeps no per-target state)."""
    obj = grid_cloud((0, 0, 0), (0.3, 0.3, 0.3), 0.03)
    obj = obj[(obj == 0).any(1) | (np.isclose(obj, 0.3)).any(1)]  # the surface of a cube
    ref = SceneGeometry(np.concatenate([obj, grid_cloud((-1, -1, -0.05), (1.5, 1.5, -0.03),
                                                        0.03)]))
    T1 = make_transform(rotation_z(0.4), [0.2, 0.1, 0.0])
    res1 = SceneGeometry(apply_transform(T1, ref.vertices))
    res2 = SceneGeometry(apply_transform(make_transform(translation=[3.0, 0, 0]),
                                         ref.vertices))
    reloc = Relocalizer(make_descriptor("fpfh"))
    idx1 = reloc.index_target(res1)
    reloc.index_target(res2)
    assert idx1.geometry is res1
    pose = reloc.localize(ref, obj, idx1, instance=1)
    c = obj.mean(0, keepdims=True)
    assert np.linalg.norm(apply_transform(pose.transform, c) - apply_transform(T1, c)) < 0.05
    assert pose.coarse_transform is not None and pose.correspondences is not None
    src, tgt = pose.correspondences
    assert len(src) == len(tgt) == pose.matches


def test_modes_are_validated_with_the_setting_named():
    import pytest

    from rio3d.errors import UsageError
    from rio3d.pose.ransac import RansacConfig
    from rio3d.pose.relocalize import KeypointConfig, RelocalizerConfig
    from rio3d.volumes.scene import GeometryConfig

    with pytest.raises(UsageError, match=r"KeypointConfig\.method"):
        KeypointConfig(method="sift")
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.refine"):
        RelocalizerConfig(refine="gicp")
    with pytest.raises(UsageError, match=r"GeometryConfig\.tsdf_source"):
        GeometryConfig(tsdf_source="lidar")
    with pytest.raises(UsageError, match=r"RansacConfig\.dof"):
        RansacConfig(dof=5)
    with pytest.raises(UsageError, match=r"RelocalizerConfig\.candidates"):
        RelocalizerConfig(ransac=RansacConfig(candidates=5))
    cfg = RelocalizerConfig()
    cfg.refine = "nope"  # changed after it was made: the re-localizer checks it
    with pytest.raises(UsageError, match="refine"):
        Relocalizer(make_descriptor("fpfh"), cfg)
