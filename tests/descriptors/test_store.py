"""The feature store (rio3d.descriptors.store): features (and other named arrays) read back
byte for byte, a new key for any change they depend on, and a benchmark that reads them
gives the same predictions."""

import json

import numpy as np
import pytest
import torch

from rio3d.descriptors import make_descriptor
from rio3d.descriptors.fpfh import FPFH
from rio3d.descriptors.store import FeatureStore
from rio3d.volumes.scene import SceneGeometry


def bumpy(shift=0.0):
    g = np.stack(np.meshgrid(*[np.arange(0, 0.8, 0.02)] * 2, indexing="ij"), -1).reshape(-1, 2)
    return SceneGeometry(np.c_[g, 0.1 * np.sin(5 * g[:, 0] + shift) * np.cos(3 * g[:, 1])])


def test_features_are_read_back_exactly(tmp_path):
    store, scene, d = FeatureStore(tmp_path), bumpy(), FPFH()
    pts = scene.vertices[::50]
    calls = []

    def compute():
        calls.append(1)
        return d.compute(scene, pts)

    a, read_a = store.features(d, scene, pts, compute)
    b, read_b = store.features(d, bumpy(), pts, compute)  # the same content, another object
    assert (read_a, read_b) == (False, True) and len(calls) == 1
    assert a.dtype == b.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    assert (store.hits, store.misses) == (1, 1)
    assert len(list(tmp_path.glob("fpfh/*/*.npy"))) == 1


def test_any_change_gives_another_key(tmp_path):
    store, scene = FeatureStore(tmp_path), bumpy()
    pts = scene.vertices[::50]
    base = store.key(FPFH(), scene, pts)
    assert base == store.key(FPFH(), bumpy(), pts)
    changed = [store.key(FPFH(radius=0.2), scene, pts),  # the descriptor's settings
               store.key(make_descriptor("shot"), scene, pts),  # another descriptor
               store.key(FPFH(), bumpy(0.1), pts),  # the scan's content
               store.key(FPFH(), scene, pts[1:]),  # the points
               store.key(FPFH(), scene, pts + 1e-9)]
    region = bumpy()
    region.restrict_volumes(pts[:3])  # the volumes' region
    changed.append(store.key(FPFH(), region, pts))
    assert base not in changed and len(set(changed)) == len(changed)


def test_learned_weights_are_part_of_the_key(tmp_path):
    store, scene = FeatureStore(tmp_path), bumpy()
    pts = scene.vertices[::200]
    a, b = make_descriptor("rio"), make_descriptor("rio")
    assert store.key(a, scene, pts) == store.key(b, scene, pts)
    with torch.no_grad():
        next(b.net.parameters()).add_(1e-3)
    b._identity = None  # computed once per descriptor: a new one sees the new weights
    assert store.key(a, scene, pts) != store.key(b, scene, pts)
    assert store.key(make_descriptor("rio", learned_evaluation="patch"), scene, pts) != \
        store.key(a, scene, pts)


def test_turned_features_are_kept_per_list_of_turns(tmp_path):
    """The turned patches' features of a learned descriptor are read back byte for byte,
    all turns in one file; another list of turns is another file, and the unturned features
    of the same points keep their own key."""
    store, scene, d = FeatureStore(tmp_path), bumpy(), make_descriptor("rio")
    pts = scene.vertices[::200]
    calls = []

    def compute(qs):
        def run():
            calls.append(qs)
            return d.compute_turned(scene, pts, qs)
        return run

    a, read_a = store.turned_features(d, scene, pts, [1, 2, 3], compute([1, 2, 3]))
    b, read_b = store.turned_features(d, bumpy(), pts, [1, 2, 3], compute([1, 2, 3]))
    assert (read_a, read_b) == (False, True) and len(calls) == 1
    assert len(a) == len(b) == 3
    for x, y in zip(a, b, strict=True):
        assert x.dtype == y.dtype == np.float32
        np.testing.assert_array_equal(x, y)
    c, read_c = store.turned_features(d, scene, pts, [2], compute([2]))
    assert not read_c
    np.testing.assert_array_equal(c[0], a[1])
    assert len(list(tmp_path.glob("rio-turned/*/*.npy"))) == 2
    assert store.key(d, scene, pts) != store.key(d, scene, pts, {"quarter_turns": [1, 2, 3]})
    assert store.key(d, scene, pts) == store.key(d, scene, pts, None)


