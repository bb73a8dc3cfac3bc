"""TSDF patches around points: the input of the learned descriptors.

A patch is an ``R x R x R`` grid (``R = 32`` by default) of TSDF values covering a cube of
side ``size`` centred on a point, sampled trilinearly. When the patch is axis aligned and its
step equals the volume's voxel size (the two scales of the paper: 0.6 m at 1.875 cm and
1.2 m at 3.75 cm), sampling is a crop plus a separable linear interpolation by the shared
sub-voxel offset; rotated or rescaled patches (training augmentation) go through
``torch.nn.functional.grid_sample``. Outside the volume the TSDF is 1 (unobserved).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from rio3d.utils.threads import thread_pool
from rio3d.volumes.tsdf import TSDFVolume

LATTICE = 0.0375
"""Spacing of the lattice of dense keypoints (metres): points ``(n + 1/2) * LATTICE``, the
corners of the 3.75 cm voxels. At these points both of the paper's patch scales are plain
crops, which dense evaluation (:mod:`rio3d.descriptors.dense`) computes exactly, and
training can centre its patches there too (:class:`rio3d.models.mining.PairConfig`)."""


def lattice_points(points: np.ndarray) -> np.ndarray:
    """The lattice point nearest each point (``(N, 3)``, metres)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return (np.floor(p / LATTICE) + 0.5) * LATTICE


