"""Learned descriptors: the RIO networks and the 3DMatch baseline on TSDF patches."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from rio3d.descriptors.base import check_points
from rio3d.descriptors.weights import LEARNED_METHODS, resolve_weights
from rio3d.errors import RioError
from rio3d.models.checkpoint import load_checkpoint
from rio3d.models.networks import VOXEL_OF_SCALE, NetConfig
from rio3d.volumes.patches import PatchSampler, locality_order
from rio3d.volumes.scene import SceneGeometry

__all__ = ["LEARNED_METHODS", "LearnedDescriptor"]


@dataclass
class LearnedDescriptor:
    """Descriptors from a patch network, computed in batches (bounded memory).

    Small batches are the fastest on a CPU: 64 patches keep the activations of the small 3D
    convolutions in cache (about twice the throughput of 256 on 2 cores, see
    ``benchmarks/bench_descriptors.py``)."""

    net: torch.nn.Module
    config: NetConfig
    name: str = "rio"
    dim: int = 512
    batch_size: int = 64

    @classmethod
    def load(cls, method: str, checkpoint: str | Path | None = None,
             batch_size: int = 64) -> LearnedDescriptor:
        """A checkpoint's model, or else the method's installed or shipped one (see
        :mod:`rio3d.descriptors.weights`)."""
        if method not in LEARNED_METHODS:
            raise ValueError(f"unknown learned method {method!r}")
        if checkpoint:
            path = Path(checkpoint)
        else:
            found = resolve_weights(method)
            if found is None:
                raise RioError(f"no trained weights for {method!r} ship or are installed; "
                               f"train them with 'rio3d train ... --model {method} --install' "
                               f"or pass --weights {method}=PATH")
            path = found.path
        net, cfg, _ = load_checkpoint(path)
        return cls(net, cfg, method, cfg.feature_dim, batch_size)

    def samplers(self, scene: SceneGeometry) -> list[PatchSampler]:
        """One patch sampler per scale of the network (cached on the scene)."""
        out = []
        for s in self.config.scales:
            key = ("patches", s, self.config.resolution)
            if key not in scene.cache:
                scene.cache[key] = PatchSampler(scene.volume(VOXEL_OF_SCALE[s]), s,
                                                self.config.resolution)
            out.append(scene.cache[key])
        return out

    @torch.no_grad()
    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        p = check_points(points)
        samplers = self.samplers(scene)
        out = np.zeros((len(p), self.dim), np.float32)
        self.net.eval()
        # batches of neighbouring points: their patches overlap and are cut from cache
        order = locality_order(np.floor(p / VOXEL_OF_SCALE[min(self.config.scales)]))
        for s in range(0, len(p), self.batch_size):
            rows = order[s:s + self.batch_size]
            patches = [sm(p[rows]) for sm in samplers]
            out[rows] = self.net(*patches).numpy()
        return out
