"""--device names (rio3d.utils.device), and learned descriptors placed where they say."""

import numpy as np
import pytest
import torch

from rio3d.descriptors import make_descriptor
from rio3d.errors import UsageError
from rio3d.utils.device import device_of, resolve_device


def test_names_resolve():
    assert resolve_device("cpu") == torch.device("cpu")
    want = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == want
    with pytest.raises(UsageError, match="device must be one of"):
        resolve_device("tpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_is_refused_without_a_gpu():
    with pytest.raises(UsageError, match="--device cuda"):
        resolve_device("cuda")
    with pytest.raises(UsageError, match="--device cuda"):
        make_descriptor("rio", device="cuda")


def test_a_learned_descriptor_runs_where_it_was_put():
    """``auto`` on this machine's device gives the same features as the CPU where that is
    the CPU (and features of the same shape on a GPU)."""
    from rio3d.volumes.scene import SceneGeometry

    g = np.stack(np.meshgrid(*[np.arange(0, 0.6, 0.02)] * 2, indexing="ij"), -1).reshape(-1, 2)
    scene = SceneGeometry(np.c_[g, 0.1 * np.sin(4 * g[:, 0])])
    pts = scene.vertices[::97][:8]
    cpu = make_descriptor("rio", device="cpu")
    auto = make_descriptor("rio", device="auto")
    assert device_of(cpu.net).type == "cpu"
    assert device_of(auto.net) == resolve_device("auto")
    a, b = cpu.compute(scene, pts), auto.compute(SceneGeometry(scene.vertices), pts)
    assert a.shape == b.shape == (8, cpu.dim)
    if device_of(auto.net).type == "cpu":
        np.testing.assert_array_equal(a, b)
