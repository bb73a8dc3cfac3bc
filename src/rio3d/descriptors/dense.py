"""Dense evaluation of the RIO networks: the early convolutions run once per scan.

Per patch, the network's first layers (the stem and two 3x3x3 convolutions, about nine
tenths of its arithmetic) are computed again for every keypoint, although the patches of
neighbouring keypoints overlap almost entirely. Here they run once over the blocks of a
scan's volume that some patch needs (tiles of :data:`TILE` cells, computed slab by slab
along the first axis into a buffer of two slabs, each keypoint's front cut from it once its
tiles are there), or over one box where a few close patches need less; only the rest of the
network (two convolutions, the pooling and the fully connected head) runs per keypoint.

This is exact where a patch is a plain crop of the volume at a fixed stride, so keypoints
are moved to the nearest point of the lattice
:data:`~rio3d.volumes.patches.LATTICE` (the corners of the 3.75 cm
grid: at most 1.875 cm from the keypoint on each axis). There the 1.2 m patch is a crop of
the 3.75 cm volume and the 0.6 m patch a crop of the 1.875 cm volume averaged over voxel
pairs (the trilinear sample at a voxel centre), and the features equal those of
:class:`~rio3d.volumes.patches.PatchSampler` patches at the same points up to float
rounding (a test checks this).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from rio3d.models.networks import SingleScaleEncoder
from rio3d.utils.device import device_of
from rio3d.volumes.patches import LATTICE, CropVolume, PatchSampler, read_box

TILE = 32
"""Side of the blocks of the front's output computed at once (cells)."""

GROUP = 4
"""Tiles per call of the network's front."""

BOX_VOXELS = 96 ** 3
"""The most input voxels of a box computed in one call (:meth:`FrontMap.backs`): at the
CPU widths its activations (8 channels of float32, a few layers alive at once) take about
a hundred bytes an input voxel, so this bounds them near 90 MB; larger boxes go by
tiles."""


