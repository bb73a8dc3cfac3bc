"""Harris 3D keypoints on a TSDF volume.

The response is the 3D Harris measure of the structure tensor of the TSDF gradient,
``det(M) - k trace(M)^3`` with ``M`` the Gaussian-smoothed outer product of the gradient: it
is high where the surface bends in every direction (corners, legs, edges meeting) and low on
planes and straight edges. Keypoints are its local maxima (non-maximum suppression within a
radius), only near the surface, strongest first, capped in number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter, maximum_filter

from rio3d.volumes.tsdf import TSDFVolume


def uniform_keypoints(points: np.ndarray, spacing: float, max_points: int | None = None,
                      seed: int = 0) -> np.ndarray:
    """Keypoints spread evenly over a surface: one per occupied cell of a grid of the given
    spacing (the point nearest the cell's centroid), as in 3DMatch-style registration.

    Repeatable by construction: any surface point has a keypoint within about half a cell.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return pts.reshape(0, 3)
    inv = cell_index(pts, spacing)
    n = inv.max() + 1
    counts = np.bincount(inv, minlength=n)
    cen = np.stack([np.bincount(inv, pts[:, k], n) for k in range(3)], axis=1)
    cen /= counts[:, None]
    d = np.linalg.norm(pts - cen[inv], axis=1)
    # per cell the point nearest its centroid, the first of them on a tie
    nearest = np.full(n, np.inf)
    np.minimum.at(nearest, inv, d)
    cand = np.flatnonzero(d == nearest[inv])
    first = cand[np.unique(inv[cand], return_index=True)[1]]
    kp = pts[first]
    return kp[capped_rows(len(kp), max_points, seed)]


def cell_index(points: np.ndarray, spacing: float) -> np.ndarray:
    """The occupied cell of each point on a grid of the given spacing, numbered
    ``0..cells-1`` in the lexicographic order of the cells' integer coordinates."""
    cell = np.floor(np.asarray(points, np.float64) / spacing).astype(np.int64)
    cell -= cell.min(axis=0)
    size = cell.max(axis=0) + 1
    if float(np.prod(size.astype(np.float64))) < 2.0 ** 62:
        key = (cell[:, 0] * size[1] + cell[:, 1]) * size[2] + cell[:, 2]
        return np.unique(key, return_inverse=True)[1].reshape(-1)
    return np.unique(cell, axis=0, return_inverse=True)[1].reshape(-1)


def capped_rows(n: int, max_points: int | None, seed: int = 0) -> np.ndarray:
    """The sorted rows of a seeded random choice of at most ``max_points`` of ``n`` (all of
    them when they fit, or without a cap)."""
    if max_points is None or n <= max_points:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, max_points, replace=False))


@dataclass
class HarrisConfig:
    """Harris 3D settings.

    Attributes:
        sigma: smoothing of the structure tensor, in voxels.
        k: the Harris constant (below 1/27, a perfect corner scores positive).
        nms_radius: non-maximum suppression radius in metres.
        surface_band: only voxels with |TSDF| below this are candidates.
        max_scene: keypoints kept over a whole scan.
        max_object: keypoints kept on one object.
        min_object: an object with fewer Harris keypoints is topped up with points spread over
            its labelled vertices (small and smooth objects still get correspondences).
    """

    sigma: float = 1.0
    k: float = 0.01
    nms_radius: float = 0.06
    surface_band: float = 0.6
    max_scene: int = 4000
    max_object: int = 300
    min_object: int = 40


def harris_response(volume: TSDFVolume, cfg: HarrisConfig | None = None) -> np.ndarray:
    """The Harris 3D response on the volume's grid (float32, 0 away from the surface)."""
    cfg = cfg or HarrisConfig()
    t = volume.tsdf.astype(np.float32)
    gx, gy, gz = np.gradient(t)
    g = (gx, gy, gz)
    M = {}
    for i in range(3):
        for j in range(i, 3):
            M[i, j] = gaussian_filter(g[i] * g[j], cfg.sigma, mode="nearest", truncate=2.5)
    del gx, gy, gz, g
    det = (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] ** 2)
           - M[0, 1] * (M[0, 1] * M[2, 2] - M[1, 2] * M[0, 2])
           + M[0, 2] * (M[0, 1] * M[1, 2] - M[1, 1] * M[0, 2]))
    tr = M[0, 0] + M[1, 1] + M[2, 2]
    resp = det - cfg.k * tr ** 3
    resp[~volume.surface_mask(cfg.surface_band)] = 0.0
    return resp.astype(np.float32)


def _nms(resp: np.ndarray, radius_vox: int, candidates: np.ndarray | None = None
         ) -> np.ndarray:
    """Indices ``(K, 3)`` of positive local maxima, strongest first."""
    size = 2 * radius_vox + 1
    peak = (resp == maximum_filter(resp, size=size, mode="constant")) & (resp > 0)
    if candidates is not None:
        peak &= candidates
    ijk = np.argwhere(peak)
    order = np.argsort(-resp[peak], kind="stable")
    return ijk[order]