def test_volumes_from_a_sequence_are_never_cached(tmp_path):
    scene = bumpy()
    scene.sequence = object()  # fused from RGB-D frames the digest does not read
    assert FeatureStore(tmp_path).key(FPFH(), scene, scene.vertices[:5]) is None


def test_an_unreadable_file_is_computed_again(tmp_path):
    store, scene, d = FeatureStore(tmp_path), bumpy(), FPFH()
    pts = scene.vertices[::50]
    a, _ = store.features(d, scene, pts, lambda: d.compute(scene, pts))
    path = store.path("fpfh", store.key(d, scene, pts))
    path.write_bytes(b"truncated")
    b, read = store.features(d, scene, pts, lambda: d.compute(scene, pts))
    assert not read
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.load(path), a)


@pytest.mark.parametrize("method", ["fpfh"])
def test_a_benchmark_reads_its_features_and_predicts_the_same(tiny_dataset, tmp_path, method):
    """A second run with other pose settings reads every feature from the store and
    predicts exactly what a run without the store predicts."""
    from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
    from rio3d.pose.relocalize import RelocalizerConfig

    def run(out, cache, candidates):
        cfg = BenchmarkConfig(root=tiny_dataset, out=tmp_path / out, methods=(method,),
                              reloc=RelocalizerConfig(candidates=candidates),
                              feature_cache=cache)
        run_benchmark(cfg, progress=False)
        d = tmp_path / out / method
        return (json.loads((d / "predictions.json").read_text()),
                json.loads((d / "timing.json").read_text()))

    cache = tmp_path / "features"
    _, t1 = run("a", cache, 10)
    assert t1["keypoints_read_from_cache"] == 0
    p2, t2 = run("b", cache, 5)
    p3, _ = run("c", None, 5)
    assert p2 == p3
    assert t2["keypoints_read_from_cache"] > 0
    assert t2["seconds_per_pair"]["descriptors"] == 0
    assert t2["seconds_per_pair"]["changes"] == 0  # the change masks were read back too
    assert t1["seconds_per_pair"]["changes"] > 0
    assert list(cache.glob("changes/*/*.npz"))


def test_named_arrays_are_read_back_and_keyed_on_their_inputs(tmp_path):
    store = FeatureStore(tmp_path)
    x = np.arange(12.0).reshape(4, 3)
    calls = []

    def compute():
        calls.append(1)
        return {"sum": x.sum(0), "labels": np.array([3, -1], np.int64)}

    a, read_a = store.arrays("demo", {"k": 1}, [x, None], compute)
    b, read_b = store.arrays("demo", {"k": 1}, [x.copy(), None], compute)
    assert (read_a, read_b) == (False, True) and len(calls) == 1
    assert b["labels"].dtype == np.int64
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    for settings, inputs in (({"k": 2}, [x, None]), ({"k": 1}, [x + 1e-12, None]),
                             ({"k": 1}, [x.astype(np.float32), None]), ({"k": 1}, [x])):
        assert not store.arrays("demo", settings, inputs, compute)[1]
    assert len(calls) == 5
    other = FeatureStore(tmp_path / "other")
    other.arrays("demo", {"k": 1}, [x, None], compute)
    (path,) = (tmp_path / "other").glob("demo/*/*.npz")
    path.write_bytes(b"truncated")  # unreadable: computed again, and replaced
    c, read_c = other.arrays("demo", {"k": 1}, [x, None], compute)
    assert not read_c and len(calls) == 7
    np.testing.assert_array_equal(c["sum"], a["sum"])
    assert other.arrays("demo", {"k": 1}, [x, None], compute)[1]


def test_the_nearest_neighbour_search_is_part_of_every_key(tmp_path, monkeypatch):
    """Features and named arrays of another nearest-neighbour search are not read back (it
    may break ties the other way)."""
    import rio3d.descriptors.store as store_module

    store, scene = FeatureStore(tmp_path), bumpy()
    pts = scene.vertices[::50]
    x = np.arange(6.0).reshape(2, 3)
    base = store.key(FPFH(), scene, pts)
    store.arrays("demo", {}, [x], lambda: {"x": x})
    monkeypatch.setattr(store_module, "NEAREST_IMPLEMENTATION", "scipy")
    assert store.key(FPFH(), scene, pts) != base
    assert not store.arrays("demo", {}, [x], lambda: {"x": x})[1]
