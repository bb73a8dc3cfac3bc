"""SceneGeometry: what it derives from a scan and caches."""

import numpy as np

from rio3d.descriptors.learned import LearnedDescriptor
from rio3d.models.networks import NetConfig, build_network
from rio3d.synth.primitives import box
from rio3d.volumes.scene import VOLUME_MARGIN, SceneGeometry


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
