import numpy as np
import pytest

from rio3d.synth.primitives import box
from rio3d.volumes.fusion import Fusion, FusionConfig
from rio3d.volumes.tsdf import tsdf_from_mesh, tsdf_from_points


@pytest.fixture(scope="module")
def cube_volume():
    v, f = box((0.6, 0.6, 0.6), (0.0, 0.0, 0.3))
    return tsdf_from_mesh(v, f, 0.02, 0.06)


def test_sign_and_zero_level(cube_volume):
    vol = cube_volume
    # inside negative, outside positive, zero on the surface (faces point outward)
    assert vol.sample(np.array([[0.0, 0.0, 0.3 - 0.25]]))[0] < -0.5
    assert vol.sample(np.array([[0.0, 0.0, 0.6 + 0.03]]))[0] == pytest.approx(0.5, abs=0.1)
    assert abs(vol.sample(np.array([[0.3, 0.0, 0.3]]))[0]) < 0.1
    assert vol.sample(np.array([[5.0, 5.0, 5.0]]))[0] == 1.0  # outside the grid
    assert vol.tsdf.dtype == np.float32 and vol.tsdf.min() >= -1 and vol.tsdf.max() <= 1


def test_marching_cubes_recovers_the_surface(cube_volume):
    v, f, c = cube_volume.mesh()
    assert len(f) > 100 and c.shape == (len(v), 3)
    # every vertex lies on a face of the cube
    d = np.abs(np.abs(v - [0, 0, 0.3]) - 0.3).min(axis=1)
    assert np.percentile(d, 95) < 0.01


def test_point_cloud_without_normals_is_unsigned():
    v, f = box((0.6, 0.6, 0.6), (0.0, 0.0, 0.3))
    from rio3d.volumes.tsdf import sample_mesh_surface

    pts, _ = sample_mesh_surface(v, f, 0.01)
    vol = tsdf_from_points(pts, None, 0.02, 0.06, spacing=0.01)
    assert vol.tsdf.min() >= 0
    assert abs(vol.sample(np.array([[0.3, 0.0, 0.3]]))[0]) < 0.15


def test_fusion_of_a_plane_is_deterministic():
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    depth = np.full((48, 64), 1.5, np.float32)
    pose = np.eye(4)  # looking along +z: the plane z = 1.5
    vols = []
    for _ in range(2):
        fu = Fusion(FusionConfig(voxel_size=0.02, truncation=0.06), with_color=False)
        fu.integrate(depth, K, pose)
        fu.integrate(depth * 0, K, pose)  # an empty frame is skipped
        vols.append(fu.volume())
    np.testing.assert_array_equal(vols[0].tsdf, vols[1].tsdf)
    v, _, _ = vols[0].mesh()
    assert abs(np.median(v[:, 2]) - 1.5) < 0.01


def _two_boxes():
    v, f = box((0.6, 0.5, 0.4), (0.0, 0.0, 0.2))
    v2, f2 = box((0.3, 0.3, 0.3), (1.5, 0.4, 0.15))
    return np.vstack([v, v2]), np.vstack([f, f2 + len(v)])


def test_ball_dilation_equals_scipy():
    from scipy.ndimage import binary_dilation

    from rio3d.volumes.tsdf import ball_dilation

    rng = np.random.default_rng(1)
    for shape, radius in (((30, 25, 20), 3.5), ((17, 9, 40), 2.5), ((12, 12, 12), 1.0),
                          ((8, 9, 10), 0.5), ((20, 18, 16), 4.5)):
        m = rng.random(shape) < 0.01
        m[0, 0, 0] = m[-1, -1, -1] = True
        r = int(np.floor(radius))
        g = np.arange(-r, r + 1)
        ball = (g[:, None, None] ** 2 + g[None, :, None] ** 2 + g[None, None, :] ** 2) \
            <= radius ** 2
        np.testing.assert_array_equal(ball_dilation(m, radius),
                                      binary_dilation(m, structure=ball))


@pytest.mark.parametrize("voxel", [0.01875, 0.0375])
def test_region_of_the_grid_equals_the_whole_grid(voxel):
    """A region keeps the whole grid's voxels (same positions, same values) except within
    the truncation band of its faces."""
    v, f = _two_boxes()
    bounds = (v.min(axis=0), v.max(axis=0))
    whole = tsdf_from_mesh(v, f, voxel, 3 * voxel, bounds)
    region = (np.array([-0.5, -0.4, -0.1]), np.array([0.6, 0.5, 0.5]))
    part = tsdf_from_mesh(v, f, voxel, 3 * voxel, bounds, region)
    off = np.rint((part.origin - whole.origin) / voxel).astype(int)
    np.testing.assert_allclose(part.origin, whole.origin + off * voxel)
    assert part.tsdf.size < 0.7 * whole.tsdf.size
    sub = whole.tsdf[off[0]:off[0] + part.shape[0], off[1]:off[1] + part.shape[1],
                     off[2]:off[2] + part.shape[2]]
    inner = 6  # voxels: more than the band (3) and the dilation's reach
    core = (slice(inner, -inner),) * 3
    np.testing.assert_array_equal(part.tsdf[core], sub[core])


