"""Training pairs from the tiny synthetic data (sequences included)."""

import numpy as np
import pytest

from rio3d.dataset.root import Dataset
from rio3d.models.build import build_patch_set, cache_key
from rio3d.models.mining import PairConfig, static_pairs


@pytest.fixture(scope="module")
def seq_dataset(tmp_path_factory):
    from rio3d.synth.config import SynthConfig
    from rio3d.synth.generate import generate_dataset

    root = tmp_path_factory.mktemp("pairs") / "ds"
    cfg = SynthConfig.preset_config("tiny", scenes=2, seed=21, rescans=1)
    cfg.split = (1.0, 0.0, 0.0)
    generate_dataset(root, cfg, progress=False)
    return root


def small_cfg():
    return PairConfig(static_per_scan=30, dynamic_per_object=10, negatives_per_scan=15,
                      room_per_scan=8)


def test_static_pairs_from_two_halves_of_a_sequence(seq_dataset):
    ds = Dataset(seq_dataset)
    scan = ds.scan(ds.scenes[0].reference)
    out = static_pairs(scan, small_cfg(), np.random.default_rng(0))
    assert out is not None
    a, p, near, where = out
    assert set(a) == {"0.6m32", "1.2m32", "0.3m30"}
    n = len(a["0.6m32"])
    assert where["anchor"].shape == where["positive"].shape == where["near"].shape == (n, 3)
    # each positive's sampling turn, negated (what pair_turns="quarter" undoes), within
    # the augmentation's range
    assert where["turn"].shape == (n,) and np.all(np.abs(where["turn"]) <= np.pi + 1e-6)
    assert np.ptp(where["turn"]) > 0
    # each near negative lies 0.1 to 0.5 m from its positive, in the positive's scan
    gap = np.linalg.norm(where["near"] - where["positive"], axis=1)
    assert np.all(gap >= 0.1 - 1e-6) and np.median(gap) <= 0.5
    for k in a:
        assert a[k].shape == p[k].shape == near[k].shape and a[k].dtype == np.uint8
        assert not np.array_equal(near[k], p[k])  # another place of the same scan
    cfg = small_cfg()
    cfg.near_negatives = False
    assert static_pairs(scan, cfg, np.random.default_rng(0))[2] is None
    assert a["0.6m32"].shape[1:] == (32, 32, 32) and a["0.3m30"].shape[1:] == (30, 30, 30)
    assert 1 <= len(a["0.6m32"]) <= 30
    # anchors see surface: some voxels near zero TSDF (quantised 127.5)
    assert (np.abs(a["0.6m32"].astype(int) - 127) < 20).any()


