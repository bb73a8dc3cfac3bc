"""Pictures of re-localization: what the pictures of one pair share is drawn once, and the
pictures are the same as when each is drawn alone."""

import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import make_transform
from rio3d.render import results


def _room():
    """A floor with two boxes on it (instances 1 and 2), as a labels mesh."""
    def box(lo, hi, inst):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                      for z in (lo[2], hi[2])])
        f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
        return v, f, np.full(len(v), inst)

    parts = [box((-1, -1, -0.02), (2, 2, 0), 0), box((0, 0, 0), (0.4, 0.3, 0.5), 1),
             box((1, 1, 0), (1.3, 1.5, 0.4), 2)]
    vs, fs, ids, n = [], [], [], 0
    for v, f, i in parts:
        vs.append(v)
        fs.append(f + n)
        ids.append(i)
        n += len(v)
    return SimpleNamespace(vertices=np.concatenate(vs).astype(np.float32),
                           faces=np.concatenate(fs), object_id=np.concatenate(ids))


def test_a_shared_renderer_draws_the_same_pictures_with_fewer_renders(monkeypatch):
    ref = res = _room()
    truth = {1: np.eye(4), 2: make_transform(rotation_z(0.3), [0.1, 0, 0])}
    guesses = [{1: np.eye(4), 2: np.eye(4)}, {1: make_transform(translation=[0.5, 0, 0]),
                                              2: truth[2]}]
    alone = [results.relocalization_picture(ref, res, g, truth, size=(160, 120))
             for g in guesses]
    calls = []
    real = results.render_layers
    monkeypatch.setattr(results, "render_layers",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    renderer = results.PairRenderer(ref, res, size=(160, 120))
    shared = [results.relocalization_picture(ref, res, g, truth, size=(160, 120),
                                             renderer=renderer) for g in guesses]
    for a, b in zip(alone, shared, strict=True):
        np.testing.assert_array_equal(a, b)
    # the rescan once, the truth once and each guess once (alone: 4 renders a picture)
    assert len(calls) == 4
    assert not np.array_equal(shared[0], shared[1])
    with pytest.raises(ValueError, match="renderer"):
        results.relocalization_picture(ref, res, guesses[0], truth, size=(200, 120),
                                       renderer=renderer)


def test_write_pictures_of_several_methods_equal_each_drawn_alone(tiny_dataset, tmp_path):
    from rio3d.apps.demo import write_pictures
    from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark

    bench = tmp_path / "bench"
    run_benchmark(BenchmarkConfig(root=tiny_dataset, out=bench, methods=("fpfh",)),
                  progress=False)
    shutil.copytree(bench / "fpfh", bench / "copy")  # a second method with the same poses
    both = write_pictures(tiny_dataset, bench, ("fpfh", "copy"), tmp_path / "both")
    alone = [p for m in ("fpfh", "copy")
             for p in write_pictures(tiny_dataset, bench, (m,), tmp_path / m)]
    assert [p.name for p in both] == [p.name for p in alone]
    assert [p.name.split("-")[0] for p in both] == ["fpfh"] * 2 + ["copy"] * 2
    for a, b in zip(both, alone, strict=True):
        assert a.read_bytes() == b.read_bytes()
