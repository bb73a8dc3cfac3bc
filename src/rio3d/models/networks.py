"""The correspondence networks on TSDF patches (paper, section 4.2).

- :class:`SingleScaleEncoder` (SSE): unpadded 3D convolutions and two max-pooling stages
  that reduce a patch to a vector; its first layer maps the TSDF to ``1 - |TSDF|``, which is
  largest on the surface.
- :class:`MultiScaleNet` (RIO): two SSEs without weight sharing, one per patch scale (0.6 m
  and 1.2 m), whose outputs are concatenated and fed to the multi-scale encoder (MSE), fully
  connected layers ending in the 512-dimensional descriptor (L2-normalised).
- :class:`SingleScaleNet`: one SSE and the same head (the ablation of Table 2).
- :class:`ThreeDMatchNet`: the 3DMatch patch network on 30^3 patches.

Widths are configurable: :data:`CPU_WIDTHS` trains on two CPU cores within an hour and
describes over a thousand keypoints a second; :data:`PAPER_WIDTHS` is the paper-sized network
for a GPU. The CPU size begins with a 2x2x2 stride-2 convolution (``stem``) so that the costly
full-resolution layers run at half resolution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

CPU_WIDTHS = (8, 8, 16, 32)
PAPER_WIDTHS = (64, 128, 256, 512)

VOXEL_OF_SCALE = {0.6: 0.01875, 1.2: 0.0375, 0.3: 0.01875}
"""The TSDF grid each patch scale samples: the paper's grids for 0.6 m and 1.2 m; the 0.3 m
3DMatch patches (30^3 at 1 cm) are sampled trilinearly from the 1.875 cm grid, since a whole
room at 1 cm does not fit a laptop's memory comfortably."""



@dataclass
class NetConfig:
    """A network's shape.

    Attributes:
        kind: ``multiscale``, ``singlescale`` or ``3dmatch``.
        widths: channel widths of the encoder stages.
        stem: start with a stride-2 2x2x2 convolution (the CPU size).
        resolution: patch voxels per side (32, or 30 for 3DMatch).
        feature_dim: descriptor length.
        hidden: width of the multi-scale encoder's hidden layer.
    """

    kind: str = "multiscale"
    widths: tuple[int, ...] = CPU_WIDTHS
    stem: bool = True
    resolution: int = 32
    feature_dim: int = 512
    hidden: int = 512
    scales: tuple[float, ...] = field(default=(0.6, 1.2))

    @staticmethod
    def for_method(method: str, paper: bool = False) -> NetConfig:
        """The configuration of a method name (``rio``, ``rio-static``, ``rio-60``,
        ``rio-120``, ``3dmatch``)."""
        w = PAPER_WIDTHS if paper else CPU_WIDTHS
        stem = not paper
        if method in ("rio", "rio-static"):
            return NetConfig("multiscale", w, stem, 32, scales=(0.6, 1.2))
        if method == "rio-60":
            return NetConfig("singlescale", w, stem, 32, scales=(0.6,))
        if method == "rio-120":
            return NetConfig("singlescale", w, stem, 32, scales=(1.2,))
        if method == "3dmatch":
            return NetConfig("3dmatch", w, stem, 30, scales=(0.3,))
        raise ValueError(f"unknown learned method {method!r}")


class InvertTSDF(nn.Module):
    """The first layer: ``1 - |TSDF|``, a strong signal at the surface."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 1.0 - x.abs()


def _in_weights_dtype(x: torch.Tensor, module: nn.Module) -> torch.Tensor:
    """``x`` in the number format of ``module``'s weights (float32, or bfloat16 for a network
    converted for ``--learned-precision bf16``)."""
    for p in module.parameters():
        return x if x.dtype == p.dtype else x.to(p.dtype)
    return x


def _onednn_ready(x: torch.Tensor) -> bool:
    """Whether :func:`front_conv3d` can call oneDNN's convolution on ``x`` itself: a float32
    tensor on the CPU, with oneDNN built in and enabled."""
    return (x.device.type == "cpu" and x.dtype == torch.float32
            and torch.backends.mkldnn.is_available() and torch.backends.mkldnn.enabled)


def front_kernel() -> str:
    """The name of the kernel :func:`front_conv3d` runs on the CPU in float32 (``onednn``,
    or ``torch`` in a build without oneDNN): the last bits of a dense evaluation's features
    depend on it, so the feature store's keys name it."""
    return "onednn" if _onednn_ready(torch.zeros(1)) else "torch"


