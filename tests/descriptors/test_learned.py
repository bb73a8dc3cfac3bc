import numpy as np
import pytest
import torch

from rio3d.descriptors.learned import LearnedDescriptor, load_checkpoint
from rio3d.descriptors.weights import shipped_weights
from rio3d.errors import RioError
from rio3d.models.networks import NetConfig, build_network
from rio3d.synth.primitives import box
from rio3d.volumes.scene import SceneGeometry


def save_random(tmp_path, method):
    from dataclasses import asdict

    cfg = NetConfig.for_method(method)
    torch.manual_seed(0)
    net = build_network(cfg)
    path = tmp_path / f"{method}.pt"
    torch.save({"config": asdict(cfg), "state_dict": net.state_dict()}, path)
    return path


@pytest.mark.parametrize("method", ["rio", "rio-60", "3dmatch"])
def test_compute_in_batches(tmp_path, method):
    v, f = box((1.0, 0.8, 0.6), (0.0, 0.0, 0.3))
    scene = SceneGeometry(v, f)
    desc = LearnedDescriptor.load(method, save_random(tmp_path, method), batch_size=4)
    pts = np.array([[0.5, 0.0, 0.3], [0.0, 0.4, 0.3], [0.0, 0.0, 0.6], [0.5, 0.4, 0.6],
                    [-0.5, -0.4, 0.0], [0.1, 0.1, 0.6]])
    feats = desc.compute(scene, pts)
    assert feats.shape == (6, 512) and feats.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(feats, axis=1), 1, atol=1e-5)
    # batching does not change the result
    one = LearnedDescriptor(desc.net, desc.config, method, batch_size=64).compute(scene, pts)
    np.testing.assert_allclose(feats, one, atol=1e-5)


def test_bad_checkpoints(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(RioError, match=r"junk\.pt"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(RioError, match="not a rio3d checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(ValueError):
        LearnedDescriptor.load("pointnet")


@pytest.mark.parametrize("method", ["rio", "3dmatch"])
def test_shipped_models_load(method):
    path = shipped_weights(method)
    if path is None:
        pytest.skip(f"no shipped weights for {method}")
    desc = LearnedDescriptor.load(method)
    assert desc.dim == 512 and path.stat().st_size < 10 * 2 ** 20


def test_auto_evaluation_follows_how_the_weights_were_trained(tmp_path):
    from rio3d.descriptors.learned import evaluation_for
    from rio3d.errors import UsageError

    assert evaluation_for("auto", {"lattice": True}) == "dense"
    assert evaluation_for("auto", {"lattice": False}) == "patch"
    assert evaluation_for("auto", None) == "patch"  # weights without the record
    assert evaluation_for("patch", {"lattice": True}) == "patch"  # asked for: kept
    assert evaluation_for("dense", None) == "dense"
    with pytest.raises(UsageError, match="mode"):
        evaluation_for("fast", None)
    plain = save_random(tmp_path, "rio")
    ck = torch.load(plain, weights_only=True)
    ck["meta"] = {"lattice": True}
    lattice = tmp_path / "lattice.pt"
    torch.save(ck, lattice)
    assert not LearnedDescriptor.load("rio", plain).dense
    assert LearnedDescriptor.load("rio", lattice).dense
    assert not LearnedDescriptor.load("rio", lattice, evaluation="patch").dense
    # 3dmatch has no dense form: per patch whatever its weights say
    ck3 = torch.load(save_random(tmp_path, "3dmatch"), weights_only=True)
    ck3["meta"] = {"lattice": True}
    torch.save(ck3, tmp_path / "3dm.pt")
    assert not LearnedDescriptor.load("3dmatch", tmp_path / "3dm.pt").dense
    with pytest.raises(UsageError):
        LearnedDescriptor(build_network(NetConfig.for_method("rio")),
                          NetConfig.for_method("rio"), evaluation="auto")


@pytest.mark.parametrize("evaluation", ["patch", "dense"])
def test_turned_features_are_those_of_turned_patches(tmp_path, evaluation):
    from rio3d.geometry.rotations import rotation_z
    from rio3d.volumes.patches import lattice_points

    # an asymmetric scene, so that a turn changes the patches
    v1, f1 = box((1.0, 0.4, 0.6), (0.0, 0.0, 0.3))
    v2, f2 = box((0.2, 0.8, 0.3), (0.5, 0.3, 0.15))
    scene = SceneGeometry(np.concatenate([v1, v2]), np.concatenate([f1, f2 + len(v1)]))
    desc = LearnedDescriptor.load("rio", save_random(tmp_path, "rio"), batch_size=4,
                                  evaluation=evaluation)
    pts = np.array([[0.5, 0.0, 0.3], [0.0, 0.2, 0.6], [0.45, 0.6, 0.2], [-0.3, -0.2, 0.6]])
    at = lattice_points(pts) if desc.dense else pts
    plain = desc.compute(scene, pts)
    turned = desc.compute_turned(scene, pts, [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(turned[0], plain)
    np.testing.assert_array_equal(turned[4], plain)
    for q in (1, 2, 3):
        got = turned[q]
        # the same as patches sampled along axes turned by -90 q degrees (trilinear)
        R = np.repeat(rotation_z(q * np.pi / 2).T[None], len(pts), 0)
        with torch.inference_mode():
            want = desc.net(*[s(at, R) for s in desc.samplers(scene)]).numpy()
        # (a random network's features vary little: compare with what a turn changes)
        assert np.abs(got - want).max() < 0.05 * np.abs(got - plain).max()
        # one turn alone gives the same features as several together
        np.testing.assert_array_equal(desc.compute_turned(scene, pts, [q])[0], got)
