"""The pipeline end to end on a tiny synthetic dataset."""

import hashlib
import json

import numpy as np
import pytest

from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
from rio3d.cli.main import main
from rio3d.dataset.obj import Mesh, read_obj, write_obj
from rio3d.dataset.root import Dataset
from rio3d.descriptors import make_descriptor
from rio3d.errors import DatasetError
from rio3d.pose.pipeline import relocalize_pair


def first_pair(root):
    ds = Dataset(root)
    scene, rescan = ds.pairs()[0]
    return ds, scene.reference, rescan.scan_id


def test_relocalize_pair_is_deterministic(tiny_dataset):
    ds, ref, res = first_pair(tiny_dataset)
    a = relocalize_pair(ds, ref, res, make_descriptor("fpfh"))
    b = relocalize_pair(ds, ref, res, make_descriptor("fpfh"))
    assert [p.instance for p in a.poses] == [e.instance_reference for e in ds.rescan(res).rigid]
    for p, q in zip(a.poses, b.poses, strict=True):
        np.testing.assert_array_equal(p.transform, q.transform)
    for p in a.predictions():
        assert p.reference == ref and p.rescan == res and p.transform.shape == (4, 4)


def test_wrong_pair_and_instance(tiny_dataset):
    ds, ref, res = first_pair(tiny_dataset)
    other = ds.scenes[1].reference
    with pytest.raises(DatasetError, match="not of"):
        relocalize_pair(ds, other, res, make_descriptor("fpfh"))
    with pytest.raises(DatasetError, match="no labelled vertex"):
        relocalize_pair(ds, ref, res, make_descriptor("fpfh"), instances=[999])


def test_scans_given_as_point_clouds(tiny_dataset, tmp_path):
    """The same dataset with every mesh stripped of its faces still runs."""
    import shutil

    root = tmp_path / "pc"
    shutil.copytree(tiny_dataset, root, ignore=shutil.ignore_patterns(".synth"))
    for obj in root.glob("*/mesh.refined.v2.obj"):
        m = read_obj(obj)
        write_obj(obj, Mesh(m.vertices, np.zeros((0, 3), np.int64), m.colors))
    ds, ref, res = first_pair(root)
    assert ds.scan(ref).mesh.is_point_cloud
    for method in ("fpfh", "shot"):
        out = relocalize_pair(ds, ref, res, make_descriptor(method))
        assert len(out.poses) == len(ds.rescan(res).rigid)


def test_cli_relocalize_and_export(tiny_dataset, tmp_path, capsys):
    ds, ref, res = first_pair(tiny_dataset)
    out = tmp_path / "p.json"
    assert main(["relocalize", str(tiny_dataset), "--reference", ref, "--rescan", res,
                 "--method", "shot", "--out", str(out), "--export", str(tmp_path / "ply")]) == 0
    preds = json.loads(out.read_text())["predictions"]
    assert len(preds) == len(ds.rescan(res).rigid)
    assert (tmp_path / "ply" / "rescan.ply").is_file()
    assert len(list((tmp_path / "ply").glob("instance-*.ply"))) == len(preds)
    assert main(["evaluate", str(tiny_dataset), str(out), "--json"]) == 0
    cached = tmp_path / "p-cached.json"
    for _ in range(2):  # computed and kept, then read back: the same predictions
        assert main(["relocalize", str(tiny_dataset), "--reference", ref, "--rescan", res,
                     "--method", "shot", "--out", str(cached),
                     "--feature-cache", str(tmp_path / "features")]) == 0
        assert json.loads(cached.read_text())["predictions"] == preds
    assert list((tmp_path / "features" / "shot").glob("*/*.npy"))
    assert main(["relocalize", str(tiny_dataset), "--reference", ref, "--rescan", res,
                 "--method", "sift", "--out", str(out)]) == 2