@dataclass
class FrontMap:
    """The front of one encoder over one scan's volume at one patch scale, computed for the
    patches asked for (:meth:`backs`): tile by tile, slab by slab, or for a few close
    patches as one box. Nothing of the front is kept between calls.

    Attributes:
        encoder: the encoder whose front this is.
        volume: the padded volume (or its pair-averaged variant) the patches are cut from,
            of which only the part near the scan is stored (a plain tensor: all of it).
        step: voxels between the first voxels of neighbouring lattice patches (1 or 2).
        phase: the first voxels' index modulo ``step``, in the turned volume.
        turn: quarter turns of the volume about the vertical (``torch.rot90(volume, turn,
            (0, 1))``) before the front runs over it: the map of the turned patches.
    """

    encoder: SingleScaleEncoder
    volume: CropVolume | torch.Tensor
    step: int
    phase: tuple[int, int, int]
    turn: int = 0
    tiles: tuple[int, int, int] = field(init=False)

    def __post_init__(self) -> None:
        if isinstance(self.volume, torch.Tensor):  # (all of it stored)
            self.volume = CropVolume(self.volume, 0, tuple(self.volume.shape))
        self.dil = 2 // self.step
        self.side = self.encoder.front_side
        self.spacing = 2 * self.dil  # map cells between a front's cells
        self.extent = (self.side - 1) * self.spacing + 1
        res = self.encoder.resolution
        shape = np.array(self.volume.shape)
        if self.turn % 2:
            shape[:2] = shape[1::-1]  # (the turned volume's)
        n = (shape - res - np.array(self.phase)) // self.step + self.extent
        self.tiles = tuple(int(x) for x in -(-n // TILE))  # the map's tiles on each axis

    @property
    def array(self) -> np.ndarray:
        """The stored box of the (turned) volume the front runs over: a view of
        ``volume.values``, not a copy; it lies ``volume.offset`` voxels into the turned
        volume on every axis (the same offset on every side turns to itself)."""
        vol = self.volume.values.numpy()
        return np.rot90(vol, self.turn, (0, 1)) if self.turn % 4 else vol

    def index(self, starts: np.ndarray) -> np.ndarray:
        """Map cells of the patches whose first voxels are ``starts (N, 3)`` (in the turned
        volume, :attr:`array`)."""
        return (starts - np.array(self.phase)) // self.step

    def cells_of(self, sampler: PatchSampler, points: np.ndarray) -> np.ndarray | None:
        """The map cells of lattice ``points`` of ``sampler`` (the sampler this map was made
        for), or None where their patches are not crops of this map's volume at its phase
        (then dense evaluation would not be exact)."""
        plan = sampler.lattice_crops(points)
        if plan is None or plan[0] is not self.volume:
            return None
        starts = plan[1]
        if self.turn % 4:
            starts, _ = turned_starts(starts, tuple(self.volume.shape), sampler.res,
                                      self.turn)
        if (starts % self.step != np.array(self.phase)).any():
            return None
        return self.index(starts)

    @property
    def halo(self) -> int:
        """Map cells a block of the front's input needs beyond its output: two 3x3x3
        convolutions and the pooling, at the map's dilation."""
        return 5 * self.dil

    def backs(self, cells: np.ndarray, back: Callable[[torch.Tensor], torch.Tensor],
              order: np.ndarray, batch: int) -> np.ndarray:
        """``back`` (the rest of the encoder) of the fronts of the patches starting at map
        cells ``cells (N, 3)``: ``(N, D)`` float32, run on batches of at most ``batch`` rows
        taken in the order ``order`` (a permutation of the rows).

        Where the box of map cells those fronts cover reads fewer input voxels than the
        tiles over them (the patches of one object: a box of the object and one patch
        around it, where the tiles cover several tile sides), the box is computed alone in
        one call of the network's front, and the batches are ``order``'s runs of ``batch``
        rows. Else the tiles are computed slab by slab along the first axis
        (:meth:`_slab_backs`), and each slab's batches are the rows whose fronts end in it,
        in ``order``. ``back`` gives each row the same values in any batch
        (:meth:`SingleScaleEncoder.back <rio3d.models.networks.SingleScaleEncoder.back>`),
        so both give the same values, up to float rounding between the box's front and
        the tiles' (the kernels' summation order may depend on the block)."""
        lo = cells.min(axis=0)
        n = cells.max(axis=0) - lo + self.extent
        box = np.prod(self.step * (n + self.halo - 1) + 2, dtype=np.float64)
        tile = float(self.step * (TILE + self.halo - 1) + 2) ** 3
        need = self._needed(cells)
        out = np.empty((len(cells), self.encoder.out_dim), np.float32)
        if box <= min(need.sum() * tile, BOX_VOXELS):
            src, local = self._box(lo, n), cells - lo
            for s in range(0, len(cells), batch):
                rows = order[s:s + batch]
                out[rows] = back(self.fronts(local[rows], src)).float().cpu().numpy()
        else:
            self._slab_backs(cells, need, back, order, batch, out)
        return out

    def _slab_backs(self, cells: np.ndarray, need: np.ndarray,
                    back: Callable[[torch.Tensor], torch.Tensor], order: np.ndarray,
                    batch: int, out: np.ndarray) -> None:
        """:meth:`backs` by tiles, into ``out``: the tiles ``need`` of slab ``i`` (the map
        cells of the ``i``-th tile along the first axis) are computed into half ``i % 2``
        of a buffer of two slabs, whose other half holds slab ``i - 1``, and the fronts
        that end in slab ``i`` (a front spans at most two, :attr:`extent` being under
        :data:`TILE`) are cut from it, map cell ``x`` at ``x % (2 TILE)`` along the first
        axis. A buffer of two slabs, used again for every slab, in place of the whole map:
        a room's map is hundreds of MB, and on a machine whose fresh pages are dear its
        first writes cost as much as the network."""
        if self.extent > TILE:
            raise ValueError(f"a front of {self.extent} cells spans more than two slabs of "
                             f"{TILE}")
        first = cells[:, 0] // TILE
        last = (cells[:, 0] + self.extent - 1) // TILE
        rank = np.empty(len(order), np.int64)
        rank[order] = np.arange(len(order))
        _, ty, tz = self.tiles
        buf = np.empty((2 * TILE, ty * TILE, tz * TILE, self.encoder.front_channels),
                       np.float32)
        block = np.empty((GROUP, 1, *[self.step * (TILE + self.halo - 1) + 2] * 3),
                         np.float32)
        for i in range(int(first.min()), int(last.max()) + 1):
            todo = np.argwhere(need[i])
            # slab i into half i % 2 (over slab i - 2): map cell x lies at x % (2 TILE)
            self._compute_tiles(np.column_stack([np.full(len(todo), i), todo]), buf,
                                np.array([(i - i % 2) * TILE, 0, 0]), block)
            rows = np.flatnonzero(last == i)
            rows = rows[np.argsort(rank[rows], kind="stable")]
            for s in range(0, len(rows), batch):
                part = rows[s:s + batch]
                out[part] = back(self.fronts(cells[part], buf, ring=True)).float().cpu().numpy()

    def _input_into(self, block: np.ndarray, first: np.ndarray) -> None:
        """The front's input for the map cells from ``first`` on, into ``block`` (filled
        with 1 by the caller: what lies beyond the volume stays unobserved)."""
        read_box(self.array, self.volume.offset, block,
                 np.array(self.phase) + self.step * first)  # from the first input voxel

    def _box(self, lo: np.ndarray, n: np.ndarray) -> np.ndarray:
        """The front's map cells ``lo`` to ``lo + n`` (exclusive), in one call."""
        span = self.step * (n + self.halo - 1) + 2
        block = np.ones((1, 1, *(int(x) for x in span)), np.float32)
        self._input_into(block[0, 0], lo)
        with torch.inference_mode():
            out = self.encoder.front(torch.from_numpy(block).to(device_of(self.encoder)),
                                     self.step)
        return out[0].permute(1, 2, 3, 0).float().cpu().numpy()

    def _needed(self, cells: np.ndarray) -> np.ndarray:
        """The tiles that the fronts starting at ``cells`` cover: ``(X, Y, Z)`` booleans
        over the map's :attr:`tiles`."""
        lo = cells // TILE
        hi = (cells + self.extent - 1) // TILE
        need = np.zeros(self.tiles, bool)
        for dx in range(int((hi - lo)[:, 0].max()) + 1):
            for dy in range(int((hi - lo)[:, 1].max()) + 1):
                for dz in range(int((hi - lo)[:, 2].max()) + 1):
                    t = np.minimum(lo + [dx, dy, dz], hi)
                    need[t[:, 0], t[:, 1], t[:, 2]] = True
        return need

    def _compute_tiles(self, todo: np.ndarray, dest: np.ndarray, origin: np.ndarray,
                       block: np.ndarray) -> None:
        """Compute the tiles ``todo (T, 3)`` into ``dest``, whose first cell is the map's
        cell ``origin``, GROUP at a time through ``block`` (``(GROUP, 1, span, span,
        span)``, the tiles' input: a batch of several tiles makes the most of the CPU)."""
        if len(todo) == 0:
            return
        dev = device_of(self.encoder)
        with torch.inference_mode():
            for g in range(0, len(todo), GROUP):
                group = todo[g:g + GROUP]
                part = block[:len(group)]  # (each tile's values do not depend on its batch)
                part.fill(1.0)  # outside the volume: unobserved
                for i, t in enumerate(group):
                    self._input_into(part[i, 0], t * TILE)
                out = self.encoder.front(torch.from_numpy(part).to(dev), self.step)
                out = out.permute(0, 2, 3, 4, 1).float().cpu().numpy()
                for i, t in enumerate(group):
                    c = t * TILE - origin
                    dest[c[0]:c[0] + TILE, c[1]:c[1] + TILE, c[2]:c[2] + TILE] = out[i]

    def fronts(self, cells: np.ndarray, src: np.ndarray, ring: bool = False) -> torch.Tensor:
        """The fronts of the patches starting at cells ``cells (N, 3)`` of ``src`` (an array
        of map cells ``(X, Y, Z, C)``): ``(N, C, S, S, S)``. With ``ring``, the first axis
        wraps: cell ``x`` lies at ``x % X`` (the buffer of :meth:`_slab_backs`).

        One gather of the fronts' cells (rows of ``C`` channels) from the flat array: a
        third or less of the time of a strided copy per front
        (``benchmarks/bench_dense_ops.py``)."""
        s, d = self.side, self.spacing
        src = np.ascontiguousarray(src)
        X, Y, Z, C = src.shape
        c = np.asarray(cells, np.int64).reshape(-1, 3)
        steps = d * np.arange(s)
        x = c[:, :1] + steps  # (N, S)
        if ring:
            x %= X
        yz = (c[:, 1] * Z + c[:, 2])[:, None, None] + (steps[:, None] * Z + steps)  # (N, S, S)
        idx = (x * (Y * Z))[:, :, None, None] + yz[:, None]  # (N, S, S, S)
        out = np.take(src.reshape(-1, C), idx.reshape(-1), axis=0)
        return torch.from_numpy(out.reshape(len(c), s, s, s, C)).permute(0, 4, 1, 2, 3)


def turned_starts(starts: np.ndarray, shape: tuple[int, ...], side: int, turn: int
                  ) -> tuple[np.ndarray, tuple[int, int, int]]:
    """Where the crops of side ``side`` starting at voxels ``starts (N, 3)`` of a volume of
    ``shape`` lie once the volume is turned by ``turn`` quarter turns about its last axis
    (``torch.rot90(volume, turn, (0, 1))``): the crops of the turned volume that equal the
    turned crops (``torch.rot90(crop, turn, (0, 1))``), and the turned volume's shape."""
    s = np.array(starts, np.int64).reshape(-1, 3)
    x, y, z = (int(n) for n in shape)
    for _ in range(int(turn) % 4):
        # one quarter turn: element (i, j) of the turned array is element (j, Y - 1 - i)
        s = np.stack([y - side - s[:, 1], s[:, 0], s[:, 2]], axis=1)
        x, y = y, x
    return s, (x, y, z)


def front_map(encoder: SingleScaleEncoder, sampler: PatchSampler, points: np.ndarray,
              turn: int = 0) -> tuple[FrontMap, np.ndarray] | None:
    """A new front map of ``encoder`` over the sampler's volume, turned by ``turn`` quarter
    turns about the vertical (the map of patches turned as
    :meth:`~rio3d.descriptors.learned.LearnedDescriptor.compute_turned` turns them), and
    the map cells of lattice ``points``; None where their patches are not plain crops at a
    step of 1 or 2 voxels (then dense evaluation would not be exact)."""
    plan = sampler.lattice_crops(points)
    step = int(round(LATTICE / sampler.volume.voxel_size))
    if plan is None or step not in (1, 2) or abs(step * sampler.volume.voxel_size
                                                 - LATTICE) > 1e-9:
        return None
    vol, starts = plan
    if turn % 4:
        starts, _ = turned_starts(starts, tuple(vol.shape), sampler.res, turn)
    phase = starts[0] % step
    if (starts % step != phase).any():
        return None
    fmap = FrontMap(encoder, vol, step, tuple(int(x) for x in phase), turn % 4)
    return fmap, fmap.index(starts)