def locality_order(k: np.ndarray, tile: int = 16) -> np.ndarray:
    """An order of the integer voxel indices ``k (N, 3)`` that visits them column by column
    (``tile x tile`` voxels across, along the last axis), so that consecutive patches share
    most of their voxels and read them from cache: random crops of a room-sized volume are
    bound by memory latency, and this ordering makes them about twice as fast. Callers that
    request patches in batches should visit their points in this order too."""
    k = np.asarray(k).reshape(-1, 3)
    return np.lexsort((k[:, 2], k[:, 1] // tile, k[:, 0] // tile))


def split_over_threads(work, n: int) -> None:
    """Run ``work(range)`` over ``range(n)`` split into one contiguous part per torch thread
    (the work must release the GIL, as numpy copies and arithmetic do)."""
    threads = max(1, min(torch.get_num_threads(), 8, n))
    if threads == 1:
        work(range(n))
        return
    step = -(-n // threads)
    list(thread_pool(threads).map(work, [range(s, min(s + step, n)) for s in range(0, n, step)]))


@dataclass(frozen=True, eq=False)
class CropVolume:
    """A volume of ``shape`` that holds 1 (unobserved) but in the box ``values`` covers,
    ``offset`` voxels from its first corner on every axis, and stores only that box: the
    padded volume that patches are plain crops of (:meth:`PatchSampler.lattice_crops`),
    without its padding.

    Attributes:
        values: ``(x, y, z)`` float32, the box's values.
        offset: the box's first voxel on each axis.
        shape: the whole volume's shape.
    """

    values: torch.Tensor
    offset: int
    shape: tuple[int, int, int]


def read_box(values: np.ndarray, offset: int, block: np.ndarray, first: np.ndarray) -> None:
    """``block[...] = volume[first : first + block.shape]`` for a volume that is
    ``values`` at ``offset`` voxels on every axis (and whatever the block held before
    elsewhere)."""
    a = np.asarray(first, np.int64) - offset
    lo = np.maximum(a, 0)
    hi = np.minimum(a + block.shape, values.shape)
    if (hi > lo).all():
        block[lo[0] - a[0]:hi[0] - a[0], lo[1] - a[1]:hi[1] - a[1],
              lo[2] - a[2]:hi[2] - a[2]] = values[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]


AVERAGE_PLANES = 4
"""Planes along the first axis that :func:`pair_average` computes at a time."""


def pair_average(volume: np.ndarray, halves: tuple[int, int, int],
                 planes: int = AVERAGE_PLANES, pad: int = 0) -> np.ndarray:
    """``volume (X, Y, Z)`` float32, padded by ``pad`` voxels of 1 on every side, averaged
    over neighbouring voxels along the axes where ``halves`` is 1: ``0.5 * (v[i] + v[i +
    1])`` along the first such axis, then the next, in float32 (one voxel less along each).
    Computed ``planes`` output planes at a time through buffers of that size (the padded
    planes too: the padded volume is never made), into one new array: a room's volume is
    over a hundred MB, and on a machine whose fresh pages are dear, one full-size array per
    pass cost more than the arithmetic (``benchmarks/bench_dense_ops.py``; on one thread:
    two threads writing fresh pages at once were sometimes slower than one). The values
    are those of whole-volume passes over the padded volume, to the bit (each is an
    elementwise operation)."""
    v = np.asarray(volume, np.float32)
    h = tuple(int(bool(x)) for x in halves)
    full = tuple(n + 2 * pad for n in v.shape)  # the padded volume's shape
    out = np.empty(tuple(n - k for n, k in zip(full, h, strict=True)), np.float32)
    axes = [axis for axis in (0, 1, 2) if h[axis]]
    if not axes:
        out[...] = 1.0
        out[pad:pad + v.shape[0], pad:pad + v.shape[1], pad:pad + v.shape[2]] = v
        return out
    # the buffers of the padded planes and of the passes before the last, used again for
    # each chunk
    shape = [planes + h[0], *full[1:]]
    block = np.empty(tuple(shape), np.float32) if pad else None
    spare = []
    for axis in axes[:-1]:
        shape[axis] -= 1
        spare.append(np.empty(tuple(shape), np.float32))
    for x0 in range(0, out.shape[0], planes):
        n = min(planes, out.shape[0] - x0)
        if block is None:
            a = v[x0:x0 + n + h[0]]
        else:  # the padded planes x0 .. x0 + n + h0 - 1
            a = block[:n + h[0]]
            a.fill(1.0)
            lo, hi = max(x0 - pad, 0), min(x0 + n + h[0] - pad, v.shape[0])
            if hi > lo:
                a[lo + pad - x0:hi + pad - x0, pad:pad + v.shape[1],
                  pad:pad + v.shape[2]] = v[lo:hi]
        for j, axis in enumerate(axes):
            m = a.shape[axis] - 1
            lo_, hi_ = (a[(slice(None),) * axis + (slice(k, m + k),)] for k in (0, 1))
            dst = out[x0:x0 + n] if j == len(axes) - 1 else spare[j][:lo_.shape[0]]
            np.add(lo_, hi_, out=dst)
            dst *= 0.5
            a = dst
    return out


class PatchSampler:
    """Extracts batches of patches from one volume.

    Centres whose sub-voxel offsets are 0 or 1/2 on every axis (keypoints found on a voxel
    grid are) are served by plain crops of the volume, or of the volume averaged over pairs of
    voxels along the half-offset axes (built once and kept): this is exactly the trilinear
    sample there, at the speed of a copy. Other centres take the general trilinear path.

    Args:
        volume: the TSDF volume.
        size: patch side in metres.
        resolution: voxels per patch side.
    """

    def __init__(self, volume: TSDFVolume, size: float, resolution: int = 32) -> None:
        self.volume = volume
        self.size = float(size)
        self.res = int(resolution)
        self.step = self.size / self.res
        self.pad = self.res + 2
        self._padded_volume: torch.Tensor | None = None
        self._aligned = abs(self.step - volume.voxel_size) < 1e-6 * volume.voxel_size
        self._variants: dict[tuple[int, int, int], torch.Tensor] = {}
        self._crop_volumes: dict[tuple[int, int, int], CropVolume] = {}

    def _tsdf(self) -> np.ndarray:
        """The volume's values as a C-contiguous float32 array (no copy where they are)."""
        return np.ascontiguousarray(self.volume.tsdf, dtype=np.float32)

    @property
    def _padded(self) -> torch.Tensor:
        """The volume padded by :attr:`pad` voxels of 1 on every side, so that every patch
        within reach is a crop of it (made on first use: dense evaluation reads only
        :meth:`crop_volume`)."""
        if self._padded_volume is None:
            v = torch.from_numpy(self._tsdf())
            self._padded_volume = F.pad(v[None, None], [self.pad] * 6,
                                        value=1.0)[0, 0].contiguous()
        return self._padded_volume

    def __call__(self, centres: np.ndarray, rotations: np.ndarray | None = None,
                 batch_size: int = 2048) -> torch.Tensor:
        """Patches ``(N, R, R, R)`` float32 around metric ``centres (N, 3)``.

        ``rotations (N, 3, 3)`` turn each patch's axes (the sample at patch offset ``o`` is
        taken at ``centre + R @ o``). Rotated or resampled patches are computed
        ``batch_size`` at a time (grid_sample's memory grows with the batch); the crop and
        separable paths take all centres at once.
        """
        c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
        if rotations is not None or not self._aligned:
            out = torch.empty((len(c), self.res, self.res, self.res), dtype=torch.float32)
            for s in range(0, len(c), batch_size):
                if rotations is not None:
                    R = np.asarray(rotations)[s:s + batch_size]
                    out[s:s + batch_size] = self._general_patches(c[s:s + batch_size], R)
                else:
                    out[s:s + batch_size] = self._resampled_patches(c[s:s + batch_size])
            return out
        out_np = np.empty((len(c), self.res, self.res, self.res), np.float32)
        floor, frac, half, on_lattice, k0 = self._offsets(c)
        idx_fast = np.flatnonzero(on_lattice)
        idx_slow = np.flatnonzero(~on_lattice)
        if len(idx_fast):
            keys = half[idx_fast] @ np.array([4, 2, 1])
            for key in np.unique(keys):
                sel = idx_fast[keys == key]
                variant = (int(key) >> 2 & 1, int(key) >> 1 & 1, int(key) & 1)
                self._crop_into(self._variant(variant), k0[sel], out_np, sel)
        if len(idx_slow):
            self._lerp_into(floor[idx_slow], frac[idx_slow], out_np, idx_slow)
        return torch.from_numpy(out_np)

    def _offsets(self, c: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per centre: the first sample's voxel (``floor``) and sub-voxel offset (``frac``);
        the half offsets (``half``, 0 or 1 per axis), whether the offsets are all 0 or 1/2
        (``on_lattice``), and then the crop's first voxel ``k0`` in that variant."""
        q0 = self.volume.world_to_index(c) + 0.5 - self.res / 2  # index of the first sample
        floor = np.floor(q0).astype(np.int64)
        frac = q0 - floor
        half = np.rint(frac * 2).astype(np.int64)  # 0, 1 (a half) or 2 (next voxel)
        on_lattice = np.all(np.abs(frac * 2 - half) < 1e-4, axis=1)
        k0 = floor + (half == 2)
        half = np.where(half == 2, 0, half)
        return floor, frac, half, on_lattice, k0

    def lattice_crops(self, centres: np.ndarray) -> tuple[CropVolume, np.ndarray] | None:
        """Where every centre's patch is a plain crop of one and the same padded volume
        (of the volume itself, or of its average over voxel pairs along the half-offset
        axes): that volume ``(X, Y, Z)`` (:meth:`crop_volume`) and the crops' first voxels
        in it ``(N, 3)``, so that ``patch_i = volume[s_i : s_i + R]`` on each axis. None
        where the centres are off the lattice or need different variants (dense
        evaluation, :mod:`rio3d.descriptors.dense`, relies on this to be exact)."""
        c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
        if not self._aligned or len(c) == 0:
            return None
        _, _, half, on_lattice, k0 = self._offsets(c)
        if not on_lattice.all() or (half != half[0]).any():
            return None
        vol = self.crop_volume(tuple(int(h) for h in half[0]))
        return vol, np.clip(k0 + self.pad, 0, np.array(vol.shape) - self.res)

    def crop_volume(self, halves: tuple[int, int, int]) -> CropVolume:
        """The padded volume's variant :meth:`_variant` ``halves`` as a :class:`CropVolume`
        (made once and kept): only the volume padded by one voxel is averaged and stored
        (without half offsets, the volume itself is, not copied).
        Beyond it the variant holds 1, the average of the padding's 1s, exactly; the
        values stored are the variant's to the bit. A room's fine volume padded by a
        patch on every side has two and a half times its voxels: this writes about a
        third of what the variant of the whole padded volume writes."""
        if halves not in self._crop_volumes:
            shape = tuple(int(n) + 2 * self.pad - h
                          for n, h in zip(self.volume.shape, halves, strict=True))
            if any(halves):
                cv = CropVolume(torch.from_numpy(pair_average(self._tsdf(), halves, pad=1)),
                                self.pad - 1, shape)
            else:  # the volume itself, not a copy
                cv = CropVolume(torch.from_numpy(self._tsdf()), self.pad, shape)
            self._crop_volumes[halves] = cv
        return self._crop_volumes[halves]

    def _variant(self, halves: tuple[int, int, int]) -> torch.Tensor:
        """The padded volume averaged over neighbouring voxels along the half-offset axes
        (``0.5 * (a + b)`` in float32, along the first axis, then the second, then the
        third)."""
        if halves not in self._variants:
            self._variants[halves] = torch.from_numpy(
                pair_average(self._tsdf(), halves, pad=self.pad)) if any(halves) else \
                self._padded
        return self._variants[halves]

    def _crop_into(self, vol: torch.Tensor, k0: np.ndarray, out: np.ndarray,
                   rows: np.ndarray | None = None, n: int | None = None) -> None:
        """Copy the cubes of side ``n`` starting at voxels ``k0`` (unpadded indices) into
        ``out[rows]``.

        Plain slice copies split over threads: numpy releases the GIL while copying, and this
        is several times faster than an advanced-indexing gather."""
        n = n or self.res
        k = np.clip(k0 + self.pad, 0, np.array(vol.shape) - n)
        src = vol.numpy()
        dst = np.arange(len(k)) if rows is None else rows

        order = locality_order(k)

        def work(part: range) -> None:
            for i in order[part.start:part.stop]:
                a, b, c = k[i]
                out[dst[i]] = src[a:a + n, b:b + n, c:c + n]

        split_over_threads(work, len(k))

    def _crop(self, vol: torch.Tensor, k0: np.ndarray, n: int | None = None) -> torch.Tensor:
        n = n or self.res
        out = np.empty((len(k0), n, n, n), np.float32)
        self._crop_into(vol, k0, out, None, n)
        return torch.from_numpy(out)

    def _lerp_into(self, k0: np.ndarray, frac: np.ndarray, out: np.ndarray,
                   rows: np.ndarray) -> None:
        """Exact trilinear sampling for arbitrary sub-voxel offsets into ``out[rows]``: per
        patch, a separable interpolation of its ``(R+1)^3`` block, in threads (numpy
        releases the GIL).

        The block is first copied into a contiguous buffer that stays in cache. The
        interpolation along the last axis then runs over the flat buffer (the values that
        straddle two rows are computed and dropped), and the other two axes over long
        contiguous runs: a third of the time of interpolating the strided block in place."""
        n = self.res
        m = n + 1
        k = np.clip(k0 + self.pad, 0, np.array(self._padded.shape) - m)
        f = frac.astype(np.float32)
        src = self._padded.numpy()
        order = locality_order(k)

        def work(part: range) -> None:
            # buffers reused for every patch of this thread (fresh ones of this size would
            # be mapped and faulted in each time)
            block = np.empty((m, m, m), np.float32)
            flat = block.reshape(-1)
            za = np.empty(m ** 3, np.float32)  # lerp along z, flat (last value unused)
            z3 = za.reshape(m, m, m)
            za[-1] = 0.0
            ya = np.empty((m, n, m), np.float32)  # then along y
            xa = np.empty((n, n, m), np.float32)  # then along x
            z = za[:-1]
            for i in order[part.start:part.stop]:
                a, b, c = k[i]
                fx, fy, fz = f[i]
                block[...] = src[a:a + m, b:b + m, c:c + m]
                np.subtract(flat[1:], flat[:-1], out=z)
                z *= fz
                z += flat[:-1]
                np.subtract(z3[:, 1:], z3[:, :-1], out=ya)
                ya *= fy
                ya += z3[:, :-1]
                np.subtract(ya[1:], ya[:-1], out=xa)
                xa *= fx
                xa += ya[:-1]
                out[rows[i]] = xa[:, :, :n]

        split_over_threads(work, len(k))

    def _resampled_patches(self, centres: np.ndarray) -> torch.Tensor:
        """Axis-aligned patches whose step differs from the voxel size: trilinear sampling
        as three batched products with per-axis interpolation matrices (2 taps per row)."""
        R = self.res
        ratio = self.step / self.volume.voxel_size
        q = (self.volume.world_to_index(centres)[:, :, None]
             + ((np.arange(R) + 0.5) - R / 2)[None, None] * ratio)  # (n, 3, R)
        base = np.floor(q.min(axis=2)).astype(np.int64)
        m = int(np.ceil(ratio * (R - 1))) + 2
        rel = q - base[:, :, None]
        lo = np.floor(rel).astype(np.int64)
        f = (rel - lo).astype(np.float32)
        n = len(centres)
        W = np.zeros((n, 3, R, m), np.float32)
        ii = np.arange(n)[:, None, None]
        aa = np.arange(3)[None, :, None]
        rr = np.arange(R)[None, None, :]
        W[ii, aa, rr, np.clip(lo, 0, m - 1)] += 1 - f
        W[ii, aa, rr, np.clip(lo + 1, 0, m - 1)] += f
        block = self._crop(self._padded, base, m)  # (n, m, m, m)
        Wt = torch.from_numpy(W)
        out = torch.einsum("nia,nabc->nibc", Wt[:, 0], block)
        out = torch.einsum("njb,nibc->nijc", Wt[:, 1], out)
        return torch.einsum("nkc,nijc->nijk", Wt[:, 2], out)

    def offsets(self) -> np.ndarray:
        """``(R, R, R, 3)`` metric offsets of the patch samples from its centre."""
        g = (np.arange(self.res) + 0.5) / self.res * self.size - self.size / 2
        return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1)

    def _general_patches(self, centres: np.ndarray, rotations: np.ndarray | None
                         ) -> torch.Tensor:
        off = torch.from_numpy(self.offsets().reshape(-1, 3).astype(np.float32))
        c = torch.from_numpy(centres.astype(np.float32))
        if rotations is not None:
            Rm = torch.from_numpy(np.asarray(rotations, dtype=np.float32))
            pts = torch.einsum("nij,mj->nmi", Rm, off) + c[:, None]
        else:
            pts = off[None] + c[:, None]
        idx = (pts - torch.from_numpy(self.volume.origin.astype(np.float32))) / float(
            self.volume.voxel_size) + self.pad
        shape = torch.tensor(self._padded.shape, dtype=torch.float32)
        norm = 2 * idx / (shape - 1) - 1  # align_corners=True
        grid = norm.flip(-1).reshape(1, -1, self.res, self.res, 3)  # grid order: (z, y, x)
        vol = (self._padded - 1.0)[None, None]
        s = F.grid_sample(vol, grid, mode="bilinear", padding_mode="zeros",
                          align_corners=True) + 1.0
        return s.reshape(len(centres), self.res, self.res, self.res)
