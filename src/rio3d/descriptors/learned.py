"""Learned descriptors: the RIO networks and the 3DMatch baseline on TSDF patches."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from rio3d.descriptors.base import check_points
from rio3d.descriptors.dense import front_map
from rio3d.descriptors.weights import LEARNED_METHODS, resolve_weights
from rio3d.errors import RioError
from rio3d.models.checkpoint import load_checkpoint
from rio3d.models.networks import VOXEL_OF_SCALE, NetConfig, front_kernel
from rio3d.utils.config import check_choice
from rio3d.utils.device import PRECISIONS, check_precision, device_of, dtype_of, resolve_device
from rio3d.volumes.patches import LATTICE, PatchSampler, lattice_points, locality_order
from rio3d.volumes.scene import SceneGeometry

__all__ = ["EVALUATIONS", "LEARNED_METHODS", "LearnedDescriptor", "evaluation_for"]

EVALUATIONS = ("auto", "patch", "dense")
"""How a learned descriptor is evaluated (:attr:`LearnedDescriptor.evaluation`); ``auto``
is resolved from the weights when they are loaded (:func:`evaluation_for`)."""


def evaluation_for(requested: str, meta: dict | None) -> str:
    """The evaluation a network is run with: ``requested`` itself, or for ``auto``,
    ``dense`` where the weights were trained on lattice-centred patches (their checkpoint's
    ``meta["lattice"]``, written by training with ``--lattice``) and ``patch`` otherwise.

    Raises:
        UsageError: ``requested`` is not one of :data:`EVALUATIONS`.
    """
    check_choice("learned evaluation", "mode", requested, EVALUATIONS)
    if requested != "auto":
        return requested
    return "dense" if bool((meta or {}).get("lattice", False)) else "patch"


@dataclass
class LearnedDescriptor:
    """Descriptors from a patch network, computed in batches (bounded memory).

    Small batches are the fastest on a CPU: 64 patches keep the activations of the small 3D
    convolutions in cache (about twice the throughput of 256 on 2 cores, see
    ``benchmarks/bench_descriptors.py``)."""

    reads_volumes: ClassVar[bool] = True
    """Its patches are cut from the scan's TSDF volumes (so a caller may restrict them to
    the described points, :meth:`SceneGeometry.restrict_volumes`)."""

    net: torch.nn.Module
    config: NetConfig
    name: str = "rio"
    dim: int = 512
    batch_size: int = 64
    evaluation: str = "patch"
    """``patch``: one patch per keypoint, at the keypoint itself. ``dense``: the RIO
    networks' early layers run once over the scan's volumes and each keypoint is described
    at the nearest point of a 3.75 cm lattice (:mod:`rio3d.descriptors.dense`; several times
    faster where keypoints are dense in the volume, no faster where they are spread thin
    over a room, and the described point moves by up to 1.9 cm on each axis, which the networks
    are sensitive to, unless they were trained on lattice-centred patches). 3DMatch and the
    paper-sized networks are always evaluated per patch. ``auto`` is resolved by
    :meth:`load` from the weights (:func:`evaluation_for`)."""

    precision: str = "fp32"
    """The number format the network runs in: ``fp32`` (the default), or ``bf16``
    (bfloat16: the networks about twice as fast on CPUs with AMX or AVX512-BF16). In
    ``bf16`` the features agree with fp32's to a cosine above 0.999 (tested), not to the
    bit, and a feature also varies a little with the batch it was computed in (oneDNN
    picks other kernels for other batch sizes); results are still the same from run to run.
    :meth:`load` converts the network's weights; the features are float32 either way."""

    def __post_init__(self) -> None:
        check_choice("LearnedDescriptor", "evaluation", self.evaluation, ("patch", "dense"))
        check_choice("LearnedDescriptor", "precision", self.precision, PRECISIONS)

    @classmethod
    def load(cls, method: str, checkpoint: str | Path | None = None,
             batch_size: int = 64, evaluation: str = "auto", device: str = "cpu",
             precision: str = "fp32") -> LearnedDescriptor:
        """A checkpoint's model, or else the method's installed or shipped one (see
        :mod:`rio3d.descriptors.weights`), on ``device`` (``cpu``, ``cuda`` or ``auto``,
        :mod:`rio3d.utils.device`), evaluated as ``evaluation`` says (``auto``: as the
        weights were trained, :func:`evaluation_for`), in ``precision`` (``fp32`` or
        ``bf16``, see the attribute).

        Raises:
            UsageError: an unknown device or precision, ``cuda`` without a GPU, or ``bf16`` on
                a CPU without bfloat16 arithmetic.
        """
        dev = resolve_device(device)
        check_precision(precision, dev)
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
        net, cfg, ck = load_checkpoint(path)
        return cls(net.to(device=dev, dtype=dtype_of(precision)), cfg, method,
                   cfg.feature_dim, batch_size, evaluation_for(evaluation, ck.get("meta")),
                   precision)

    def samplers(self, scene: SceneGeometry) -> list[PatchSampler]:
        """One patch sampler per scale of the network (kept with the scene's volumes)."""
        scene.prepare_volumes(VOXEL_OF_SCALE[s] for s in self.config.scales)
        out = []
        for s in self.config.scales:
            key = ("patches", s, self.config.resolution)
            if key not in scene.volume_cache:
                scene.volume_cache[key] = PatchSampler(scene.volume(VOXEL_OF_SCALE[s]), s,
                                                self.config.resolution)
            out.append(scene.volume_cache[key])
        return out

    def identity(self) -> list:
        """What the features depend on, beside the scan and the points (a cache key): the
        method, the SHA-256 of the network's weights and its shape, the evaluation (for a
        dense one, the front's kernel: :func:`~rio3d.models.networks.front_kernel`), the
        batch size, the device and, unless it is ``fp32``, the precision (computed once)."""
        if getattr(self, "_identity", None) is None:
            import hashlib

            h = hashlib.sha256()
            for k, v in self.net.state_dict().items():
                h.update(k.encode())
                h.update(v.detach().cpu().contiguous().float().numpy().tobytes())
            ident = [self.name, h.hexdigest(), str(self.config), self.dim,
                     f"dense-{front_kernel()}" if self.dense else "patch", self.batch_size,
                     device_of(self.net).type]
            self._identity = ident if self.precision == "fp32" else [*ident, self.precision]
        return self._identity

    @property
    def supports_dense(self) -> bool:
        """Whether the network has a dense form (the CPU-sized RIO networks)."""
        encoders = getattr(self.net, "encoders", None)
        return encoders is not None and all(e.supports_dense for e in encoders)

    @property
    def dense(self) -> bool:
        """Whether :meth:`compute` evaluates densely (see ``evaluation``)."""
        return self.evaluation == "dense" and self.supports_dense

    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        p = check_points(points)
        if self.dense and len(p):
            return self._compute_dense(scene, p)
        return self._compute_patches(scene, p, [0])[0]

    def compute_turned(self, scene: SceneGeometry, points: np.ndarray,
                       quarter_turns: Sequence[int]) -> list[np.ndarray]:
        """Features of ``points`` with every patch turned about the vertical, once for each
        of ``quarter_turns`` (in quarter turns): the features their surroundings would have
        if the scan were turned the other way about each point. A patch's samples lie on a
        grid symmetric about its centre, so a quarter turn maps samples onto samples and the
        turned patch is exact (``torch.rot90``; the same samples as a patch sampled along
        axes turned by ``-90 * q`` degrees). Per patch, each patch is sampled once for all
        the turns. With dense evaluation the points are described at their lattice points,
        as :meth:`compute` describes them, each turn through a front map of the volume
        turned the same way (:func:`~rio3d.descriptors.dense.front_map`): the same features
        as the turned patches there, up to float rounding."""
        p = check_points(points)
        qs = [int(q) % 4 for q in quarter_turns]
        turned = sorted({q for q in qs if q})
        if self.dense and len(p):  # a front map of the turned volume per turn
            feats = {q: self._compute_dense(scene, p, q) for q in turned}
        else:
            feats = dict(zip(turned, self._compute_patches(scene, p, turned), strict=True)) \
                if turned else {}
        if 0 in qs:  # no turn: exactly what compute() gives
            feats[0] = self.compute(scene, p)
        return [feats[q] for q in qs]

    @torch.inference_mode()
    def _compute_dense(self, scene: SceneGeometry, p: np.ndarray, turn: int = 0
                       ) -> np.ndarray:
        """Features at the lattice points nearest ``p``, each distinct one computed once,
        with the patches turned by ``turn`` quarter turns (as :meth:`compute_turned`)."""
        lattice, inverse = np.unique(lattice_points(p), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        samplers = self.samplers(scene)
        cells = []
        for scale, encoder, sampler in zip(self.config.scales, self.net.encoders, samplers,
                                           strict=True):
            found = self._front_map(scene, scale, encoder, sampler, lattice, turn)
            if found is None:  # not exact here (a volume off the lattice): per patch
                return self._compute_patches(scene, lattice, [turn])[0][inverse]
            cells.append(found)
        self.net.eval()
        dev = device_of(self.net)
        out = np.zeros((len(lattice), self.dim), np.float32)
        order = locality_order(np.floor(lattice / LATTICE))
        step = 4 * self.batch_size
        # each scale's encoder to its end, then the head on both, in the same batches
        z = [torch.from_numpy(fmap.backs(c, lambda f, e=enc: e.back(f.to(dev)), order, step))
             for enc, (fmap, c) in zip(self.net.encoders, cells, strict=True)]
        for s in range(0, len(lattice), step):
            rows = torch.from_numpy(order[s:s + step])
            # (float32 holds a bfloat16 network's values exactly)
            zs = torch.cat([x[rows] for x in z], dim=1).to(dev, dtype_of(self.precision))
            out[rows.numpy()] = self.net.head(zs).float().cpu().numpy()
        return out[inverse]

    def _front_map(self, scene: SceneGeometry, scale: float, encoder, sampler,
                   lattice: np.ndarray, turn: int = 0):
        """The scene's front map of one encoder, over the volume turned by ``turn`` quarter
        turns (made once, kept on the scene), and the map cells of the lattice points; None
        where dense evaluation is not exact."""
        key = ("dense-front", self.name, id(self.net), scale) + ((turn,) if turn else ())
        fmap = scene.volume_cache.get(key)
        if fmap is None or fmap.encoder is not encoder:  # (an id reused by another network)
            found = front_map(encoder, sampler, lattice, turn)
            if found is not None:
                scene.volume_cache[key] = found[0]
            return found
        cells = fmap.cells_of(sampler, lattice)
        return None if cells is None else (fmap, cells)

    @torch.inference_mode()
    def _compute_patches(self, scene: SceneGeometry, p: np.ndarray,
                         quarter_turns: Sequence[int]) -> list[np.ndarray]:
        """Features per patch, one array for each of ``quarter_turns`` (0: unturned)."""
        samplers = self.samplers(scene)
        qs = list(quarter_turns)
        out = [np.zeros((len(p), self.dim), np.float32) for _ in qs]
        self.net.eval()
        dev = device_of(self.net)
        # batches of neighbouring points: their patches overlap and are cut from cache
        order = locality_order(np.floor(p / VOXEL_OF_SCALE[min(self.config.scales)]))
        for s in range(0, len(p), self.batch_size):
            rows = order[s:s + self.batch_size]
            patches = [sm(p[rows]) for sm in samplers]
            for q, o in zip(qs, out, strict=True):
                turned = patches if q == 0 else [torch.rot90(x, q, (1, 2)) for x in patches]
                o[rows] = self.net(*[x.to(dev) for x in turned]).float().cpu().numpy()
        return out