def test_near_blocks_hold_every_voxel_within_reach():
    """Every voxel centre within the reach of a point along every axis lies in a kept
    block, and a block far from all points is not kept."""
    from rio3d.volumes.tsdf import near_blocks

    rng = np.random.default_rng(3)
    origin, voxel, shape = np.array([-0.3, 0.1, 0.0]), 0.05, (37, 20, 29)
    pts = origin + rng.random((4, 3)) * np.array(shape) * voxel
    keep = near_blocks(pts, 0.2, origin, shape, voxel, block=8)
    assert keep.shape == (5, 3, 4)
    ijk = np.indices(shape).reshape(3, -1).T
    centres = origin + ijk * voxel
    cheb = np.abs(centres[:, None] - pts[None]).max(axis=2).min(axis=1)
    b = ijk // 8
    assert keep[b[:, 0], b[:, 1], b[:, 2]][cheb <= 0.2].all()
    assert not keep[b[:, 0], b[:, 1], b[:, 2]][cheb > 0.2 + 8 * voxel * np.sqrt(3)].any()
    assert not near_blocks(np.zeros((0, 3)), 0.2, origin, shape, voxel).any()


@pytest.mark.parametrize("voxel", [0.01875, 0.0375])
def test_near_points_compute_the_whole_grids_values_there(voxel):
    """With ``near``, the voxels within the reach of the points have the values of the
    grid without it, fewer voxels are computed, and the others stay unobserved."""
    from rio3d.volumes.tsdf import QUERY_TILE

    v, f = _two_boxes()
    bounds = (v.min(axis=0), v.max(axis=0))
    whole = tsdf_from_mesh(v, f, voxel, 3 * voxel, bounds)
    near = np.array([[1.5, 0.4, 0.3]])  # the small box only
    part = tsdf_from_mesh(v, f, voxel, 3 * voxel, bounds, near=(near, 0.3))
    assert part.shape == whole.shape
    seen = part.weight > 0
    assert 0 < seen.sum() < 0.5 * (whole.weight > 0).sum()
    np.testing.assert_array_equal(part.tsdf[seen], whole.tsdf[seen])
    assert (part.tsdf[~seen] == 1).all()
    ijk = np.argwhere(whole.weight > 0)
    cheb = np.abs(whole.origin + ijk * voxel - near).max(axis=1)
    assert seen[tuple(ijk[cheb <= 0.3].T)].all()  # every voxel within reach is computed
    far = ijk[cheb > 0.3 + QUERY_TILE * voxel * np.sqrt(3)]
    assert len(far) and not seen[tuple(far.T)].any()


def test_tile_order_equals_a_stable_sort_by_tile():
    """The tile-major indices are those of ``np.argwhere`` sorted stably by tile, for a
    shape that is not a multiple of the tile."""
    from rio3d.volumes.tsdf import tile_order_nonzero

    mask = np.random.default_rng(2).random((13, 9, 20)) < 0.3
    ijk = np.argwhere(mask)
    tile = ijk // 4
    want = ijk[np.lexsort((tile[:, 2], tile[:, 1], tile[:, 0]))]
    np.testing.assert_array_equal(tile_order_nonzero(mask, 4), want)
    assert tile_order_nonzero(np.zeros((3, 3, 3), bool), 8).shape == (0, 3)


@pytest.mark.parametrize("slab", [8, 16])
def test_band_voxels_slab_by_slab_equal_the_whole_grid_dilation(slab):
    """The slabs' band voxels, one slab after another, are the whole grid's ball dilation
    in the whole grid's tile order, for a grid that is not a multiple of the slab."""
    from scipy.ndimage import binary_dilation

    from rio3d.volumes.tsdf import band_voxels, tile_order_nonzero

    rng = np.random.default_rng(3)
    shape = (37, 21, 26)
    occupied = rng.integers(0, shape, (60, 3))
    occupied = np.concatenate([occupied, occupied[:5], [[0, 0, 0], [36, 20, 25]]])
    radius = 3.5
    g = np.arange(-3, 4)
    ball = (g[:, None, None] ** 2 + g[None, :, None] ** 2 + g[None, None, :] ** 2) \
        <= radius ** 2
    occ = np.zeros(shape, bool)
    occ[occupied[:, 0], occupied[:, 1], occupied[:, 2]] = True
    want = tile_order_nonzero(binary_dilation(occ, structure=ball), 8)
    got = np.concatenate(list(band_voxels(occupied, shape, radius, slab=slab, tile=8)))
    np.testing.assert_array_equal(got, want)
    # kept tiles only: the same voxels in the same order, the others left out
    keep = rng.random((5, 3, 4)) < 0.3
    keep[:2] = False  # whole slabs without a kept tile
    t = want // 8
    kept = np.concatenate(list(band_voxels(occupied, shape, radius, slab=slab, tile=8,
                                           keep=keep)))
    np.testing.assert_array_equal(kept, want[keep[t[:, 0], t[:, 1], t[:, 2]]])
    # one kept tile inside the grid (each slab dilated only across its kept tiles' box)
    one = np.zeros((5, 3, 4), bool)
    one[2, 1, 2] = one[2, 1, 1] = True
    got = list(band_voxels(occupied, shape, radius, slab=slab, tile=8, keep=one))
    np.testing.assert_array_equal(np.concatenate(got) if got else np.zeros((0, 3), int),
                                  want[one[t[:, 0], t[:, 1], t[:, 2]]])
    assert list(band_voxels(np.zeros((0, 3), np.int64), shape, radius)) == []
    with pytest.raises(ValueError, match="multiple of the tile"):
        list(band_voxels(occupied, shape, radius, slab=12, tile=8))


