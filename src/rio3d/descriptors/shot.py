"""SHOT, the Signature of Histograms of OrienTations (Tombari, Salti, Di Stefano 2010).

Written here because no maintained Python library provides it (PCL's bindings are not on
PyPI for current Pythons). For each keypoint:

1. A repeatable local reference frame: the eigenvectors of the distance-weighted covariance
   of the neighbours within the support radius, ``x`` the largest and ``z`` the smallest,
   each signed towards the majority of the neighbours, ``y = z x x``.
2. 32 spatial volumes of the support sphere in that frame (8 azimuth sectors, 2 elevations,
   2 radial shells), each holding an 11-bin histogram of the cosine between the neighbours'
   normals and the frame's ``z`` axis, filled with quadrilinear interpolation (cosine,
   azimuth, elevation, radius).
3. The 352 values, normalised to unit length.

The whole computation is vectorised over all (keypoint, neighbour) pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from rio3d.descriptors.base import check_points, check_voxel, descriptor_cloud
from rio3d.geometry.nearest import NearestTree
from rio3d.volumes.scene import SceneGeometry

N_AZ, N_EL, N_RAD, N_COS = 8, 2, 2, 11


def local_frames(points: np.ndarray, centres: np.ndarray, pair_c: np.ndarray,
                 pair_n: np.ndarray, radius: float) -> np.ndarray:
    """SHOT local reference frames ``(N, 3, 3)`` (rows x, y, z) from neighbour pairs."""
    n = len(centres)
    d = points[pair_n] - centres[pair_c]
    dist = np.linalg.norm(d, axis=1)
    w = np.maximum(radius - dist, 0.0)
    cov = np.zeros((n, 3, 3))
    outer = (w[:, None, None] * d[:, :, None] * d[:, None, :]).reshape(-1, 9)
    for k in range(9):
        cov.reshape(n, 9)[:, k] = np.bincount(pair_c, outer[:, k], minlength=n)
    wsum = np.bincount(pair_c, w, minlength=n)
    cov /= np.maximum(wsum, 1e-12)[:, None, None]
    _, vec = np.linalg.eigh(cov)  # ascending eigenvalues
    x = vec[:, :, 2]
    z = vec[:, :, 0]
    # sign disambiguation: point towards the majority of the neighbours
    for axis in (x, z):
        proj = np.einsum("ij,ij->i", d, axis[pair_c])
        votes = np.bincount(pair_c, np.sign(proj), minlength=n)
        axis[votes < 0] *= -1
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass
class SHOT:
    """The 352-dimensional SHOT descriptor on the scan's down-sampled cloud with normals.

    Attributes:
        radius: support radius in metres.
        min_neighbours: keypoints with fewer neighbours get a zero descriptor.
        voxel: the voxel of the cloud the histograms are taken over (metres); None: the
            scan's down-sampled cloud (``GeometryConfig.cloud_voxel``). A coarser cloud has
            fewer neighbours in the support, so it costs less.
    """

    radius: float = 0.2
    min_neighbours: int = 5
    voxel: float | None = None
    name: str = "shot"
    dim: int = 352

    def __post_init__(self) -> None:
        check_voxel("SHOT.voxel", self.voxel)

    def identity(self) -> list:
        """What the features depend on, beside the scan and the points (a cache key)."""
        ident = ["shot", self.radius, self.min_neighbours, self.dim]
        return ident if self.voxel is None else [*ident, ["voxel", self.voxel]]

    def compute(self, scene: SceneGeometry, points: np.ndarray) -> np.ndarray:
        pts, nrm, tree = descriptor_cloud(scene, self.voxel)
        return self.describe(pts, nrm, check_points(points), tree)

    def describe(self, cloud: np.ndarray, normals: np.ndarray, centres: np.ndarray,
                 tree: NearestTree | cKDTree | None = None) -> np.ndarray:
        """SHOT of ``centres`` over a cloud with normals (``tree``: any tree of the cloud
        with scipy's ``query_ball_point``)."""
        R = self.radius
        tree = tree or cKDTree(cloud)
        nbrs = tree.query_ball_point(centres, R, workers=-1)
        counts = np.array([len(x) for x in nbrs], np.int64)
        pair_c = np.repeat(np.arange(len(centres)), counts)
        pair_n = np.concatenate([np.asarray(x, np.int64) for x in nbrs]) if counts.sum() else \
            np.zeros(0, np.int64)
        d = cloud[pair_n] - centres[pair_c]
        dist = np.linalg.norm(d, axis=1)
        keep = dist > 1e-9
        pair_c, pair_n, d, dist = pair_c[keep], pair_n[keep], d[keep], dist[keep]
        n = len(centres)
        out = np.zeros((n, N_AZ * N_EL * N_RAD * N_COS), np.float64)
        if len(pair_c) == 0:
            return out.astype(np.float32)
        L = local_frames(cloud, centres, pair_c, pair_n, R)
        q = np.einsum("pij,pj->pi", L[pair_c], d)
        cosang = np.clip(np.einsum("ij,ij->i", normals[pair_n], L[pair_c, 2]), -1, 1)
        # bin coordinates (continuous, bin centres at integers)
        cb = (cosang + 1) / 2 * N_COS - 0.5
        az = np.arctan2(q[:, 1], q[:, 0]) % (2 * np.pi)
        ab = az / (2 * np.pi / N_AZ) - 0.5
        el = np.arcsin(np.clip(q[:, 2] / dist, -1, 1))
        eb = (el + np.pi / 2) / (np.pi / N_EL) - 0.5
        rb = dist / (R / N_RAD) - 0.5

        def split(x, nbins, circular):
            lo = np.floor(x)
            f = x - lo
            lo = lo.astype(np.int64)
            hi = lo + 1
            if circular:
                return [(lo % nbins, 1 - f), (hi % nbins, f)]
            w_lo = np.where(lo < 0, 0.0, 1 - f)
            w_hi = np.where(hi > nbins - 1, 0.0, f)
            w_lo = np.where(hi > nbins - 1, 1.0, w_lo)
            w_hi = np.where(lo < 0, 1.0, w_hi)
            return [(np.clip(lo, 0, nbins - 1), w_lo), (np.clip(hi, 0, nbins - 1), w_hi)]

        parts_c = split(cb, N_COS, False)
        parts_a = split(ab, N_AZ, True)
        parts_e = split(eb, N_EL, False)
        parts_r = split(rb, N_RAD, False)
        size = out.shape[1]
        flat = np.zeros(n * size)
        for ia, wa in parts_a:
            for ie, we in parts_e:
                for ir, wr in parts_r:
                    vol = (ia * N_EL + ie) * N_RAD + ir
                    for ic, wc in parts_c:
                        w = wa * we * wr * wc
                        idx = pair_c * size + vol * N_COS + ic
                        flat += np.bincount(idx, w, minlength=n * size)
        out = flat.reshape(n, size)
        nb = np.bincount(pair_c, minlength=n)
        norm = np.linalg.norm(out, axis=1, keepdims=True)
        out = np.where(norm > 0, out / np.maximum(norm, 1e-12), 0.0)
        out[nb < self.min_neighbours] = 0.0
        return out.astype(np.float32)
