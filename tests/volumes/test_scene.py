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
