"""TSDF fusion of RGB-D frames (Open3D's voxel block grid), to meshes and dense volumes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import open3d.core as o3c

from rio3d.geometry.transforms import invert_transform
from rio3d.volumes.tsdf import TSDFVolume


@dataclass
class FusionConfig:
    """Settings of a TSDF fusion.

    Attributes:
        voxel_size: metres.
        truncation: truncation distance in metres (at least two voxels).
        depth_max: depth beyond this is ignored (metres).
        block_count: initial number of 16^3 voxel blocks (grows as needed).
    """

    voxel_size: float = 0.02
    truncation: float = 0.06
    depth_max: float = 4.5
    block_count: int = 1000


class Fusion:
    """Integrates frames one at a time; then extracts a mesh or samples the TSDF."""

    def __init__(self, cfg: FusionConfig, with_color: bool = True) -> None:
        self.cfg = cfg
        self.with_color = with_color
        names = ("tsdf", "weight", "color") if with_color else ("tsdf", "weight")
        dtypes = (o3c.float32,) * len(names)
        channels = ((1), (1), (3)) if with_color else ((1), (1))
        self.grid = o3d.t.geometry.VoxelBlockGrid(
            attr_names=names, attr_dtypes=dtypes, attr_channels=channels,
            voxel_size=cfg.voxel_size, block_resolution=16, block_count=cfg.block_count,
            device=o3c.Device("CPU:0"))
        self.frames = 0

    @property
    def trunc_multiplier(self) -> float:
        return max(self.cfg.truncation / self.cfg.voxel_size, 2.0)

    def integrate(self, depth_m: np.ndarray, K: np.ndarray, cam_to_world: np.ndarray,
                  color: np.ndarray | None = None, color_K: np.ndarray | None = None) -> None:
        """Fuse one depth frame (metres, 0 = invalid) seen from ``cam_to_world``.

        A frame with (almost) no valid depth within range is skipped.
        """
        mm = np.rint(np.asarray(depth_m, dtype=np.float64) * 1000).astype(np.uint16)
        if np.count_nonzero((mm > 0) & (mm < 1000 * self.cfg.depth_max - 10)) < 10:
            return
        depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(mm)))
        intr = o3c.Tensor(np.asarray(K, dtype=np.float64)[:3, :3])
        extr = o3c.Tensor(invert_transform(cam_to_world))
        m = self.trunc_multiplier
        try:
            blocks = self.grid.compute_unique_block_coordinates(depth, intr, extr, 1000.0,
                                                                self.cfg.depth_max, m)
        except RuntimeError:  # Open3D found no voxel block to touch: nothing to fuse
            return
        if self.with_color:
            if color is None:
                raise ValueError("this fusion keeps colour: pass a colour image")
            c = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(
                np.asarray(color, np.uint8))))
            cintr = intr if color_K is None else o3c.Tensor(np.asarray(color_K, np.float64)[:3,
                                                                                            :3])
            self.grid.integrate(blocks, depth, c, intr, cintr, extr, 1000.0, self.cfg.depth_max,
                                m)
        else:
            self.grid.integrate(blocks, depth, intr, extr, 1000.0, self.cfg.depth_max, m)
        self.frames += 1

    def volume(self, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> TSDFVolume:
        """The fused TSDF as a dense :class:`TSDFVolume` (over ``bounds`` or everything
        observed). Deterministic: the fused values do not depend on the thread count."""
        vs = self.cfg.voxel_size
        coords, flat = self.grid.voxel_coordinates_and_flattened_indices()
        idx = flat.numpy()
        w = self.grid.attribute("weight").reshape((-1,)).numpy()[idx]
        # only the observed voxels go on (most of each allocated 16^3 block is not)
        seen = np.flatnonzero(w > 0)
        xyz = coords.numpy()[seen].astype(np.float64)
        idx, w = idx[seen], w[seen]
        if bounds is None:
            if len(seen) == 0:
                raise ValueError("nothing was fused")
            lo, hi = xyz.min(axis=0), xyz.max(axis=0)
        else:
            lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
        origin = np.floor(lo / vs + 1e-6) * vs
        shape = tuple(int(x) for x in np.floor((hi - origin) / vs + 1e-6) + 1)
        ijk = np.rint((xyz - origin) / vs).astype(np.int64)
        ok = np.all((ijk >= 0) & (ijk < np.asarray(shape)), axis=1)
        flat_ijk = np.ravel_multi_index(tuple(ijk[ok].T), shape)
        tsdf = np.ones(shape, np.float32)
        weight = np.zeros(shape, np.float32)
        tsdf.reshape(-1)[flat_ijk] = self.grid.attribute("tsdf").reshape((-1,)).numpy()[idx[ok]]
        weight.reshape(-1)[flat_ijk] = w[ok]
        color = None
        if self.with_color:
            col = self.grid.attribute("color").reshape((-1, 3)).numpy()[idx[ok]]
            color = np.zeros((*shape, 3), np.uint8)
            color.reshape(-1, 3)[flat_ijk] = np.clip(np.rint(col), 0, 255).astype(np.uint8)
        return TSDFVolume(tsdf, origin, vs, self.cfg.truncation, weight, color)

    def mesh(self, weight_threshold: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The fused surface ``(vertices, faces, colours uint8)`` by marching cubes over the
        voxels observed more than ``weight_threshold`` times (deterministic)."""
        return self.volume().mesh(weight_threshold)


def fuse_sequence(seq, voxel_size: float, truncation: float,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None, every: int = 1,
                  frames: list[int] | None = None) -> TSDFVolume:
    """Fuse (some of) the depth frames of a :class:`~rio3d.dataset.Sequence` into a TSDF."""
    fu = Fusion(FusionConfig(voxel_size, truncation), with_color=False)
    K = seq.info.depth_K()
    ids = frames if frames is not None else seq.frame_ids[::every]
    for i in ids:
        fu.integrate(seq.depth(i), K, seq.pose(i))
    return fu.volume(bounds)