def front_conv3d(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None,
                 stride: int = 1, dilation: int = 1) -> torch.Tensor:
    """An unpadded 3D convolution, on the CPU by oneDNN's kernel whatever the batch.

    ``F.conv3d`` picks its CPU kernel by the input's size: a batch of one block with one
    input channel (the front of one object's box, :meth:`FrontMap.backs
    <rio3d.descriptors.dense.FrontMap.backs>`) may go to PyTorch's own direct kernels,
    which took 2 to 18 times oneDNN's time on such blocks (``benchmarks/bench_front.py``),
    while a batch of several blocks goes to oneDNN. Called here directly, every
    block takes oneDNN's kernel: the values equal those of the same block within a larger
    batch, and follow the thread count no more than the batched call does. Elsewhere (a GPU,
    bfloat16, a build without oneDNN) this is ``F.conv3d``."""
    if _onednn_ready(x) and weight.dtype == x.dtype:
        return torch.ops.aten.mkldnn_convolution(x, weight, bias, [0, 0, 0], [stride] * 3,
                                                 [dilation] * 3, 1)
    return F.conv3d(x, weight, bias, stride=stride, dilation=dilation)


def pair_maxima(x: torch.Tensor, gap: int) -> torch.Tensor:
    """The maximum of each voxel and its neighbours ``gap`` voxels on along the three
    spatial axes of ``x (B, C, X, Y, Z)``: ``F.max_pool3d(x, 2, stride=1, dilation=gap)``,
    the same values (a maximum is exact), as three elementwise maxima of shifted views.
    On the CPU, PyTorch's pooling kernel took ten times as long on the front's blocks
    (``benchmarks/bench_dense_ops.py``)."""
    for axis in (2, 3, 4):
        n = x.shape[axis] - gap
        x = torch.maximum(x.narrow(axis, 0, n), x.narrow(axis, gap, n))
    return x


def _conv(cin: int, cout: int) -> list[nn.Module]:
    return [nn.Conv3d(cin, cout, 3), nn.ReLU(inplace=True)]