def test_patch_sets_and_their_cache(seq_dataset, tmp_path):
    ds = Dataset(seq_dataset)
    cfg = small_cfg()
    static = build_patch_set(ds, "static", cfg, cache_dir=tmp_path, progress=False)
    assert len(static) > 0 and np.all(static.kind == 0)
    assert static.positive_turn.shape == (len(static),)
    assert static.negatives["1.2m32"].shape[1:] == (32, 32, 32)
    assert set(static.negative_scene) == {0, 1}
    (folder,) = tmp_path.glob("static-*")  # the set's cache: one file per scene
    assert sorted(f.name for f in folder.iterdir()) == ["scene-00000.npz", "scene-00001.npz"]
    again = build_patch_set(ds, "static", cfg, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(again.anchor["0.3m30"], static.anchor["0.3m30"])
    # other settings: another key, never the stale file
    other = small_cfg()
    other.refine_radius = 0.09
    assert cache_key(ds, "train", "static", other) != cache_key(ds, "train", "static", cfg)
    # a scan file that changed: another key too
    import os

    key = cache_key(ds, "train", "static", cfg)
    mesh = seq_dataset / ds.scenes[0].reference / "mesh.refined.v2.obj"
    st = mesh.stat()
    os.utime(mesh, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    try:
        assert cache_key(ds, "train", "static", cfg) != key
    finally:
        os.utime(mesh, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert cache_key(ds, "train", "static", cfg) == key
    assert static.near["0.6m32"].shape == static.anchor["0.6m32"].shape
    np.testing.assert_array_equal(again.near["1.2m32"], static.near["1.2m32"])
    assert static.anchor_pos.shape == (len(static), 3) and static.room == {}
    np.testing.assert_array_equal(again.pair_scan, static.pair_scan)
    if any(e.transform is not None for _, r in ds.pairs() for e in r.rigid):
        dyn = build_patch_set(ds, "dynamic", cfg, cache_dir=tmp_path, progress=False)
        assert np.all(dyn.kind == 1)
        assert dyn.near["0.3m30"].shape == dyn.anchor["0.3m30"].shape
        # the room pool: patches of the pairs' own rescans, where they were sampled
        assert dyn.room["0.6m32"].shape[0] == len(dyn.room_pos) == len(dyn.room_scan) > 0
        assert set(dyn.room_scan) <= set(dyn.pair_scan)
        back = build_patch_set(ds, "dynamic", cfg, cache_dir=tmp_path, progress=False)
        np.testing.assert_array_equal(back.room["1.2m32"], dyn.room["1.2m32"])
        # each pair's turn is one of its rescan's ground-truth turns, kept by the cache
        from rio3d.geometry.rotations import yaw_rad

        turns = {round(yaw_rad(e.transform[:3, :3]), 4) for _, r in ds.pairs()
                 for e in r.rigid if e.transform is not None}
        assert {round(float(t), 4) for t in dyn.positive_turn} <= turns
        np.testing.assert_array_equal(back.positive_turn, dyn.positive_turn)
        np.testing.assert_array_equal(back.room_pos, dyn.room_pos)
        # the pool draws from a stream of its own: the pairs are those of a set without it
        bare = small_cfg()
        bare.room_per_scan = 0
        plain = build_patch_set(ds, "dynamic", bare, progress=False)
        assert plain.room == {} and plain.room_pos is None
        np.testing.assert_array_equal(plain.anchor["0.6m32"], dyn.anchor["0.6m32"])
        np.testing.assert_array_equal(plain.near["0.6m32"], dyn.near["0.6m32"])
        np.testing.assert_array_equal(plain.negatives["0.6m32"], dyn.negatives["0.6m32"])
    without = small_cfg()
    without.near_negatives = False
    assert build_patch_set(ds, "static", without, progress=False).near == {}
    with pytest.raises(ValueError):
        build_patch_set(ds, "sideways", cfg)


def test_workers_do_not_change_the_patches(seq_dataset):
    ds = Dataset(seq_dataset)
    cfg = small_cfg()
    one = build_patch_set(ds, "dynamic", cfg, progress=False, workers=1)
    two = build_patch_set(ds, "dynamic", cfg, progress=False, workers=2)
    for k in one.anchor:
        np.testing.assert_array_equal(one.anchor[k], two.anchor[k])
        np.testing.assert_array_equal(one.negatives[k], two.negatives[k])
        np.testing.assert_array_equal(one.near[k], two.near[k])
        np.testing.assert_array_equal(one.room[k], two.room[k])
    np.testing.assert_array_equal(one.anchor_scene, two.anchor_scene)
    np.testing.assert_array_equal(one.room_pos, two.room_pos)


def _same_sets(a, b):
    for name in ("anchor", "positive", "negatives", "near", "room"):
        assert set(getattr(a, name)) == set(getattr(b, name))
        for k, v in getattr(a, name).items():
            np.testing.assert_array_equal(v, getattr(b, name)[k])
    for name in ("anchor_scene", "negative_scene", "kind", "anchor_pos", "positive_pos",
                 "near_pos", "pair_scan", "room_pos", "room_scan"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y)
            assert x.dtype == y.dtype


@pytest.mark.parametrize("stage", ["static", "dynamic"])
def test_an_interrupted_build_resumes_with_the_scenes_it_had_not_finished(
        seq_dataset, tmp_path, monkeypatch, stage):
    """Each scene goes to a file of its own as it is built: a build stopped after the first
    scene builds only the second when run again, and gives the set a build without a cache
    gives; the complete folder is then read back as the set, building nothing."""
    import rio3d.models.build as B

    ds = Dataset(seq_dataset)
    cfg = small_cfg()
    real = B._scene_worker
    built = []

    def stops_at_the_second(job):
        if job[3] == 1:
            raise KeyboardInterrupt
        built.append(job[3])
        return real(job)

    monkeypatch.setattr(B, "_scene_worker", stops_at_the_second)
    with pytest.raises(KeyboardInterrupt):
        build_patch_set(ds, stage, cfg, cache_dir=tmp_path, progress=False)
    (parts,) = tmp_path.glob(f"{stage}-*")
    assert [p.name for p in parts.iterdir()] == ["scene-00000.npz"]

    def counts(job):
        built.append(job[3])
        return real(job)

    built.clear()
    monkeypatch.setattr(B, "_scene_worker", counts)
    resumed = build_patch_set(ds, stage, cfg, cache_dir=tmp_path, progress=False)
    assert built == [1]
    assert sorted(p.name for p in parts.iterdir()) == ["scene-00000.npz", "scene-00001.npz"]
    _same_sets(resumed, build_patch_set(ds, stage, cfg, progress=False))
    built.clear()
    _same_sets(resumed, build_patch_set(ds, stage, cfg, cache_dir=tmp_path, progress=False))
    assert built == []
