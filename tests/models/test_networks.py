import pytest
import torch

from rio3d.models.networks import (
    CPU_WIDTHS,
    PAPER_WIDTHS,
    InvertTSDF,
    NetConfig,
    build_network,
)

METHODS = ("rio", "rio-60", "rio-120", "3dmatch")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("paper", [False, True])
def test_shapes(method, paper):
    cfg = NetConfig.for_method(method, paper)
    assert cfg.widths == (PAPER_WIDTHS if paper else CPU_WIDTHS)
    net = build_network(cfg).eval()
    R = cfg.resolution
    x = [torch.rand(2, R, R, R) * 2 - 1 for _ in cfg.scales]
    with torch.no_grad():
        y = net(*x)
    assert y.shape == (2, 512)
    torch.testing.assert_close(y.norm(dim=1), torch.ones(2))


def test_wrong_number_of_scales():
    net = build_network(NetConfig.for_method("rio"))
    with pytest.raises(ValueError):
        net(torch.zeros(1, 32, 32, 32))
    with pytest.raises(ValueError):
        NetConfig.for_method("pointnet")


def test_first_layer_inverts_the_tsdf():
    t = torch.tensor([-1.0, -0.5, 0.0, 0.5, 1.0])
    torch.testing.assert_close(InvertTSDF()(t), torch.tensor([0.0, 0.5, 1.0, 0.5, 0.0]))


def test_gradients_reach_every_layer_and_freezing_stops_them():
    net = build_network(NetConfig.for_method("rio"))
    x = [torch.rand(4, 32, 32, 32) * 2 - 1 for _ in range(2)]
    net(*x).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in net.parameters())
    net.zero_grad()
    net.freeze_encoders(True)
    net(*x).pow(2).sum().backward()
    assert all(p.grad is None for p in net.encoders.parameters())
    assert all(p.grad is not None for p in net.head.parameters())
    net.freeze_encoders(False)
    assert all(p.requires_grad for p in net.parameters())


def test_scales_do_not_share_weights():
    net = build_network(NetConfig.for_method("rio"))
    a, b = net.encoders
    assert a.body[1].weight.data_ptr() != b.body[1].weight.data_ptr()
