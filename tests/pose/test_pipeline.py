"""The pipeline end to end on a tiny synthetic dataset."""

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
        assert set(timing) == {"pairs", "seconds_per_pair", "keypoints_per_second"}
        assert timing["pairs"] == 2 and timing["keypoints_per_second"] > 0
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


@pytest.mark.parametrize("method", ["fpfh", "rio"])
def test_a_moved_object_is_found(tiny_dataset, tmp_path, method):
    """End to end on a constructed pair: the pipeline finds an object moved far (the
    identity pose is wrong by metres), with the hand-crafted and the shipped learned
    descriptor alike."""
    root = moved_copy(tiny_dataset, tmp_path)
    s = run_benchmark(BenchmarkConfig(root=root, out=tmp_path / "b", methods=(method,)),
                      progress=False)[method]
    assert s["instances"] == 1
    assert s["at_10cm_10deg"]["recall"] == 100.0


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