@pytest.mark.parametrize("normals", [True, False])
def test_the_same_volume_for_one_and_two_threads(monkeypatch, normals):
    """The slabs are filled on threads: every voxel is computed alone, so the values do not
    depend on the thread count (a grid of several slabs, with and without normals)."""
    from rio3d.volumes.tsdf import SLAB, sample_mesh_surface

    v, f = _two_boxes()
    pts, nrm = sample_mesh_surface(v, f, 0.01)
    out = []
    for n in ("1", "2"):
        monkeypatch.setenv("OMP_NUM_THREADS", n)
        vol = tsdf_from_points(pts, nrm if normals else None, 0.01875, 0.05625, spacing=0.01)
        out.append(vol)
    assert out[0].shape[0] > 3 * SLAB
    np.testing.assert_array_equal(out[0].tsdf, out[1].tsdf)
    np.testing.assert_array_equal(out[0].weight, out[1].weight)
    assert (out[0].weight > 0).sum() > 10000


def test_sampling_within_a_box_gives_the_whole_samplings_rows_there():
    """``within``: exactly the whole mesh's samples inside the box (the same draws), in
    their order, with their normals; an empty box gives none."""
    from rio3d.volumes.tsdf import sample_mesh_surface

    v, f = _two_boxes()
    pts, nrm = sample_mesh_surface(v, f, 0.01)
    box = (np.array([0.1, -0.2, 0.0]), np.array([1.6, 0.3, 0.35]))
    inside = np.all((pts >= box[0]) & (pts <= box[1]), axis=1)
    assert 0 < inside.sum() < len(pts)
    part, part_n = sample_mesh_surface(v, f, 0.01, within=box)
    np.testing.assert_array_equal(part, pts[inside])
    np.testing.assert_array_equal(part_n, nrm[inside])
    none, _ = sample_mesh_surface(v, f, 0.01, within=(np.full(3, 50.0), np.full(3, 51.0)))
    assert none.shape == (0, 3)


def test_reaching_samples_hold_every_sample_a_computed_voxel_reads():
    """The samples kept for a region and its near blocks include every sample within the
    query's bound of a computed voxel, and every occupied voxel whose band reaches one;
    far samples are dropped."""
    from scipy.spatial import cKDTree

    from rio3d.volumes.tsdf import (
        QUERY_REACH,
        QUERY_TILE,
        band_voxels,
        grid_region,
        near_blocks,
        reaching_samples,
    )

    rng = np.random.default_rng(5)
    pts = rng.random((20000, 3)) * [3.0, 2.0, 1.0]
    voxel, trunc = 0.0375, 0.1125
    bounds = (pts.min(axis=0), pts.max(axis=0))
    region = (np.array([0.5, 0.3, 0.1]), np.array([2.0, 1.5, 0.8]))
    origin, i0, i1 = grid_region(bounds, voxel, trunc, region)
    shape = tuple(int(x) for x in i1 - i0)
    keep = near_blocks(np.array([[1.0, 0.8, 0.4]]), 0.3, origin + i0 * voxel, shape, voxel)
    rows = reaching_samples(pts, origin, i0, i1, voxel, trunc, keep)
    assert rows is not None and 0 < len(rows) < 0.5 * len(pts)
    kept = np.zeros(len(pts), bool)
    kept[rows] = True
    ijk = np.argwhere(np.ones(shape, bool))
    t = ijk // QUERY_TILE
    ijk = ijk[keep[t[:, 0], t[:, 1], t[:, 2]]]
    centres = origin + (ijk + i0) * voxel
    near = cKDTree(pts).query_ball_point(centres, QUERY_REACH * trunc)
    assert kept[np.unique(np.concatenate([np.asarray(n, np.int64) for n in near]))].all()
    base = np.rint((pts - origin) / voxel).astype(np.int64) - i0
    ins = np.all((base >= 0) & (base < np.array(shape)), axis=1)
    band = np.ceil(trunc / voxel) + 0.5
    full = np.concatenate(list(band_voxels(base[ins], shape, band, keep=keep)))
    mine = np.concatenate(list(band_voxels(base[ins & kept], shape, band, keep=keep)))
    np.testing.assert_array_equal(full, mine)
    assert reaching_samples(pts, origin, np.zeros(3, np.int64), np.array(
        grid_region(bounds, voxel, trunc)[2]), voxel, trunc) is None
