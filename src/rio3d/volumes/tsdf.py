"""Dense truncated signed distance volumes.

A :class:`TSDFVolume` holds the TSDF normalised to [-1, 1] (distance / truncation; positive
in front of the surface, 1 where nothing was observed) on a regular grid: voxel ``(i, j, k)``
is centred at ``origin + (i, j, k) * voxel_size``. It is made either by fusing depth frames
(:mod:`rio3d.volumes.fusion`) or from a mesh or a point cloud alone (:func:`tsdf_from_points`,
:func:`tsdf_from_mesh`), so that scans without an RGB-D sequence work too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class TSDFVolume:
    """A dense TSDF grid.

    Attributes:
        tsdf: ``(X, Y, Z)`` float32 in [-1, 1]; 1 where unobserved.
        origin: ``(3,)`` centre of voxel ``(0, 0, 0)`` in metres.
        voxel_size: edge length of a voxel (metres).
        truncation: the distance that maps to |TSDF| = 1 (metres).
        weight: ``(X, Y, Z)`` float32 observation weight (0 = unobserved), or None.
        color: ``(X, Y, Z, 3)`` uint8, or None.
    """

    tsdf: np.ndarray
    origin: np.ndarray
    voxel_size: float
    truncation: float
    weight: np.ndarray | None = None
    color: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.tsdf.shape)  # type: ignore[return-value]

    def world_to_index(self, points: np.ndarray) -> np.ndarray:
        """Continuous voxel coordinates of metric points."""
        return (np.asarray(points, dtype=np.float64) - self.origin) / self.voxel_size

    def index_to_world(self, ijk: np.ndarray) -> np.ndarray:
        return self.origin + np.asarray(ijk, dtype=np.float64) * self.voxel_size

    def sample(self, points: np.ndarray) -> np.ndarray:
        """Trilinear TSDF at metric points (1 outside the grid)."""
        from scipy.ndimage import map_coordinates

        q = self.world_to_index(points).T
        return map_coordinates(self.tsdf, q, order=1, mode="constant", cval=1.0).astype(
            np.float32)

    def surface_mask(self, band: float = 0.5) -> np.ndarray:
        """Voxels near the surface: observed and with |TSDF| below ``band``."""
        m = np.abs(self.tsdf) < band
        if self.weight is not None:
            m &= self.weight > 0
        return m

    def mesh(self, weight_threshold: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Marching cubes of the zero level: ``(vertices, faces, colours uint8)``.

        Only cubes whose eight corners are observed (weight above ``weight_threshold``) and
        not truncated contribute, which avoids spurious surfaces at the band's edges. The
        result is deterministic.
        """
        from skimage.measure import marching_cubes

        valid = np.abs(self.tsdf) < 0.999
        if self.weight is not None:
            valid &= self.weight > weight_threshold
        cube = np.zeros_like(valid)
        c = valid[:-1, :-1, :-1].copy()
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    if dx or dy or dz:
                        c &= valid[dx:dx + valid.shape[0] - 1, dy:dy + valid.shape[1] - 1,
                                   dz:dz + valid.shape[2] - 1]
        cube[:-1, :-1, :-1] = c
        if not cube.any():
            return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8)
        v, f, _, _ = marching_cubes(self.tsdf, level=0.0, mask=cube, allow_degenerate=False)
        faces = f.astype(np.int64)  # oriented towards increasing TSDF: the free side
        verts = self.origin + v.astype(np.float64) * self.voxel_size
        if self.color is not None:
            ijk = np.clip(np.rint(v).astype(np.int64), 0, np.array(self.shape) - 1)
            colors = self.color[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        else:
            colors = np.full((len(verts), 3), 160, np.uint8)
        return verts, faces, colors


def grid_for_bounds(lo: np.ndarray, hi: np.ndarray, voxel_size: float, margin: float
                    ) -> tuple[np.ndarray, tuple[int, int, int]]:
    """Origin (snapped to the voxel grid) and shape of a grid covering a box with margin."""
    lo = np.floor((np.asarray(lo) - margin) / voxel_size) * voxel_size
    hi = np.asarray(hi) + margin
    shape = tuple(int(x) for x in np.ceil((hi - lo) / voxel_size) + 1)
    return lo, shape  # type: ignore[return-value]


def tsdf_from_points(points: np.ndarray, normals: np.ndarray | None, voxel_size: float,
                     truncation: float, bounds: tuple[np.ndarray, np.ndarray] | None = None,
                     spacing: float | None = None) -> TSDFVolume:
    """The TSDF of a surface given as dense points (with normals for the sign).

    For every voxel within the truncation band of a point, the distance to the nearest point
    (less half the sampling ``spacing``, the expected distance to the surface between
    samples) is signed by the side of that point's normal. Without normals the volume is
    unsigned, which the learned descriptors (they see ``1 - |TSDF|``) and the keypoint
    detector (a structure tensor) do not mind.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        raise ValueError("no points to compute a TSDF from")
    if bounds is None:
        bounds = (pts.min(axis=0), pts.max(axis=0))
    origin, shape = grid_for_bounds(bounds[0], bounds[1], voxel_size, truncation + voxel_size)
    # candidate voxels: those within the band of some point
    band = int(np.ceil(truncation / voxel_size))
    base = np.rint((pts - origin) / voxel_size).astype(np.int64)
    base = np.unique(base, axis=0)
    rng_ = np.arange(-band, band + 1)
    offs = np.stack(np.meshgrid(rng_, rng_, rng_, indexing="ij"), -1).reshape(-1, 3)
    offs = offs[np.linalg.norm(offs, axis=1) <= band + 0.5]
    shape_arr = np.array(shape)
    key = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    chunks = []
    for o in offs:
        ijk = base + o
        ok = np.all((ijk >= 0) & (ijk < shape_arr), axis=1)
        chunks.append(ijk[ok] @ key)
    cand = np.unique(np.concatenate(chunks))
    ijk = np.stack([cand // key[0], (cand // key[1]) % shape[1], cand % shape[2]], axis=1)
    centres = origin + ijk * voxel_size
    tree = cKDTree(pts)
    dist, nn = tree.query(centres, k=1, distance_upper_bound=truncation * 1.5, workers=-1)
    ok = np.isfinite(dist)
    half = 0.5 * (spacing if spacing is not None else 0.0)
    d = np.maximum(dist[ok] - half, 0.0)
    if normals is not None:
        n = np.asarray(normals, dtype=np.float64)[nn[ok]]
        side = np.einsum("ij,ij->i", centres[ok] - pts[nn[ok]], n)
        d = np.where(side < 0, -d, d)
    tsdf = np.ones(shape, np.float32)
    weight = np.zeros(shape, np.float32)
    sel = ijk[ok]
    tsdf[sel[:, 0], sel[:, 1], sel[:, 2]] = np.clip(d / truncation, -1, 1)
    weight[sel[:, 0], sel[:, 1], sel[:, 2]] = 1.0
    return TSDFVolume(tsdf, origin, voxel_size, truncation, weight)


def sample_mesh_surface(vertices: np.ndarray, faces: np.ndarray, spacing: float,
                        seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points covering a triangle mesh at about ``spacing`` apart, with face normals."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    e1 = v[f[:, 1]] - v[f[:, 0]]
    e2 = v[f[:, 2]] - v[f[:, 0]]
    cr = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    nrm = cr / np.maximum(2 * area[:, None], 1e-12)
    counts = np.floor(area / (spacing * spacing) + np.random.default_rng(seed).random(len(f)))
    counts = counts.astype(np.int64)
    tri = np.repeat(np.arange(len(f)), counts)
    rng = np.random.default_rng(seed)
    r1 = np.sqrt(rng.random(len(tri)))
    r2 = rng.random(len(tri))
    p = (v[f[tri, 0]] * (1 - r1)[:, None] + v[f[tri, 1]] * (r1 * (1 - r2))[:, None]
         + v[f[tri, 2]] * (r1 * r2)[:, None])
    # the vertices themselves too, so small triangles are never missed
    vn = np.zeros_like(v)
    np.add.at(vn, f[:, 0], cr)
    np.add.at(vn, f[:, 1], cr)
    np.add.at(vn, f[:, 2], cr)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    return np.concatenate([p, v[used]]), np.concatenate([nrm[tri], vn[used]])


def tsdf_from_mesh(vertices: np.ndarray, faces: np.ndarray, voxel_size: float,
                   truncation: float, bounds: tuple[np.ndarray, np.ndarray] | None = None
                   ) -> TSDFVolume:
    """The TSDF of a triangle mesh (signed by its face orientation)."""
    spacing = voxel_size / 2
    pts, nrm = sample_mesh_surface(vertices, faces, spacing)
    return tsdf_from_points(pts, nrm, voxel_size, truncation, bounds, spacing=spacing)
