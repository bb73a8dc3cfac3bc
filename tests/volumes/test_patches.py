import numpy as np
import pytest
import torch

from rio3d.geometry.rotations import random_rotation, rotation_z
from rio3d.volumes.patches import PatchSampler, locality_order, pair_average
from rio3d.volumes.tsdf import TSDFVolume


@pytest.fixture
def volume():
    rng = np.random.default_rng(0)
    t = rng.uniform(-1, 1, (80, 70, 60)).astype(np.float32)
    return TSDFVolume(t, np.array([1.0, 2.0, -0.5]), 0.02, 0.06)


def centres(volume, n, rng, grid=False):
    span = np.array(volume.shape) * volume.voxel_size
    if grid:
        return volume.origin + rng.integers(17, 43, (n, 3)) * volume.voxel_size
    return volume.origin + rng.uniform(0.2, 0.8, (n, 3)) * span


@pytest.mark.parametrize("grid", [False, True])
def test_fast_paths_equal_grid_sample(volume, grid):
    rng = np.random.default_rng(1)
    ps = PatchSampler(volume, 0.64, 32)  # step 2 cm = the voxel size
    c = centres(volume, 40, rng, grid)
    out = ps(c)
    assert out.shape == (40, 32, 32, 32) and out.dtype == torch.float32
    torch.testing.assert_close(out, ps._general_patches(c, None), atol=1e-4, rtol=0)


def test_resampled_step_equals_grid_sample(volume):
    rng = np.random.default_rng(2)
    ps = PatchSampler(volume, 0.3, 30)  # 1 cm step on a 2 cm grid
    c = centres(volume, 20, rng)
    torch.testing.assert_close(ps(c), ps._general_patches(c, None), atol=1e-4, rtol=0)


def test_matches_scipy_trilinear(volume):
    rng = np.random.default_rng(3)
    ps = PatchSampler(volume, 0.64, 32)
    c = centres(volume, 3, rng)
    out = ps(c).numpy()
    for i in range(3):
        ref = volume.sample(c[i] + ps.offsets().reshape(-1, 3)).reshape(32, 32, 32)
        np.testing.assert_allclose(out[i], ref, atol=1e-4)


def test_rotation_turns_the_patch(volume):
    rng = np.random.default_rng(4)
    ps = PatchSampler(volume, 0.64, 32)
    c = centres(volume, 5, rng, grid=True)
    R = np.stack([rotation_z(np.pi / 2)] * 5)
    turned = ps(c, R)
    plain = ps(c)
    # the sample at offset o of the turned patch is the volume at centre + R o
    off = ps.offsets().reshape(-1, 3)
    ref = volume.sample(c[0] + off @ R[0].T).reshape(32, 32, 32)
    np.testing.assert_allclose(turned[0].numpy(), ref, atol=1e-4)
    assert not torch.allclose(turned, plain)
    Rr = np.stack([random_rotation(rng) for _ in range(5)])
    assert ps(c, Rr).shape == (5, 32, 32, 32)


def test_outside_is_unobserved(volume):
    ps = PatchSampler(volume, 0.64, 32)
    far = ps(np.array([[100.0, 100.0, 100.0]]))
    assert torch.all(far == 1.0)


def test_locality_order_is_a_permutation_that_keeps_neighbours_together():
    rng = np.random.default_rng(4)
    k = rng.integers(0, 200, (500, 3))
    order = locality_order(k)
    assert sorted(order.tolist()) == list(range(500))
    jumps = np.abs(np.diff(k[order], axis=0)).sum(axis=1)
    assert np.median(jumps) < np.median(np.abs(np.diff(k, axis=0)).sum(axis=1)) / 2


def test_many_patches_keep_their_order(volume):
    # the sampler visits centres in locality order internally; rows come back as asked
    rng = np.random.default_rng(5)
    ps = PatchSampler(volume, 0.64, 32)
    c = centres(volume, 60, rng)
    whole = ps(c)
    torch.testing.assert_close(whole.flip(0), ps(c[::-1].copy()))
    torch.testing.assert_close(whole[7], ps(c[7:8])[0])


@pytest.mark.parametrize("halves", [(1, 1, 1), (1, 0, 1), (0, 1, 0), (0, 0, 0)])
@pytest.mark.parametrize("planes", [1, 3])
def test_pair_average_equals_the_whole_volume_passes(halves, planes):
    """Chunk by chunk (chunks that do not divide the first axis), the
    average over voxel pairs equals three whole-volume passes of 0.5 * (a + b) in float32,
    to the bit."""
    g = torch.Generator().manual_seed(3)
    v = torch.rand(11, 9, 7, generator=g) * 2 - 1
    want = v
    for axis, h in enumerate(halves):
        if h:
            n = want.shape[axis] - 1
            want = (want.narrow(axis, 0, n) + want.narrow(axis, 1, n)) * 0.5
    got = pair_average(v.numpy(), halves, planes)
    assert got.shape == tuple(want.shape)
    assert np.array_equal(got, want.numpy())
    for pad in (1, 2):  # padded by 1s on the fly: the average of the padded volume
        padded = np.pad(v.numpy(), pad, constant_values=1.0)
        got = pair_average(v.numpy(), halves, planes, pad=pad)
        assert np.array_equal(got, pair_average(padded, halves, planes))


@pytest.mark.parametrize("halves", [(1, 1, 1), (0, 1, 1), (0, 0, 0)])
def test_crop_volume_is_the_padded_variant(volume, halves):
    """The crop volume stores the variant of the volume padded by one voxel, at the
    padding less one (without half offsets, the volume itself at the padding): laid into
    a volume of 1s of its shape, it is the variant of the volume padded by a whole patch,
    to the bit; and a block read across its edges is that variant's crop."""
    from rio3d.volumes.patches import read_box

    ps = PatchSampler(volume, 0.64, 32)
    cv = ps.crop_volume(halves)
    want = ps._variant(halves).numpy()
    assert cv.shape == want.shape and cv.offset == ps.pad - (1 if any(halves) else 0)
    full = np.ones(cv.shape, np.float32)
    o, v = cv.offset, cv.values.numpy()
    full[o:o + v.shape[0], o:o + v.shape[1], o:o + v.shape[2]] = v
    assert np.array_equal(full, want)
    assert ps.crop_volume(halves) is cv  # made once
    for first in ([0, 0, 0], [20, 30, 10], [want.shape[0] - 30, 5, want.shape[2] - 12]):
        block = np.ones((40, 40, 40), np.float32)
        read_box(v, o, block, np.array(first))
        a = np.array(first)
        b = np.minimum(a + 40, want.shape)
        ref = np.ones((40, 40, 40), np.float32)
        ref[:b[0] - a[0], :b[1] - a[1], :b[2] - a[2]] = want[a[0]:b[0], a[1]:b[1], a[2]:b[2]]
        assert np.array_equal(block, ref)
