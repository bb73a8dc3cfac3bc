"""Dense evaluation of the learned descriptors (rio3d.descriptors.dense)."""

import numpy as np
import pytest
import torch

from rio3d.descriptors.dense import TILE
from rio3d.descriptors.learned import LearnedDescriptor
from rio3d.errors import UsageError
from rio3d.models.networks import NetConfig, build_network
from rio3d.synth.primitives import box
from rio3d.volumes.patches import LATTICE, lattice_points
from rio3d.volumes.scene import SceneGeometry


def random_descriptor(method, evaluation="dense", paper=False):
    cfg = NetConfig.for_method(method, paper)
    torch.manual_seed(0)
    return LearnedDescriptor(build_network(cfg).eval(), cfg, method, evaluation=evaluation)


def room():
    """A table-sized box and a cube on it, wider than one tile of the front's map at the
    coarse scale (TILE cells of 3.75 cm), so that patches straddle tiles."""
    v, f = box((2.6, 0.8, 0.6), (0.03, -0.02, 0.3))
    v2, f2 = box((0.3, 0.3, 0.3), (0.9, 0.2, 0.75))
    return SceneGeometry(np.vstack([v, v2]), np.vstack([f, f2 + len(v)]))


def surface_points(scene, n, seed=0):
    rng = np.random.default_rng(seed)
    return scene.vertices[rng.choice(len(scene.vertices), n)] + rng.normal(0, 0.01, (n, 3))


def test_lattice_points():
    p = np.array([[0.0, 0.01, -0.01], [0.0374, 0.0376, 1.0]])
    q = lattice_points(p)
    np.testing.assert_allclose(q / LATTICE - 0.5, np.round(q / LATTICE - 0.5))
    assert np.abs(q - p).max() <= LATTICE / 2 + 1e-12
    np.testing.assert_array_equal(lattice_points(q), q)  # idempotent


@pytest.mark.parametrize("method", ["rio", "rio-60", "rio-120"])
def test_dense_equals_patches_at_the_lattice_points(method):
    scene = room()
    assert 2.6 / LATTICE > TILE
    pts = surface_points(scene, 40)
    dense = random_descriptor(method)
    assert dense.dense
    got = dense.compute(scene, pts)
    want = random_descriptor(method, "patch").compute(scene, lattice_points(pts))
    assert got.shape == (40, 512) and got.dtype == np.float32
    np.testing.assert_allclose(got, want, atol=1e-5)
    # per patch at the keypoints themselves is another (nearby) descriptor
    exact = random_descriptor(method, "patch").compute(scene, pts)
    assert not np.allclose(exact, want, atol=1e-5)


def test_later_calls_on_a_map_and_its_slabs(monkeypatch):
    """By tiles, slab by slab (a room of several slabs along the first axis): later calls on
    the same scene use its front maps again and give what one call on a fresh scene gives;
    at least three slabs are computed, each through the same buffer of two slabs."""
    import rio3d.descriptors.dense as dense

    monkeypatch.setattr(dense, "BOX_VOXELS", 0)  # tiles always (no box computed alone)
    slabs, buffers = set(), set()
    compute = dense.FrontMap._compute_tiles

    def seen(self, todo, dest, origin, block):
        slabs.update((id(self), int(t[0])) for t in todo)
        buffers.add((id(self), dest.shape[0]))
        return compute(self, todo, dest, origin, block)

    monkeypatch.setattr(dense.FrontMap, "_compute_tiles", seen)
    pts = surface_points(room(), 60, seed=1)
    d = random_descriptor("rio")
    scene = room()
    first = d.compute(scene, pts[:10])
    keys = [k for k in scene.volume_cache if k[0] == "dense-front"]
    assert len(keys) == 2  # one map per scale
    maps = [scene.volume_cache[k] for k in keys]
    rest = d.compute(scene, pts[10:])
    assert [scene.volume_cache[k] for k in keys] == maps
    whole = d.compute(room(), pts)
    np.testing.assert_allclose(np.vstack([first, rest]), whole, atol=1e-6)
    assert max(sum(1 for m, _ in slabs if m == id(f)) for f in maps) >= 3
    assert {n for _, n in buffers} == {2 * TILE}


def test_slabs_equal_the_patches(monkeypatch):
    """The features by slabs equal those per patch at the lattice points, as the box's do."""
    import rio3d.descriptors.dense as dense

    monkeypatch.setattr(dense, "BOX_VOXELS", 0)
    scene = room()
    pts = surface_points(scene, 40, seed=5)
    got = random_descriptor("rio").compute(scene, pts)
    want = random_descriptor("rio", "patch").compute(room(), lattice_points(pts))
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_duplicates_and_order():
    """Points on the same lattice cell get the same feature; the order of the points does
    not change any feature (up to float rounding: the last layers run in batches, whose
    size the kernels' summation order may depend on)."""
    scene = room()
    d = random_descriptor("rio")
    pts = surface_points(scene, 30, seed=2)
    near = lattice_points(pts[:5]) + 0.004
    f = d.compute(scene, np.vstack([pts, near]))
    np.testing.assert_array_equal(f[30:], f[:5])
    np.testing.assert_allclose(f[30:], d.compute(scene, lattice_points(pts[:5])), atol=1e-6)
    perm = np.random.default_rng(0).permutation(30)
    np.testing.assert_allclose(d.compute(room(), pts[perm]), f[:30][perm], atol=1e-6)


@pytest.mark.parametrize("spread", ["room", "object"])
def test_same_result_for_one_and_two_threads(spread):
    """By tiles (points over the room) and as one box (one object's points)."""
    pts = surface_points(room(), 50, seed=3)
    if spread == "object":
        pts = pts[pts[:, 0] > 0.7]
    d = random_descriptor("rio")
    before = torch.get_num_threads()
    try:
        out = []
        for n in (1, 2):
            torch.set_num_threads(n)
            out.append(d.compute(room(), pts))
    finally:
        torch.set_num_threads(before)
    np.testing.assert_array_equal(out[0], out[1])