def detect_keypoints(volume: TSDFVolume, response: np.ndarray, cfg: HarrisConfig | None = None,
                     region: np.ndarray | None = None, max_points: int | None = None
                     ) -> np.ndarray:
    """Harris keypoints ``(K, 3)`` in metres (voxel centres), strongest first.

    Args:
        volume, response: the volume and its :func:`harris_response`.
        region: optional boolean grid restricting the keypoints (an object's voxels).
        max_points: cap (default ``cfg.max_scene``).
    """
    cfg = cfg or HarrisConfig()
    r = max(1, int(round(cfg.nms_radius / volume.voxel_size)))
    resp = np.where(region, response, 0.0) if region is not None else response
    ijk = _nms(resp, r)
    cap = cfg.max_scene if max_points is None else max_points
    return volume.index_to_world(ijk[:cap])


def region_of_points(volume: TSDFVolume, points: np.ndarray, radius: float) -> np.ndarray:
    """Boolean grid of the voxels within ``radius`` of any of the points."""
    from scipy.ndimage import binary_dilation

    mask = np.zeros(volume.shape, bool)
    ijk = np.rint(volume.world_to_index(points)).astype(np.int64)
    ok = np.all((ijk >= 0) & (ijk < np.array(volume.shape)), axis=1)
    ijk = ijk[ok]
    mask[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    n = int(np.ceil(radius / volume.voxel_size))
    if n > 0:
        r = np.arange(-n, n + 1)
        ball = (r[:, None, None] ** 2 + r[None, :, None] ** 2 + r[None, None, :] ** 2) <= n * n
        lo = np.maximum(ijk.min(axis=0) - n - 1, 0) if len(ijk) else np.zeros(3, int)
        hi = np.minimum(ijk.max(axis=0) + n + 2, volume.shape) if len(ijk) else np.zeros(3, int)
        sub = tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))
        mask[sub] = binary_dilation(mask[sub], structure=ball)
    return mask


def farthest_points(points: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points spread over a set by farthest-point sampling (deterministic per seed)."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) <= n:
        return pts.copy()
    rng = np.random.default_rng(seed)
    chosen = [int(rng.integers(len(pts)))]
    d = np.linalg.norm(pts - pts[chosen[0]], axis=1)
    for _ in range(n - 1):
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(pts - pts[i], axis=1))
    return pts[chosen]


def object_keypoints(volume: TSDFVolume, response: np.ndarray, object_points: np.ndarray,
                     cfg: HarrisConfig | None = None) -> np.ndarray:
    """Keypoints of one object of a segmented scan, from its labelled vertices.

    Harris maxima within one voxel and a half of the object's vertices, capped at
    ``max_object``; topped up to ``min_object`` by farthest-point samples of its vertices,
    snapped to the voxel grid.
    """
    cfg = cfg or HarrisConfig()
    region = region_of_points(volume, object_points, 1.5 * volume.voxel_size)
    kp = detect_keypoints(volume, response, cfg, region, cfg.max_object)
    if len(kp) < cfg.min_object and len(object_points):
        extra = farthest_points(object_points, cfg.min_object - len(kp) + len(kp))
        extra = volume.index_to_world(np.rint(volume.world_to_index(extra)))
        if len(kp):
            d = np.linalg.norm(extra[:, None] - kp[None], axis=2).min(axis=1)
            extra = extra[d > 0.5 * cfg.nms_radius]
        kp = np.concatenate([kp, extra[: cfg.min_object - len(kp)]]) if len(kp) else \
            extra[: cfg.min_object]
    return kp


def refine_keypoints(volume: TSDFVolume, response: np.ndarray, points: np.ndarray,
                     radius: float) -> tuple[np.ndarray, np.ndarray]:
    """For each point, the strongest Harris response within ``radius`` in another volume.

    Returns:
        ``(refined points (N, 3), their responses (N,))``; a point whose neighbourhood has no
        positive response keeps its position with response 0.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = max(1, int(round(radius / volume.voxel_size)))
    r = np.arange(-n, n + 1)
    offs = np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    offs = offs[np.linalg.norm(offs, axis=1) <= n + 1e-9]
    base = np.rint(volume.world_to_index(pts)).astype(np.int64)
    cand = base[:, None, :] + offs[None]
    shape = np.array(volume.shape)
    inside = np.all((cand >= 0) & (cand < shape), axis=2)
    c = np.clip(cand, 0, shape - 1)
    vals = np.where(inside, response[c[..., 0], c[..., 1], c[..., 2]], -np.inf)
    best = np.argmax(vals, axis=1)
    bv = vals[np.arange(len(pts)), best]
    out = volume.index_to_world(cand[np.arange(len(pts)), best])
    keep = bv > 0
    out[~keep] = pts[~keep]
    return out, np.where(keep, bv, 0.0).astype(np.float32)