def test_tiny_benchmark_and_resume(tiny_dataset, tmp_path):
    cfg = BenchmarkConfig(root=tiny_dataset, out=tmp_path / "bench", methods=("fpfh", "shot"))
    summaries = run_benchmark(cfg, progress=False)
    for m in ("fpfh", "shot"):
        d = tmp_path / "bench" / m
        metrics = json.loads((d / "metrics.json").read_text())
        assert metrics == summaries[m]
        assert metrics["instances"] == sum(len(r.rigid) for _, r in Dataset(tiny_dataset).pairs())
        timing = json.loads((d / "timing.json").read_text())
        assert set(timing) == {"pairs", "seconds_per_pair", "keypoints_per_second",
                               "keypoints_read_from_cache"}
        assert timing["pairs"] == 2 and timing["keypoints_per_second"] > 0
        assert timing["keypoints_read_from_cache"] == 0
        assert timing["seconds_per_pair"]["total"] == pytest.approx(
            sum(v for k, v in timing["seconds_per_pair"].items() if k != "total"))
    tables = (tmp_path / "bench" / "tables.md").read_text()
    assert "| fpfh |" in tables and "| shot |" in tables
    # a second run finds every pair done and writes the same predictions
    before = (tmp_path / "bench" / "fpfh" / "predictions.json").read_text()
    pair_file = next((tmp_path / "bench" / "fpfh" / "pairs").iterdir())
    mtime = pair_file.stat().st_mtime_ns
    run_benchmark(cfg, progress=False)
    assert pair_file.stat().st_mtime_ns == mtime
    assert (tmp_path / "bench" / "fpfh" / "predictions.json").read_text() == before


def moved_copy(tiny_dataset, tmp_path):
    """A constructed pair: the first reference scan of the tiny dataset, and a rescan that is
    the same mesh with its largest movable object moved 0.8 m and turned by 60 degrees (in
    a frame of its own), so that leaving it in place is far from right."""
    import shutil

    from rio3d.dataset.meta import Rescan, RigidEntry, Scene, write_scenes, write_splits
    from rio3d.dataset.ply import LabelledMesh, write_labels_ply
    from rio3d.dataset.scan import Scan
    from rio3d.geometry.rotations import rotation_z
    from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform

    ds = Dataset(tiny_dataset)
    ref_id = ds.scenes[0].reference
    root = tmp_path / "moved"
    shutil.copytree(tiny_dataset / ref_id, root / ref_id)
    ref = Scan(root / ref_id)
    labels = ref.labels
    skip = {"wall", "floor", "ceiling", "door", "doorframe", "window", "curtain"}
    names = ref.instance_labels()
    ids = [i for i in labels.instance_ids() if names.get(int(i)) not in skip]
    inst = int(max(ids, key=lambda i: labels.instance_mask(int(i)).sum()))
    mask = labels.instance_mask(inst)
    c = labels.vertices[mask].mean(0)
    motion = make_transform(rotation_z(np.radians(60)), c - rotation_z(np.radians(60)) @ c
                            + np.array([0.8, -0.3, 0.0]))
    M = make_transform(rotation_z(np.radians(25)), [0.5, 0.2, 0.0])  # rescan -> reference
    to_rescan = invert_transform(M)
    v = apply_transform(to_rescan, labels.vertices.astype(np.float64))
    v[mask] = apply_transform(to_rescan @ motion, labels.vertices[mask].astype(np.float64))
    res_id = "moved-rescan"
    (root / res_id).mkdir()
    m = ref.mesh
    write_obj(root / res_id / "mesh.refined.v2.obj", Mesh(v, m.faces, m.colors))
    write_labels_ply(root / res_id / "labels.instances.annotated.v2.ply", LabelledMesh(
        v.astype(np.float32), labels.colors, labels.faces, labels.object_id, labels.global_id,
        labels.nyu40, labels.eigen13, labels.rio27))
    shutil.copy(root / ref_id / "semseg.v2.json", root / res_id / "semseg.v2.json")
    scene = Scene(ref_id, "test", [Rescan(res_id, M, [RigidEntry(inst, inst, transform=(
        to_rescan @ motion))], [], [])])
    write_scenes(root / "3RScan.json", [scene])
    write_splits(root / "splits", [scene])
    return root


@pytest.mark.parametrize("method", ["fpfh", "rio", "search", "fpfh+search"])
def test_a_moved_object_is_found(tiny_dataset, tmp_path, method):
    """End to end on a constructed pair: the pipeline finds an object moved far (the
    identity pose is wrong by metres), with the hand-crafted and the shipped learned
    descriptor alike, and with the correspondence-free search alone or added."""
    root = moved_copy(tiny_dataset, tmp_path)
    s = run_benchmark(BenchmarkConfig(root=root, out=tmp_path / "b", methods=(method,)),
                      progress=False)[method]
    assert s["instances"] == 1
    assert s["at_10cm_10deg"]["recall"] == 100.0