def test_networks_without_a_dense_form_are_evaluated_per_patch():
    scene = room()
    pts = surface_points(scene, 6)
    for d in (random_descriptor("3dmatch"), random_descriptor("rio-60", paper=True)):
        assert not d.dense
        want = LearnedDescriptor(d.net, d.config, d.name, evaluation="patch").compute(scene,
                                                                                       pts)
        np.testing.assert_array_equal(d.compute(scene, pts), want)
    assert random_descriptor("rio").compute(scene, np.zeros((0, 3))).shape == (0, 512)


def test_unknown_evaluation():
    with pytest.raises(UsageError, match="evaluation"):
        random_descriptor("rio", evaluation="sparse")



def test_a_box_of_few_patches_equals_the_tiles(monkeypatch):
    """The patches of one object are computed as one box of the front, not kept; the
    features are the tiles' (up to float rounding) and those per patch."""
    import rio3d.descriptors.dense as dense

    scene = room()
    obj = scene.vertices[scene.vertices[:, 0] > 0.7]  # the cube and the table's end
    pts = obj[np.random.default_rng(4).choice(len(obj), 25)]
    d = random_descriptor("rio")
    calls = {"box": 0, "tiles": 0}
    box, tiles = dense.FrontMap._box, dense.FrontMap._compute_tiles

    def count_box(self, lo, n):
        calls["box"] += 1
        return box(self, lo, n)

    def count_tiles(self, todo, *args):
        calls["tiles"] += len(todo) > 0
        return tiles(self, todo, *args)

    monkeypatch.setattr(dense.FrontMap, "_box", count_box)
    monkeypatch.setattr(dense.FrontMap, "_compute_tiles", count_tiles)
    got = d.compute(scene, pts)
    assert calls == {"box": 2, "tiles": 0}  # one box per scale
    monkeypatch.setattr(dense, "BOX_VOXELS", 0)
    by_tiles = d.compute(room(), pts)
    assert calls["tiles"] >= 2
    np.testing.assert_allclose(got, by_tiles, atol=1e-5)
    want = random_descriptor("rio", "patch").compute(room(), lattice_points(pts))
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_turned_starts_are_the_turned_crops():
    from rio3d.descriptors.dense import turned_starts

    a = np.random.default_rng(0).random((7, 9, 4))
    starts = np.array([[1, 2, 0], [3, 0, 1], [4, 6, 1]])
    for q in range(5):
        moved, shape = turned_starts(starts, a.shape, 3, q)
        turned = np.rot90(a, q, (0, 1))
        assert turned.shape == shape
        for (x, y, z), (u, v, w) in zip(starts, moved, strict=True):
            np.testing.assert_array_equal(np.rot90(a[x:x + 3, y:y + 3, z:z + 3], q, (0, 1)),
                                          turned[u:u + 3, v:v + 3, w:w + 3])


@pytest.mark.parametrize("method", ["rio", "rio-60", "rio-120"])
def test_dense_turned_features_equal_the_turned_patches(method):
    """Densely, each turn is a front map of the turned volume; its features are those of
    the turned patches at the lattice points, and turning by 0 is compute()."""
    scene = room()
    pts = surface_points(scene, 30, seed=5)
    d = random_descriptor(method)
    got = d.compute_turned(scene, pts, [0, 1, 2, 3, 5])
    want = random_descriptor(method, "patch").compute_turned(room(), lattice_points(pts),
                                                              [0, 1, 2, 3, 1])
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, atol=1e-5)
    np.testing.assert_array_equal(got[0], d.compute(room(), pts))
    # a turned patch is another feature (random weights: near one another, but far more
    # than the rounding)
    assert np.abs(got[1] - got[0]).max() > 1e-4
    turned = {k[-1] for k in scene.volume_cache if k[0] == "dense-front" and len(k) == 5}
    assert turned == {1, 2, 3}


@pytest.mark.parametrize("step", [1, 2])
def test_fronts_are_the_strided_crops_and_wrap_in_a_ring(step):
    """The gathered fronts equal the strided crops of the map cells; with ``ring`` the
    first axis wraps (a front across the end of the two-slab buffer reads its start)."""
    import rio3d.descriptors.dense as dense

    enc = random_descriptor("rio").net.encoders[0]
    fmap = dense.FrontMap(enc, torch.ones(40, 40, 40), step, (0, 0, 0))
    rng = np.random.default_rng(2)
    src = rng.random((2 * TILE, 30, 31, enc.front_channels), dtype=np.float32)
    e, d = fmap.extent, fmap.spacing
    cells = np.array([[0, 0, 0], [3, 5, 7], [30 - e, 30 - e, 31 - e]])
    got = fmap.fronts(cells, src).numpy()
    for row, (a, b, c) in zip(got, cells, strict=True):
        want = src[a:a + e:d, b:b + e:d, c:c + e:d]
        assert np.array_equal(row, np.moveaxis(want, -1, 0))
    wrap = np.array([[2 * TILE - 3, 1, 2], [2 * TILE + 4, 0, 0]])
    rolled = np.concatenate([src, src])  # the ring laid out twice along the first axis
    got = fmap.fronts(wrap, src, ring=True).numpy()
    for row, (a, b, c) in zip(got, wrap % [2 * TILE, 1 << 30, 1 << 30], strict=True):
        want = rolled[a:a + e:d, b:b + e:d, c:c + e:d]
        assert np.array_equal(row, np.moveaxis(want, -1, 0))
