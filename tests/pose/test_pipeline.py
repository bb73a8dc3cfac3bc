"""The pipeline end to end on a tiny synthetic dataset."""

import json

import numpy as np
import pytest

from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
from rio3d.cli.main import main
from rio3d.dataset.obj import Mesh, read_obj, write_obj
from rio3d.dataset.predictions import Prediction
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
    # a recall floor: the pipeline must beat leaving every object where it was
    ds = Dataset(tiny_dataset)
    unmoved = [Prediction(sc.reference, r.scan_id, e.instance_reference,
                          np.linalg.inv(r.transform)) for sc, r in ds.pairs() for e in r.rigid]
    floor = evaluate(ds, unmoved).summary["at_20cm_20deg"]["recall"]
    for m in ("fpfh", "shot"):
        assert summaries[m]["at_20cm_20deg"]["recall"] >= max(floor + 15.0, 30.0), m
    # a second run finds every pair done and writes the same predictions
    before = (tmp_path / "bench" / "fpfh" / "predictions.json").read_text()
    pair_file = next((tmp_path / "bench" / "fpfh" / "pairs").iterdir())
    mtime = pair_file.stat().st_mtime_ns
    run_benchmark(cfg, progress=False)
    assert pair_file.stat().st_mtime_ns == mtime
    assert (tmp_path / "bench" / "fpfh" / "predictions.json").read_text() == before