@pytest.mark.parametrize("method", ["fpfh", "search"])
@pytest.mark.parametrize("changes", ["mask", "off"])
def test_a_moved_object_is_found_with_or_without_the_change_masks(tiny_dataset, tmp_path,
                                                                    method, changes):
    """The same pair with the change masks on and off (the alignment of the rescan's own
    frame estimated from the scans), and hypotheses refined and turned before the choice."""
    import json

    from rio3d.pose.relocalize import RelocalizerConfig

    root = moved_copy(tiny_dataset, tmp_path)
    cfg = RelocalizerConfig()
    cfg.changes.mode, cfg.verify.refine_top, cfg.verify.turns = changes, 5, 4
    s = run_benchmark(BenchmarkConfig(root=root, out=tmp_path / "b", methods=(method,),
                                      reloc=cfg), progress=False)[method]
    assert s["at_10cm_10deg"]["recall"] == 100.0
    timing = json.loads((tmp_path / "b" / method / "timing.json").read_text())
    assert (timing["seconds_per_pair"]["changes"] > 0) == (changes == "mask")


@pytest.mark.parametrize("method", ["fpfh", "rio"])
def test_one_or_two_threads_give_the_same_predictions(tiny_dataset, tmp_path, method):
    """`--threads 1` and `--threads 2`, each in its own process (Open3D reads its thread
    count when it loads): the predictions files are identical byte for byte."""
    import subprocess
    import sys

    _, ref, res = first_pair(tiny_dataset)
    outs = []
    for n in (1, 2):
        out = tmp_path / f"p{n}.json"
        subprocess.run([sys.executable, "-m", "rio3d.cli.main", "relocalize",
                        str(tiny_dataset), "--reference", ref, "--rescan", res, "--method",
                        method, "--threads", str(n), "--out", str(out)], check=True,
                       capture_output=True)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def test_a_benchmark_killed_midway_resumes_exactly(tiny_dataset, tmp_path):
    """SIGKILL a benchmark as soon as its first pair file is written, start it again, and
    it ends with the predictions, metrics and diagnostics of an uninterrupted run."""
    from tests.conftest import run_killed

    args = ["benchmark", str(tiny_dataset), "--methods", "fpfh,shot", "--quiet"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert main([*args, "--out", str(whole)]) == 0
    run_killed([*args, "--out", str(killed)],
               lambda: any((killed / "fpfh" / "pairs").glob("*.json")))
    assert not (killed / "tables.md").exists()
    assert main([*args, "--out", str(killed)]) == 0
    for m in ("fpfh", "shot"):
        for f in ("predictions.json", "metrics.json", "instances.json"):
            assert (killed / m / f).read_bytes() == (whole / m / f).read_bytes(), (m, f)


def test_the_weights_used_are_recorded_and_other_weights_recompute(tiny_dataset, tmp_path,
                                                                   monkeypatch):
    """A benchmark records which weights each learned method loaded. Installing a model
    (in the user cache) or naming one with --weights changes the pair stamps, so that no
    pair made with other weights is reused; a copy of the shipped file stamps as the
    shipped file does."""
    import shutil

    from rio3d.benchmark.runner import pair_stamp
    from rio3d.descriptors.weights import shipped_weights
    from rio3d.utils.cache import installed_model_path

    monkeypatch.setenv("RIO3D_CACHE", str(tmp_path / "cache"))
    root = moved_copy(tiny_dataset, tmp_path)
    ds = Dataset(root)
    ref, rid = ds.scenes[0].reference, ds.scenes[0].scans[0].scan_id
    copy = tmp_path / "rio-copy.pt"
    shutil.copyfile(shipped_weights("rio"), copy)
    out = tmp_path / "b"
    assert main(["benchmark", str(root), "--methods", "fpfh+rio", "--out", str(out),
                 "--quiet", "--weights", f"rio={copy}"]) == 0
    w = json.loads((out / "fpfh+rio" / "weights.json").read_text())
    assert list(w) == ["rio"] and w["rio"]["source"] == "--weights"
    assert w["rio"]["path"] == str(copy)
    assert w["rio"]["sha256"] == hashlib.sha256(copy.read_bytes()).hexdigest()
    assert f"`rio` --weights (`{copy}`" in (out / "tables.md").read_text()
    assert "Learned views: 4 turns matched as `sets`, context `scene`, turns from `off`, " \
        "features' agreement from the `unturned` view." in (out / "tables.md").read_text()

    def stamp(weights=None, method="rio"):
        return pair_stamp(BenchmarkConfig(root=root, out=out, weights=weights or {}),
                          method, ref, rid)

    shipped, fpfh = stamp(), stamp(method="fpfh")
    assert stamp({"rio": copy}) == shipped
    assert stamp({"rio": shipped_weights("rio-static")}) != shipped
    installed = installed_model_path("rio")
    installed.parent.mkdir(parents=True)
    shutil.copyfile(shipped_weights("rio-static"), installed)
    assert stamp() != shipped and stamp(method="fpfh+rio") != stamp({"rio": copy}, "fpfh+rio")
    assert stamp({"rio": copy}) == shipped and stamp(method="fpfh") == fpfh
    # FPFH on another cloud stamps anew (it is a setting of the re-localizer)
    for voxel in (None, 0.06):
        other = BenchmarkConfig(root=root, out=out)
        other.reloc.fpfh_voxel = voxel
        assert pair_stamp(other, "fpfh", ref, rid) != fpfh
    # another FPFH implementation (which every method's change masks use) stamps anew
    monkeypatch.setattr("rio3d.descriptors.fpfh.FPFH_IMPLEMENTATION", "another")
    assert stamp({"rio": copy}) != shipped and stamp(method="fpfh") != fpfh


def test_a_references_coarse_features_are_computed_once_for_its_rescans(tiny_dataset,
                                                                         monkeypatch):
    """The change masks' alignment computes the reference's coarse FPFH once and keeps it on
    the reference's geometry: a second rescan (here the same one again) computes only its
    own, and the masks equal those computed from nothing, to the bit."""
    import rio3d.pose.changes as changes
    from rio3d.pose.changes import ChangeConfig, detect_changes
    from rio3d.pose.pipeline import change_inputs, scene_changes
    from rio3d.volumes.scene import SceneGeometry

    ds = Dataset(tiny_dataset)
    scene = ds.scenes[0]
    ref_scan = ds.scan(scene.reference)
    G_ref = SceneGeometry.from_scan(ref_scan)
    G_res = SceneGeometry.from_scan(ds.scan(scene.scans[0].scan_id))
    keypoints = G_res.cloud()[0][::20]
    cfg = ChangeConfig()
    calls = []
    real = changes.fpfh_features
    monkeypatch.setattr(changes, "fpfh_features",
                        lambda p, n, r: calls.append(len(p)) or real(p, n, r))
    first, _ = scene_changes(ref_scan, G_ref, G_res, keypoints, cfg)
    second, _ = scene_changes(ref_scan, G_ref, G_res, keypoints, cfg)
    assert len(calls) == 3  # the reference's once, the rescan's twice
    plain = detect_changes(*change_inputs(ref_scan, G_ref, G_res, keypoints), cfg,
                           G_res.cloud_tree())
    assert first is not None and plain is not None
    for got in (first, second):
        assert np.array_equal(got.alignment, plain.alignment) and got.fitness == plain.fitness
        assert np.array_equal(got.cloud_labels, plain.cloud_labels)
        assert np.array_equal(got.keypoint_labels, plain.keypoint_labels)


def test_the_aligned_source_is_the_reference_turned_by_the_rooms_remainder():
    """``aligned_source``: the reference turned by the alignment's turn about the vertical
    less its nearest quarter turn (here 1.9 rad: 1.9 - pi/2), its volumes only around the
    objects; None without an alignment."""
    from rio3d.geometry.rotations import rotation_z
    from rio3d.geometry.transforms import make_transform
    from rio3d.pose.changes import SceneChanges
    from rio3d.pose.pipeline import aligned_source
    from rio3d.volumes.scene import SceneGeometry

    rng = np.random.default_rng(0)
    ref = SceneGeometry(rng.uniform(-1, 1, (500, 3)))
    changes = SceneChanges(make_transform(rotation_z(1.9), [0.4, -2.0, 0.01]), 0.9,
                           np.zeros(0, int), np.zeros(0, int))
    obj = ref.vertices[:50]
    G, R = aligned_source(ref, changes, [obj])
    np.testing.assert_allclose(R, rotation_z(1.9 - np.pi / 2), atol=1e-12)
    np.testing.assert_allclose(G.vertices, ref.vertices @ R.T)
    lo, hi = G._region
    assert np.all(lo <= (obj @ R.T).min(0)) and np.all(hi >= (obj @ R.T).max(0))
    assert aligned_source(ref, None, [obj]) is None


def test_a_moved_object_is_found_with_the_turns_aligned_to_the_room(tiny_dataset, tmp_path):
    """End to end with ``learned_align="room"`` and the shipped rio: the moved object is
    found, and its turned views come from the turned reference (counted as described)."""
    from rio3d.pose.relocalize import RelocalizerConfig

    root = moved_copy(tiny_dataset, tmp_path)
    cfg = RelocalizerConfig(learned_align="room")
    s = run_benchmark(BenchmarkConfig(root=root, out=tmp_path / "b", methods=("rio",),
                                      reloc=cfg), progress=False)["rio"]
    assert s["at_10cm_10deg"]["recall"] == 100.0