class SingleScaleEncoder(nn.Module):
    """Unpadded convolutions with two pooling stages: a patch ``(B, R, R, R)`` to ``(B, C)``."""

    def __init__(self, widths: tuple[int, ...] = CPU_WIDTHS, stem: bool = True,
                 resolution: int = 32) -> None:
        super().__init__()
        w0, w1, w2, w3 = widths
        layers: list[nn.Module] = [InvertTSDF()]
        if stem:
            layers += [nn.Conv3d(1, w0, 2, stride=2), nn.ReLU(inplace=True)]
            layers += _conv(w0, w1) + _conv(w1, w1) + [nn.MaxPool3d(2)]
            layers += _conv(w1, w2) + _conv(w2, w3) + [nn.MaxPool3d(2)]
        else:
            layers += _conv(1, w0) + _conv(w0, w0) + [nn.MaxPool3d(2)]
            layers += _conv(w0, w1) + _conv(w1, w1) + [nn.MaxPool3d(2)]
            layers += _conv(w1, w2) + _conv(w2, w3)
        self.body = nn.Sequential(*layers)
        self.stem = stem
        self.resolution = resolution
        with torch.no_grad():
            self.out_dim = int(self.body(torch.zeros(1, 1, resolution, resolution,
                                                     resolution)).numel())

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        # channels-last activations make the small 3D convolutions much faster on CPUs
        x = _in_weights_dtype(patches.unsqueeze(1), self)
        x = x.contiguous(memory_format=torch.channels_last_3d)
        return self.body(x).flatten(1)

    # dense evaluation: the layers up to the first pooling, run over a whole volume -------
    FRONT = 8
    """``body[:FRONT]`` (the inversion, the stem, two convolutions and the first pooling) is
    the front: a patch of side R becomes ``front_side`` cells of ``front_channels``
    channels."""

    @property
    def supports_dense(self) -> bool:
        """The front can run over a volume (the CPU size, which starts with the stem)."""
        return self.stem

    @property
    def front_side(self) -> int:
        """The front's output side for one patch (32 -> 16 -> 14 -> 12 -> 6)."""
        return (self.resolution // 2 - 4) // 2

    @property
    def front_channels(self) -> int:
        return int(self.body[5].out_channels)

    def front(self, volume: torch.Tensor, step: int) -> torch.Tensor:
        """The front over a volume block ``(B, 1, X, Y, Z)``, for patches whose first voxels
        are ``step`` (1 or 2) voxels apart.

        Cell ``j`` of the front of the patch starting at voxel ``s`` (a multiple of ``step``
        from the block's start) is ``out[s // step + 4 * j // step]``. With ``step`` 2 the
        stem and the convolutions run as in the patch network, over the whole block; with 1,
        the stem runs at stride 1 and the convolutions are dilated by 2, which evaluates
        every phase of the stride-2 grid at once. The pooling is a stride-1 maximum over
        pairs (dilated likewise), so that patches of either phase of the pooling grid find
        their values."""
        if not self.supports_dense:
            raise ValueError("dense evaluation needs the network with a stem")
        if step not in (1, 2):
            raise ValueError(f"front step must be 1 or 2, not {step}")
        stem, c1, c2 = self.body[1], self.body[3], self.body[5]
        d = 2 // step
        x = (1.0 - _in_weights_dtype(volume, self).abs()).contiguous(
            memory_format=torch.channels_last_3d)
        x = F.relu(front_conv3d(x, stem.weight, stem.bias, stride=step), inplace=True)
        x = F.relu(front_conv3d(x, c1.weight, c1.bias, dilation=d), inplace=True)
        x = F.relu(front_conv3d(x, c2.weight, c2.bias, dilation=d), inplace=True)
        return pair_maxima(x, d)

    def back(self, fronts: torch.Tensor) -> torch.Tensor:
        """The rest of the encoder on front outputs ``(B, C, S, S, S)``: ``(B, out_dim)``.

        Its convolutions run by :func:`front_conv3d`, so that each row's values do not
        depend on the batch it comes in (a batch of one would take other kernels)."""
        x = _in_weights_dtype(fronts, self).contiguous(memory_format=torch.channels_last_3d)
        for layer in self.body[self.FRONT:]:
            x = front_conv3d(x, layer.weight, layer.bias) if isinstance(layer, nn.Conv3d) \
                else layer(x)
        return x.flatten(1)


class Head(nn.Module):
    """The multi-scale encoder: fully connected layers to an L2-normalised descriptor."""

    def __init__(self, cin: int, hidden: int, out: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(cin, hidden)
        self.fc2 = nn.Linear(hidden, out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.fc2(F.relu(self.fc1(x))), dim=1)


class MultiScaleNet(nn.Module):
    """RIO's network: one encoder per scale (no weight sharing), concatenated, then the MSE."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoders = nn.ModuleList([SingleScaleEncoder(cfg.widths, cfg.stem, cfg.resolution)
                                       for _ in cfg.scales])
        self.head = Head(sum(e.out_dim for e in self.encoders), cfg.hidden, cfg.feature_dim)

    def forward(self, *patches: torch.Tensor) -> torch.Tensor:
        if len(patches) != len(self.encoders):
            raise ValueError(f"expected {len(self.encoders)} patch scales, got {len(patches)}")
        z = torch.cat([e(p) for e, p in zip(self.encoders, patches, strict=True)], dim=1)
        return self.head(z)

    def freeze_encoders(self, frozen: bool = True) -> None:
        """Fine-tuning on dynamic pairs trains the multi-scale encoder only (paper, 4.3)."""
        for p in self.encoders.parameters():
            p.requires_grad_(not frozen)


SingleScaleNet = MultiScaleNet
"""A single-scale network is the same module with one scale."""


class ThreeDMatchNet(nn.Module):
    """The 3DMatch patch network (Zeng et al. 2017): eight unpadded 3x3x3 convolutions with
    one pooling stage on a 30^3 patch, ending in a 512-dimensional descriptor."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        w0, w1, w2, w3 = cfg.widths
        layers: list[nn.Module] = [InvertTSDF()]
        if cfg.stem:  # CPU size: 30 -> 15 at once, then 13, 11, 9, 7, 5, 3, 1
            layers += [nn.Conv3d(1, w0, 2, stride=2), nn.ReLU(inplace=True)]
            chans = [w0, w1, w1, w2, w2, w3, w3]
        else:  # 30 -> 28 -> 26 -> pool 13 -> 11 -> 9 -> 7 -> 5 -> 3 -> 1
            layers += _conv(1, w0) + _conv(w0, w0) + [nn.MaxPool3d(2)]
            chans = [w0, w1, w1, w2, w2, w3]
        for a, b in zip(chans[:-1], chans[1:], strict=True):
            layers += _conv(a, b)
        layers += [nn.Conv3d(w3, cfg.feature_dim, 3)]
        self.body = nn.Sequential(*layers)
        with torch.no_grad():
            self.out_dim = int(self.body(torch.zeros(1, 1, cfg.resolution, cfg.resolution,
                                                     cfg.resolution)).numel())

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        x = _in_weights_dtype(patches.unsqueeze(1), self)
        x = x.contiguous(memory_format=torch.channels_last_3d)
        return F.normalize(self.body(x).flatten(1), dim=1)

    def freeze_encoders(self, frozen: bool = True) -> None:
        """3DMatch has no separate encoders: dynamic fine-tuning trains every layer."""


def build_network(cfg: NetConfig) -> nn.Module:
    """The network of a configuration (weights in channels-last layout)."""
    if cfg.kind in ("multiscale", "singlescale"):
        net: nn.Module = MultiScaleNet(cfg)
    elif cfg.kind == "3dmatch":
        net = ThreeDMatchNet(cfg)
    else:
        raise ValueError(f"unknown network kind {cfg.kind!r}")
    return net.to(memory_format=torch.channels_last_3d)
