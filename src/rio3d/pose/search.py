"""A pose search that needs no correspondences: yaw and position, scored against the rescan.

Objects in rooms move mostly on the floor and on other furniture, and turn about the
vertical; the space of such poses is small enough to search exhaustively at a coarse step.
For each turn about the vertical (every ``yaw_step`` degrees) the object's points are splat
into a small grid, and their correlation with a field over the whole rescan gives the score
of every translation at once (by FFT):

- ``+1`` where the rescan has surface (its points, blurred over about a voxel);
- ``-free_weight`` where the rescan saw empty space: in front of its surfaces, along their
  normals, from 1.5 voxels to ``free_range`` (points behind a surface or outside the scan
  count neither way).

The score of a pose is thus the share of the object's points on the rescan's surface, less
the share in seen free space, as in the ``free-space`` verifier
(:mod:`rio3d.pose.verify`), at the grid's resolution. The best-scored poses, kept apart by
non-maximum suppression, are refined by ICP from a wide to a narrow correspondence distance
(the grid is coarse: a pose is off by up to half a voxel and half a yaw step), and passed on
as hypotheses; the re-localizer's verifier chooses among them and any RANSAC hypotheses.

It reads only the rescan's points and normals, so it works on meshes and on bare clouds, and
it never reads the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy.ndimage import gaussian_filter, maximum_filter

from rio3d.errors import UsageError
from rio3d.geometry.icp import icp_refine_many
from rio3d.geometry.rotations import rotation_angle_deg, rotation_z
from rio3d.geometry.transforms import make_transform


@dataclass
class SearchConfig:
    """Settings of the correspondence-free search.

    Attributes:
        voxel: the grid step of the translation search (metres).
        yaw_step: the step of the turn about the vertical (degrees).
        free_range: how far in front of a rescan surface space counts as seen empty.
        free_weight: the penalty per share of object points in seen free space.
        peaks_per_yaw: local maxima kept per yaw before the global choice.
        candidates: hypotheses refined by ICP and passed on, best first.
        min_distance: two hypotheses closer than this (metres) with yaws within two steps
            are one (non-maximum suppression).
        icp_distances: the ICP correspondence distances, wide to narrow (metres).
        max_target_points: rescan points used to build the field (a subsample beyond).
        margin: in a combination, the search's pose replaces the descriptors' only where the
            verifier scores it (refined) at least this much higher; the search's poses often
            fit the rescan's surface nearly as well in a wrong place, while a descriptor's
            pose also has its matches for it. Chosen on development data
            (docs/benchmarks.md).
    """

    voxel: float = 0.08
    yaw_step: float = 10.0
    free_range: float = 0.4
    free_weight: float = 1.0
    peaks_per_yaw: int = 3
    candidates: int = 8
    min_distance: float = 0.2
    icp_distances: tuple[float, ...] = (0.15, 0.05)
    max_target_points: int = 60000
    margin: float = 0.3

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse values out of range (:class:`~rio3d.errors.UsageError`)."""
        for name in ("voxel", "yaw_step", "free_range", "peaks_per_yaw", "candidates",
                     "min_distance", "max_target_points"):
            if not getattr(self, name) > 0:
                raise UsageError(f"SearchConfig.{name} must be above 0")
        if self.free_weight < 0 or self.margin < 0 or not all(d > 0 for d in
                                                               self.icp_distances):
            raise UsageError("SearchConfig.free_weight and .margin must not be negative and "
                             ".icp_distances must be above 0")


