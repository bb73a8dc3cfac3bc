"""Dense truncated signed distance volumes.

A :class:`TSDFVolume` holds the TSDF normalised to [-1, 1] (distance / truncation; positive
in front of the surface, 1 where nothing was observed) on a regular grid: voxel ``(i, j, k)``
is centred at ``origin + (i, j, k) * voxel_size``. It is made either by fusing depth frames
(:mod:`rio3d.volumes.fusion`) or from a mesh or a point cloud alone (:func:`tsdf_from_points`,
:func:`tsdf_from_mesh`), so that scans without an RGB-D sequence work too.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from rio3d.geometry.icp import corner_sums
from rio3d.geometry.nearest import NearestTree
from rio3d.utils.threads import thread_count, thread_pool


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

        Only cubes whose eight corners are observed (weight above ``weight_threshold``)
        contribute, which avoids surfaces between observed and unobserved space. The cubes
        are filtered after extraction (scikit-image's own mask splits the mesh into
        fragments). The result is deterministic.
        """
        from skimage.measure import marching_cubes

        if not np.any(self.tsdf < 0) or not np.any(self.tsdf > 0):
            return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8)
        v, f, _, _ = marching_cubes(self.tsdf, level=0.0, allow_degenerate=False)
        f = f.astype(np.int64)
        if self.weight is not None:
            valid = self.weight > weight_threshold
            cube = valid[:-1, :-1, :-1].copy()
            X, Y, Z = valid.shape
            for dx in (0, 1):
                for dy in (0, 1):
                    for dz in (0, 1):
                        if dx or dy or dz:
                            cube &= valid[dx:dx + X - 1, dy:dy + Y - 1, dz:dz + Z - 1]
            cell = np.floor(v[f].mean(axis=1)).astype(np.int64)
            cell = np.clip(cell, 0, np.array(cube.shape) - 1)
            f = f[cube[cell[:, 0], cell[:, 1], cell[:, 2]]]
        used = np.unique(f)
        remap = np.full(len(v), -1, np.int64)
        remap[used] = np.arange(len(used))
        v, f = v[used], remap[f]
        verts = self.origin + v.astype(np.float64) * self.voxel_size
        if self.color is not None:
            ijk = np.clip(np.rint(v).astype(np.int64), 0, np.array(self.shape) - 1)
            colors = self.color[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        else:
            colors = np.full((len(verts), 3), 160, np.uint8)
        return verts, f, colors  # faces oriented towards increasing TSDF: the free side


def grid_for_bounds(lo: np.ndarray, hi: np.ndarray, voxel_size: float, margin: float
                    ) -> tuple[np.ndarray, tuple[int, int, int]]:
    """Origin (snapped to the voxel grid) and shape of a grid covering a box with margin."""
    lo = np.floor((np.asarray(lo) - margin) / voxel_size) * voxel_size
    hi = np.asarray(hi) + margin
    shape = tuple(int(x) for x in np.ceil((hi - lo) / voxel_size) + 1)
    return lo, shape  # type: ignore[return-value]


def ball_dilation(mask: np.ndarray, radius: float) -> np.ndarray:
    """The voxels within ``radius`` voxels (centre to centre) of a voxel of ``mask``: the
    binary dilation by a ball, computed as a union of runs along the last axis shifted
    across the first two; about eight times faster than ``scipy.ndimage.binary_dilation``
    with the ball as its structure, and the same. The runs (each voxel's neighbours up to
    ``h`` along the last axis, for the few lengths ``h`` the ball's columns have) grow one
    voxel at a time by two shifted ORs, three to four times as fast as a
    ``maximum_filter1d`` per length on a slab of a room."""
    r = int(np.floor(radius))
    heights: dict[tuple[int, int], int] = {}  # a column of the ball -> its half run
    for dx in range(-r, r + 1):
        for dy in range(-r, r + 1):
            rest = radius * radius - dx * dx - dy * dy
            if rest >= 0:
                heights[(dx, dy)] = int(np.floor(np.sqrt(rest)))
    runs = _runs_along_last(np.asarray(mask, bool), set(heights.values()))
    out = np.zeros(mask.shape, bool)
    X, Y = mask.shape[:2]
    for (dx, dy), h in heights.items():
        src = runs[h]
        out[max(-dx, 0):X + min(-dx, 0), max(-dy, 0):Y + min(-dy, 0)] |= \
            src[max(dx, 0):X + min(dx, 0), max(dy, 0):Y + min(dy, 0)]
    return out


def _runs_along_last(mask: np.ndarray, halves: set[int]) -> dict[int, np.ndarray]:
    """For each ``h`` of ``halves``: the voxels with a voxel of ``mask`` at most ``h`` away
    along the last axis (a maximum filter of ``2 h + 1`` with 0 beyond the ends)."""
    out: dict[int, np.ndarray] = {}
    run, h = mask, 0
    for want in sorted(halves):
        while h < want:
            grown = run.copy()
            grown[..., 1:] |= run[..., :-1]
            grown[..., :-1] |= run[..., 1:]
            run, h = grown, h + 1
        out[want] = run
    return out


def tile_order_nonzero(mask: np.ndarray, tile: int) -> np.ndarray:
    """The indices ``(N, 3)`` of the true voxels of a 3-D mask, tile by tile: tiles of
    ``tile``^3 voxels in C order, and the voxels of each tile in C order (what a stable sort
    of ``np.argwhere(mask)`` by tile would give), read from a tile-major copy of the mask
    instead of sorted."""
    shape = np.array(mask.shape)
    tiles = -(-shape // tile)
    padded = np.zeros(tuple(tiles * tile), bool)
    padded[:shape[0], :shape[1], :shape[2]] = mask
    blocks = padded.reshape(tiles[0], tile, tiles[1], tile, tiles[2], tile)
    t0, t1, t2, a, b, c = np.nonzero(blocks.transpose(0, 2, 4, 1, 3, 5))
    return np.stack([t0 * tile + a, t1 * tile + b, t2 * tile + c], axis=1).astype(np.int64)


SLAB = 32
"""Voxels along the first axis of the grid slabs that :func:`tsdf_from_points` works
through one at a time."""

QUERY_TILE = 8
"""Side of the tiles whose voxels :func:`tsdf_from_points` queries together, so that
consecutive queries walk the same branches of the tree."""


def band_voxels(occupied: np.ndarray, shape: tuple[int, int, int], radius: float,
                slab: int = SLAB, tile: int = QUERY_TILE,
                keep: np.ndarray | None = None) -> Iterator[np.ndarray]:
    """The voxels of a grid within ``radius`` voxels (centre to centre) of an occupied one,
    slab by slab along the first axis: for each slab of ``slab`` voxels, its voxels of the
    ball dilation of the occupancy, as indices ``(N, 3)`` in the order of
    :func:`tile_order_nonzero` with tiles of ``tile`` (``slab`` a multiple of it, so that the
    slabs, one after the other, give the whole grid's tile order). Each slab is dilated
    with a halo of the radius, so the result equals the dilation of the whole grid, while
    every array stays the size of a slab (a room's grid is mostly empty: passes over all of
    it cost more than the band itself).

    Args:
        occupied: ``(M, 3)`` integer indices of the occupied voxels (repeats allowed), all
            inside ``shape``.
        shape: the grid.
        radius: the ball's radius in voxels.
        slab: the slab's thickness (voxels), a multiple of ``tile``.
        tile: the tiles of the order.
        keep: which tiles to give the voxels of (``ceil(shape / tile)`` booleans, as
            :func:`near_blocks` makes them), the others left out and slabs without a kept
            tile skipped; None: all.
    """
    if slab % tile:
        raise ValueError(f"the slab ({slab}) must be a multiple of the tile ({tile})")
    occupied = np.asarray(occupied, dtype=np.int64).reshape(-1, 3)
    r = int(np.floor(radius))
    X, Y, Z = (int(n) for n in shape)
    order = np.argsort(occupied[:, 0], kind="stable")
    xs = occupied[order, 0]
    for x0 in range(0, X, slab):
        y0, y1, z0, z1 = 0, Y, 0, Z
        if keep is not None:
            kept = keep[x0 // tile:(x0 + slab) // tile].any(axis=0)
            if not kept.any():
                continue
            # the slab's kept tiles' box across the other two axes (tile-aligned, so that
            # the order within it is the whole slab's): the dilation only there
            ty, tz = np.flatnonzero(kept.any(axis=1)), np.flatnonzero(kept.any(axis=0))
            y0, y1 = ty[0] * tile, min((ty[-1] + 1) * tile, Y)
            z0, z1 = tz[0] * tile, min((tz[-1] + 1) * tile, Z)
        lo, hi = max(x0 - r, 0), min(x0 + slab + r, X)
        a, b = np.searchsorted(xs, [lo, hi])
        if a == b:
            continue
        part = occupied[order[a:b]]
        ylo, yhi, zlo, zhi = max(y0 - r, 0), min(y1 + r, Y), max(z0 - r, 0), min(z1 + r, Z)
        if (ylo, yhi, zlo, zhi) != (0, Y, 0, Z):
            part = part[(part[:, 1] >= ylo) & (part[:, 1] < yhi) & (part[:, 2] >= zlo)
                        & (part[:, 2] < zhi)]
            if len(part) == 0:
                continue
        occ = np.zeros((hi - lo, yhi - ylo, zhi - zlo), bool)
        occ[part[:, 0] - lo, part[:, 1] - ylo, part[:, 2] - zlo] = True
        core = ball_dilation(occ, radius)[x0 - lo:min(x0 + slab, X) - lo,
                                          y0 - ylo:y1 - ylo, z0 - zlo:z1 - zlo]
        ijk = tile_order_nonzero(core, tile)
        if len(ijk):
            ijk += (x0, y0, z0)
            if keep is not None:
                t = ijk // tile
                ijk = ijk[keep[t[:, 0], t[:, 1], t[:, 2]]]
        if len(ijk):
            yield ijk


def near_blocks(near: np.ndarray, reach: float, origin: np.ndarray, shape: tuple[int, ...],
                voxel_size: float, block: int = QUERY_TILE) -> np.ndarray:
    """Which blocks of ``block``^3 voxels of a grid (voxel ``(i, j, k)`` centred at
    ``origin + (i, j, k) * voxel_size``) hold a voxel centre within ``reach`` of one of the
    points ``near (M, 3)`` along every axis (the Chebyshev distance: a patch is a cube).
    Conservative: a block is kept where the box of its voxel centres comes within ``reach``
    of a point, so every such voxel lies in a kept block. Returns ``(ceil(shape / block))``
    booleans."""
    nb = -(-np.asarray(shape, np.int64) // block)
    pts = np.asarray(near, np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(tuple(nb), bool)
    half = 0.5 * (block - 1) * voxel_size
    centres = origin + (np.indices(tuple(nb)).reshape(3, -1).T * block
                        + 0.5 * (block - 1)) * voxel_size
    d, _ = cKDTree(pts).query(centres, p=np.inf, distance_upper_bound=reach + half + 1e-9)
    return np.isfinite(d).reshape(tuple(nb))


QUERY_REACH = 1.5
"""How far (in truncations) :func:`tsdf_from_points` looks for a voxel's nearest sample."""


def grid_region(bounds: tuple[np.ndarray, np.ndarray], voxel_size: float, truncation: float,
                region: tuple[np.ndarray, np.ndarray] | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid :func:`tsdf_from_points` computes: the origin of the whole grid over
    ``bounds`` (with a margin of the truncation and a voxel), and the index range
    ``[i0, i1)`` of the part over ``region`` (all of it without one)."""
    origin, full = grid_for_bounds(bounds[0], bounds[1], voxel_size, truncation + voxel_size)
    i0 = np.zeros(3, np.int64)
    i1 = np.array(full, np.int64)
    if region is not None:
        i0 = np.clip(np.floor((np.asarray(region[0]) - origin) / voxel_size).astype(np.int64)
                     - 1, 0, i1)
        i1 = np.clip(np.ceil((np.asarray(region[1]) - origin) / voxel_size).astype(np.int64)
                     + 2, i0 + 1, i1)
    return origin, i0, i1


def reach_box(origin: np.ndarray, i0: np.ndarray, i1: np.ndarray, voxel_size: float,
              truncation: float) -> tuple[np.ndarray, np.ndarray]:
    """The box of the points within :data:`QUERY_REACH` truncations (a hair more) of a
    voxel centre of ``[i0, i1)``: all the samples those voxels can read."""
    reach = QUERY_REACH * truncation * (1 + 1e-6) + 1e-9
    return (origin + i0 * voxel_size - reach, origin + (i1 - 1) * voxel_size + reach)


def reaching_samples(points: np.ndarray, origin: np.ndarray, i0: np.ndarray, i1: np.ndarray,
                     voxel_size: float, truncation: float, keep: np.ndarray | None = None
                     ) -> np.ndarray | None:
    """The rows of the samples ``points`` that a voxel :func:`tsdf_from_points` computes
    can read: within the :func:`reach_box` of ``[i0, i1)``, and, with ``keep`` (the blocks
    of :data:`QUERY_TILE` voxels computed, :func:`near_blocks`), in a block within the
    reach of a kept one (the query's reach, and the band's radius with the rounding of a
    sample to its voxel). Every sample within the query's bound of a computed voxel, and
    every occupied voxel whose band reaches one, is among them. None where all are."""
    lo, hi = reach_box(origin, i0, i1, voxel_size, truncation)
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    if keep is not None:
        band = np.ceil(truncation / voxel_size) + 1.0  # the band's radius and the rounding
        reach = max(QUERY_REACH * truncation / voxel_size, band) + 1.0
        r = int(np.ceil(reach / QUERY_TILE))
        from scipy.ndimage import maximum_filter

        grown = maximum_filter(np.pad(keep, r).view(np.uint8), size=2 * r + 1,
                               mode="constant").view(bool)
        blk = np.floor(((points - origin) / voxel_size - i0) / QUERY_TILE).astype(np.int64) + r
        ok = inside & np.all((blk >= 0) & (blk < np.array(grown.shape)), axis=1)
        inside = np.zeros(len(points), bool)
        inside[ok] = grown[blk[ok, 0], blk[ok, 1], blk[ok, 2]]
    return None if inside.all() else np.flatnonzero(inside)


def tsdf_from_points(points: np.ndarray, normals: np.ndarray | None, voxel_size: float,
                     truncation: float, bounds: tuple[np.ndarray, np.ndarray] | None = None,
                     spacing: float | None = None,
                     region: tuple[np.ndarray, np.ndarray] | None = None,
                     near: tuple[np.ndarray, float] | None = None) -> TSDFVolume:
    """The TSDF of a surface given as dense points (with normals for the sign).

    The grid covers ``bounds`` (default: the points' box) with a margin; ``region`` (a box)
    keeps only the part of that grid over it, computed with the same arithmetic, so that
    its voxels farther than the truncation band from the region's faces equal those of the
    whole grid. ``near = (points, reach)`` computes, of that grid, only the blocks of
    voxels within ``reach`` of the points (:func:`near_blocks`); their values are the same
    as without it, and the other voxels stay unobserved (1, weight 0). With either, only
    the points that a computed voxel can read are searched (:func:`reaching_samples`), so
    "the same" holds but where two points lie exactly as near a voxel: the smaller tree
    may name the other one (a few voxels in a hundred thousand on a generated room, whose
    vertices are among the samples).

    For every voxel within the truncation band of a point, the distance is taken to the
    tangent plane of the nearest point (its normal), plus whatever lateral offset exceeds the
    sampling ``spacing`` (beyond an edge or a hole the distance grows as it should), signed by
    the side of the normal. This is exact on planes, where the distance to the nearest sample
    alone would be bumpy. Without normals the volume holds the unsigned distance to the points
    (less half the spacing), which the learned descriptors (they see ``1 - |TSDF|``) and the
    keypoint detector (a structure tensor) do not mind.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0 and bounds is None:
        raise ValueError("no points to compute a TSDF from")
    if bounds is None:
        bounds = (pts.min(axis=0), pts.max(axis=0))
    origin, i0, i1 = grid_region(bounds, voxel_size, truncation, region)
    shape = tuple(int(x) for x in i1 - i0)
    band = int(np.ceil(truncation / voxel_size))
    keep = None if near is None else near_blocks(near[0], near[1], origin + i0 * voxel_size,
                                                 shape, voxel_size, QUERY_TILE)
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64)
    # only the samples that a computed voxel can reach (the same nearest sample within the
    # bound, the same band there; a room's volumes near a few objects need a fraction)
    rows = reaching_samples(pts, origin, i0, i1, voxel_size, truncation, keep)
    if rows is not None:
        pts = pts[rows]
        nrm = None if nrm is None else nrm[rows]
    base = np.rint((pts - origin) / voxel_size).astype(np.int64) - i0
    base = base[np.all((base >= 0) & (base < np.array(shape)), axis=1)]
    tsdf = np.ones(shape, np.float32)
    weight = np.zeros(shape, np.float32)
    if len(pts) == 0:  # nothing within reach: all unobserved
        return TSDFVolume(tsdf, origin + i0 * voxel_size, voxel_size, truncation, weight)
    # pykdtree's tree: built in a quarter of the time of scipy's and queried in about half
    # (see rio3d.geometry.nearest); only an exact tie between two samples can go either way
    tree = NearestTree(pts)
    s = spacing if spacing is not None else 0.0
    def fill(ijk: np.ndarray) -> None:
        """The values of the band voxels ``ijk`` (of one slab: no other call writes them)."""
        centres = origin + (ijk + i0) * voxel_size  # as the whole grid computes them
        dist, nn = tree.query(centres, distance_upper_bound=truncation * QUERY_REACH)
        ok = np.isfinite(dist)
        d = dist[ok]
        if nrm is not None:
            # distance to the nearest sample's tangent plane; the part of the offset along
            # the surface beyond the sampling spacing (past a hole or an edge) counts as
            # distance
            j = nn[ok]
            n = nrm[j]
            off = (centres if ok.all() else centres[ok]) - pts[j]
            along = np.einsum("ij,ij->i", off, n)
            lateral = np.sqrt(np.maximum(d * d - along * along, 0.0))
            excess = np.maximum(lateral - s, 0.0)
            d = np.sqrt(along * along + excess * excess)
            d = np.where(along < 0, -d, d)
        else:
            d = np.maximum(d - 0.5 * s, 0.0)
        flat = np.ravel_multi_index(tuple(ijk[ok].T), shape)  # one index per voxel: faster
        tsdf.reshape(-1)[flat] = np.clip(d / truncation, -1, 1)
        weight.reshape(-1)[flat] = 1.0

    slabs = band_voxels(base, shape, band + 0.5, keep=keep)
    threads = thread_count()
    if threads <= 1:
        for ijk in slabs:
            fill(ijk)
    else:
        # a slab's voxels are filled on the pool's threads while this one finds the next
        # slab's (each voxel is computed alone: the same values for any thread count)
        pending: list = []
        for ijk in slabs:
            pending.append(thread_pool(threads).submit(fill, ijk))
            while len(pending) > threads:
                pending.pop(0).result()
        for f in pending:
            f.result()
    return TSDFVolume(tsdf, origin + i0 * voxel_size, voxel_size, truncation, weight)


def sample_mesh_surface(vertices: np.ndarray, faces: np.ndarray, spacing: float,
                        seed: int = 0, within: tuple[np.ndarray, np.ndarray] | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Points covering a triangle mesh at about ``spacing`` apart, with face normals (and
    the mesh's vertices, with their normals, after them). ``within = (lo, hi)``: only the
    samples inside that box (its faces included), each the one the whole mesh's sampling
    gives (the same random draws: the rows of the whole sampling inside the box, in their
    order), computed only for the faces that come near the box."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    corners = [v[f[:, k]] for k in range(3)]  # per face, then gathered once per sample
    e1 = corners[1] - corners[0]
    e2 = corners[2] - corners[0]
    cr = np.cross(e1, e2)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    nrm = cr / np.maximum(2 * area[:, None], 1e-12)
    counts = np.floor(area / (spacing * spacing) + np.random.default_rng(seed).random(len(f)))
    counts = counts.astype(np.int64)
    tri = np.repeat(np.arange(len(f)), counts)
    rng = np.random.default_rng(seed)
    r1 = np.sqrt(rng.random(len(tri)))
    r2 = rng.random(len(tri))
    # the vertices themselves too, so small triangles are never missed
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    around = f, cr  # the faces whose normals sum to the vertices' normals
    if within is not None:  # (every draw above is the whole mesh's; the rest is per sample)
        lo, hi = (np.asarray(b, np.float64) for b in within)
        low = np.minimum(np.minimum(corners[0], corners[1]), corners[2])
        high = np.maximum(np.maximum(corners[0], corners[1]), corners[2])
        near = np.all((high >= lo) & (low <= hi), axis=1)
        keep = near[tri]
        tri, r1, r2 = tri[keep], r1[keep], r2[keep]
        used &= np.all((v >= lo) & (v <= hi), axis=1)
        # a vertex in the box is a corner of near faces only: the same sums, in order
        around = f[near], cr[near]
    vn = np.asarray(corner_sums(around[0], around[1], len(v))[used], np.float64)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)
    m = len(tri)
    points = np.empty((m + int(used.sum()), 3))
    normals = np.empty_like(points)
    # v0 * w0 + v1 * w1 + v2 * w2, summed in that order, in place (a room has millions
    # of samples: each temporary array is tens of MB)
    p = points[:m]
    np.take(corners[0], tri, axis=0, out=p)
    p *= (1 - r1)[:, None]
    part = np.take(corners[1], tri, axis=0)
    part *= (r1 * (1 - r2))[:, None]
    p += part
    np.take(corners[2], tri, axis=0, out=part)
    part *= (r1 * r2)[:, None]
    p += part
    points[m:] = v[used]
    np.take(nrm, tri, axis=0, out=normals[:m])
    normals[m:] = vn
    if within is not None:
        inside = np.all((points >= lo) & (points <= hi), axis=1)
        if not inside.all():
            points, normals = points[inside], normals[inside]
    return points, normals


def tsdf_from_mesh(vertices: np.ndarray, faces: np.ndarray, voxel_size: float,
                   truncation: float, bounds: tuple[np.ndarray, np.ndarray] | None = None,
                   region: tuple[np.ndarray, np.ndarray] | None = None,
                   near: tuple[np.ndarray, float] | None = None) -> TSDFVolume:
    """The TSDF of a triangle mesh (signed by its face orientation); ``bounds``, ``region``
    and ``near`` as in :func:`tsdf_from_points`."""
    spacing = voxel_size / 2
    within = None
    if bounds is not None and (region is not None or near is not None):
        # only the samples that the computed voxels can read (tsdf_from_points would drop
        # the others): their values are the whole sampling's
        origin, i0, i1 = grid_region(bounds, voxel_size, truncation, region)
        within = reach_box(origin, i0, i1, voxel_size, truncation)
    pts, nrm = sample_mesh_surface(vertices, faces, spacing, within=within)
    return tsdf_from_points(pts, nrm, voxel_size, truncation, bounds, spacing=spacing,
                            region=region, near=near)
