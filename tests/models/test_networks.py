import pytest
import torch

from rio3d.models.networks import (
    CPU_WIDTHS,
    PAPER_WIDTHS,
    InvertTSDF,
    NetConfig,
    build_network,
    front_conv3d,
    pair_maxima,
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


@pytest.mark.parametrize("step", [1, 2])
def test_front_over_a_block_equals_the_patch_network(step):
    """The front run over a block gives, at each patch's cells, what the patch network's
    layers before the second convolution stage give for that patch alone, and the back
    finishes the encoder."""
    torch.manual_seed(0)
    enc = build_network(NetConfig.for_method("rio")).encoders[0].eval()
    block = torch.rand(1, 1, 40, 38, 36) * 2 - 1
    out = enc.front(block, step)
    for s in [(0, 0, 0), (2, 4, 2), (step * 3, step, 0)]:
        patch = block[:, :, s[0]:s[0] + 32, s[1]:s[1] + 32, s[2]:s[2] + 32]
        want = enc.body[:enc.FRONT](patch)
        j = [x // step for x in s]
        sp = 4 // step
        got = out[:, :, j[0]:j[0] + 6 * sp:sp, j[1]:j[1] + 6 * sp:sp, j[2]:j[2] + 6 * sp:sp]
        assert got.shape == want.shape == (1, enc.front_channels, enc.front_side,
                                           enc.front_side, enc.front_side)
        torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(enc.back(got), enc(patch[:, 0]), atol=1e-5, rtol=1e-5)


def test_front_needs_the_stem_and_a_valid_step():
    paper = build_network(NetConfig.for_method("rio", paper=True)).encoders[0]
    assert not paper.supports_dense
    with pytest.raises(ValueError, match="stem"):
        paper.front(torch.zeros(1, 1, 40, 40, 40), 2)
    cpu = build_network(NetConfig.for_method("rio")).encoders[0]
    with pytest.raises(ValueError, match="step"):
        cpu.front(torch.zeros(1, 1, 40, 40, 40), 3)


@pytest.mark.parametrize("stride, dilation", [(1, 1), (2, 1), (1, 2)])
def test_front_conv3d_is_the_convolution_whatever_the_batch(stride, dilation):
    """One block alone gives the values it gets within a batch of several (oneDNN's kernel
    either way), and both are F.conv3d's up to float rounding; float64 takes F.conv3d."""
    g = torch.Generator().manual_seed(0)
    x = (torch.rand(3, 8, 20, 21, 22, generator=g) * 2 - 1).contiguous(
        memory_format=torch.channels_last_3d)
    w = (torch.rand(8, 8, 3, 3, 3, generator=g) - 0.5).contiguous(
        memory_format=torch.channels_last_3d)
    b = torch.rand(8, generator=g)
    with torch.inference_mode():
        alone = front_conv3d(x[1:2], w, b, stride, dilation)
        batch = front_conv3d(x, w, b, stride, dilation)
        want = torch.nn.functional.conv3d(x, w, b, stride=stride, dilation=dilation)
        assert alone.shape == (1, *want.shape[1:])
        torch.testing.assert_close(batch, want, atol=1e-5, rtol=1e-5)
        if torch.backends.mkldnn.is_available():
            assert torch.equal(alone[0], batch[1])
        wide = front_conv3d(x.double(), w.double(), b.double(), stride, dilation)
        torch.testing.assert_close(wide, torch.nn.functional.conv3d(
            x.double(), w.double(), b.double(), stride=stride, dilation=dilation))


@pytest.mark.parametrize("gap", [1, 2])
def test_pair_maxima_is_the_stride_one_pooling(gap):
    """Three shifted maxima equal the stride-1 pooling over pairs at the gap, to the bit, in
    the channels-last layout of the front and in the default one."""
    g = torch.Generator().manual_seed(0)
    x = torch.rand(2, 8, 9, 10, 11, generator=g) * 2 - 1
    for t in (x, x.contiguous(memory_format=torch.channels_last_3d)):
        want = torch.nn.functional.max_pool3d(t, 2, stride=1, dilation=gap)
        got = pair_maxima(t, gap)
        assert got.shape == want.shape == (2, 8, 9 - gap, 10 - gap, 11 - gap)
        assert torch.equal(got, want)
