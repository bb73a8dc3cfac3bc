import numpy as np
import pytest
import torch

from rio3d.descriptors.learned import LearnedDescriptor, load_checkpoint
from rio3d.descriptors.weights import shipped_weights
from rio3d.errors import RioError
from rio3d.models.networks import NetConfig, build_network
from rio3d.synth.primitives import box
from rio3d.volumes.scene import SceneGeometry
from tests.descriptors.test_dense import room, surface_points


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


def _needs_bf16():
    from rio3d.utils.device import cpu_has_bf16

    if not cpu_has_bf16():
        pytest.skip("this CPU has no bfloat16 arithmetic")


@pytest.mark.parametrize(("method", "evaluation"), [("rio", "dense"), ("rio", "patch"),
                                                    ("rio-static", "patch"),
                                                    ("3dmatch", "patch")])
def test_bf16_features_are_close_to_fp32(method, evaluation):
    """The shipped networks in bfloat16 give float32 unit features within a cosine of
    0.999 of the fp32 ones (the stated tolerance), and are cached under another key."""
    _needs_bf16()
    if shipped_weights(method) is None:
        pytest.skip(f"no shipped weights for {method}")
    scene = room()
    pts = surface_points(scene, 48)
    a = LearnedDescriptor.load(method, evaluation=evaluation)
    b = LearnedDescriptor.load(method, evaluation=evaluation, precision="bf16")
    assert b.precision == "bf16" and next(b.net.parameters()).dtype == torch.bfloat16
    fa, fb = a.compute(scene, pts), b.compute(scene, pts)
    assert fb.dtype == np.float32 and fb.shape == fa.shape
    np.testing.assert_allclose(np.linalg.norm(fb, axis=1), 1, atol=1e-2)
    cos = np.sum(fa * fb, axis=1) / np.linalg.norm(fb, axis=1)
    assert cos.min() > 0.999
    assert a.identity() != b.identity() and a.identity() == a.identity()[:7]
    # in bfloat16 a feature also depends a little on the batch it was computed in (oneDNN
    # picks other kernels for other batch sizes): the unturned features of a smaller batch
    turned = b.compute_turned(scene, pts[:8], [0, 2])
    assert np.sum(turned[0] * fb[:8], axis=1).min() > 0.99


def test_bf16_same_result_for_one_and_two_threads():
    _needs_bf16()
    scene = room()
    pts = surface_points(scene, 48, seed=1)
    before = torch.get_num_threads()
    try:
        out = []
        for n in (1, 2):
            torch.set_num_threads(n)
            for ev in ("dense", "patch"):
                d = LearnedDescriptor.load("rio", evaluation=ev, precision="bf16")
                out.append(d.compute(scene, pts))
    finally:
        torch.set_num_threads(before)
    np.testing.assert_array_equal(out[0], out[2])
    np.testing.assert_array_equal(out[1], out[3])


def test_bf16_is_refused_without_bfloat16_arithmetic(monkeypatch):
    from rio3d.errors import UsageError
    from rio3d.utils import device

    monkeypatch.setattr(device, "cpu_has_bf16", lambda: False)
    with pytest.raises(UsageError, match="bfloat16"):
        LearnedDescriptor.load("rio", precision="bf16")
    with pytest.raises(UsageError, match="precision"):
        LearnedDescriptor.load("rio", precision="fp16")