class RescanField:
    """The rescan's surface-minus-free-space field on a grid, with its FFTs by size."""

    def __init__(self, points: np.ndarray, normals: np.ndarray, cfg: SearchConfig,
                 surface: np.ndarray | None = None) -> None:
        """``surface``: which points count as surface an object may lie on (the change
        masks' unexplained points); all of them mark the free space in front of them.
        None: every point."""
        P = np.asarray(points, np.float64)
        N = np.asarray(normals, np.float64)
        S = np.ones(len(P), bool) if surface is None else np.asarray(surface, bool)
        if len(P) > cfg.max_target_points:  # an even subsample, the same for a seed-free run
            step = int(np.ceil(len(P) / cfg.max_target_points))
            P, N, S = P[::step], N[::step], S[::step]
        v = cfg.voxel
        self.voxel = v
        self.origin = P.min(axis=0) - 2 * v
        self.shape = tuple(int(x) for x in np.ceil((P.max(axis=0) + 2 * v - self.origin) / v)
                           + 1)
        occ = np.zeros(self.shape, np.float32)
        idx = self._index(P)
        occ[idx[:, 0], idx[:, 1], idx[:, 2]] = 1.0
        allowed = np.zeros(self.shape, np.float32)
        allowed[idx[S, 0], idx[S, 1], idx[S, 2]] = 1.0
        # a point's surface spreads over about a voxel; the field saturates at 1
        peak = gaussian_filter(np.pad(np.ones((1, 1, 1), np.float32), 2), 0.6)[2, 2, 2]
        surface = np.minimum(gaussian_filter(allowed, 0.6) / peak, 1.0)
        free = np.zeros(self.shape, bool)
        for d in np.arange(1.5 * v, cfg.free_range + 1e-9, 0.5 * v):
            j = self._index(P + d * N, clip=False)
            ok = np.all((j >= 0) & (j < np.array(self.shape)), axis=1)
            free[j[ok, 0], j[ok, 1], j[ok, 2]] = True
        near = maximum_filter(occ, size=3) > 0
        self.field = (surface - cfg.free_weight * (free & ~near)).astype(np.float32)
        self._ffts: dict[tuple[int, ...], np.ndarray] = {}

    def _index(self, points: np.ndarray, clip: bool = True) -> np.ndarray:
        i = np.floor((points - self.origin) / self.voxel + 0.5).astype(np.int64)
        return np.clip(i, 0, np.array(self.shape) - 1) if clip else i

    def fft(self, pad: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
        """The FFT of the field padded by ``pad`` voxels on both sides of each axis (and up
        to a fast FFT size at the end), and the padded shape (remembered per padding)."""
        size = tuple(scipy.fft.next_fast_len(s + 2 * p, real=True)
                     for s, p in zip(self.shape, pad, strict=True))
        if pad not in self._ffts:
            padded = np.zeros(size, np.float32)
            padded[tuple(slice(p, p + s) for s, p in zip(self.shape, pad, strict=True))] = \
                self.field
            self._ffts[pad] = scipy.fft.rfftn(padded, workers=1)
        return self._ffts[pad], size


def _splat(points: np.ndarray, lo: np.ndarray, voxel: float, shape: tuple[int, ...]
           ) -> np.ndarray:
    """Points splat into a grid with trilinear weights, summing to 1."""
    g = np.zeros(shape, np.float32)
    u = (points - lo) / voxel
    i0 = np.floor(u).astype(np.int64)
    f = u - i0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (np.where(dx, f[:, 0], 1 - f[:, 0]) * np.where(dy, f[:, 1], 1 - f[:, 1])
                     * np.where(dz, f[:, 2], 1 - f[:, 2]))
                j = i0 + np.array([dx, dy, dz])
                np.add.at(g, (j[:, 0], j[:, 1], j[:, 2]), w.astype(np.float32))
    return g / max(float(g.sum()), 1e-12)


def search_poses(object_points: np.ndarray, field: RescanField, cfg: SearchConfig
                 ) -> list[tuple[np.ndarray, float]]:
    """The best coarse poses of an object: ``[(4x4 object-to-rescan transform, grid
    score), ...]``, best first, at most ``peaks_per_yaw`` per yaw (not yet refined)."""
    P = np.asarray(object_points, np.float64)
    if len(P) == 0:
        return []
    c = P.mean(axis=0)
    Q = P - c
    v = field.voxel
    r = float(np.sqrt((Q[:, :2] ** 2).sum(axis=1).max())) + v
    lo = np.array([-r, -r, Q[:, 2].min() - v])
    hi = np.array([r, r, Q[:, 2].max() + v])
    shape = tuple(int(x) for x in np.ceil((hi - lo) / v) + 2)
    F, size = field.fft(shape)
    yaws = np.radians(np.arange(0.0, 360.0, cfg.yaw_step))
    out = []
    pad = np.array(shape)
    n_valid = [size[k] - shape[k] + 1 for k in range(3)]
    for a in yaws:
        R = rotation_z(a)
        g = _splat(Q @ R.T, lo, v, shape)
        # correlation: score[t] = sum_x g[x] * field_padded[x + t]
        G = scipy.fft.rfftn(g, s=size, workers=1)
        score = scipy.fft.irfftn(F * np.conj(G), s=size, workers=1)
        valid = score[:n_valid[0], :n_valid[1], :n_valid[2]].ravel()
        # the best voxels, then the local maxima among them (one per neighbourhood)
        m = min(len(valid), 64 * cfg.peaks_per_yaw)
        top = np.argpartition(-valid, m - 1)[:m]
        top = top[np.argsort(-valid[top], kind="stable")]
        cells = np.stack(np.unravel_index(top, n_valid), axis=1)
        chosen: list[int] = []
        for k in range(len(top)):
            if valid[top[k]] <= 0:
                break
            if any(np.abs(cells[k] - cells[j]).max() <= 1 for j in chosen):
                continue
            chosen.append(k)
            if len(chosen) >= cfg.peaks_per_yaw:
                break
        for k in chosen:
            # grid index t of the object grid's corner lo in the padded field
            centre = field.origin + (cells[k] - pad) * v - lo
            out.append((make_transform(R, centre - R @ c), float(valid[top[k]])))
    out.sort(key=lambda x: -x[1])
    return out


def _same(a: np.ndarray, b: np.ndarray, min_distance: float, max_yaw: float) -> bool:
    if np.linalg.norm(a[:3, 3] - b[:3, 3]) >= min_distance:
        return False
    return rotation_angle_deg(a[:3, :3].T @ b[:3, :3]) <= max_yaw


def search_hypotheses(object_points: np.ndarray, field: RescanField, target_points: np.ndarray,
                      target_normals: np.ndarray, cfg: SearchConfig, tree=None
                      ) -> list[np.ndarray]:
    """The search's hypotheses for one object: the best coarse poses, kept apart, each
    refined by ICP against the rescan (wide, then narrow), best coarse score first."""
    coarse = search_poses(object_points, field, cfg)
    kept: list[np.ndarray] = []
    for T, _ in coarse:
        if any(_same(T, K, cfg.min_distance, 2 * cfg.yaw_step) for K in kept):
            continue
        kept.append(T)
        if len(kept) >= cfg.candidates:
            break
    for d in cfg.icp_distances:  # every hypothesis wide, then every one narrow
        kept = [T for T, _ in icp_refine_many(object_points, target_points, target_normals,
                                              kept, d, tree=tree)]
    return kept


def search_field(geometry, cfg: SearchConfig, surface: np.ndarray | None = None
                 ) -> RescanField:
    """The search field of a rescan's geometry (:class:`~rio3d.volumes.scene.SceneGeometry`),
    built once per geometry, settings and ``surface`` mask over its cloud (see
    :class:`RescanField`) and kept in its cache."""
    from rio3d.utils.config import config_to_dict

    mask = None if surface is None else np.packbits(np.asarray(surface, bool)).tobytes()
    key = ("search-field", repr(sorted(config_to_dict(cfg).items())), mask)
    if key not in geometry.cache:
        pts, nrm = geometry.cloud()
        geometry.cache[key] = RescanField(pts, nrm, cfg, surface)
    return geometry.cache[key]
