"""Rerun recordings of a re-localization (rio3d[viz])."""

import sys

import pytest

from rio3d.cli.main import main
from rio3d.dataset.root import Dataset
from rio3d.errors import UsageError


def moved_pair(root):
    ds = Dataset(root)
    for scene, rescan in ds.pairs():
        if rescan.rigid:
            return scene.reference, rescan.scan_id, rescan.rigid[0].instance_reference
    pytest.skip("the tiny dataset has no moved object")


def test_relocalize_writes_a_recording_that_rerun_reads(tiny_dataset, tmp_path, capsys):
    pytest.importorskip("rerun")
    from rerun.recording import load_recording

    ref, res, inst = moved_pair(tiny_dataset)
    rrd = tmp_path / "pair.rrd"
    assert main(["relocalize", str(tiny_dataset), "--reference", ref, "--rescan", res,
                 "--method", "fpfh", "--out", str(tmp_path / "p.json"), "--rerun", str(rrd),
                 "--rerun-matches", str(inst)]) == 0
    assert "Rerun recording" in capsys.readouterr().out
    rec = load_recording(str(rrd))
    paths = {c.entity_path for c in rec.schema().component_columns()}
    assert {"/world/rescan", "/world/reference", f"/world/matches/{inst}"} <= paths
    objects = {p for p in paths if p.startswith(f"/world/objects/{inst}-")}
    assert {p.rsplit("/", 1)[1] for p in objects} == {"predicted", "true"}
    assert not list(tmp_path.glob(".*.tmp"))


def test_without_rerun_sdk_the_error_is_one_line(monkeypatch):
    from rio3d.render.recording import require_rerun

    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(UsageError, match=r"rio3d\[viz\]"):
        require_rerun()


def test_matches_of_an_instance_that_was_not_relocalized(tiny_dataset, tmp_path, capsys):
    pytest.importorskip("rerun")
    ref, res, _ = moved_pair(tiny_dataset)
    assert main(["relocalize", str(tiny_dataset), "--reference", ref, "--rescan", res,
                 "--method", "fpfh", "--out", str(tmp_path / "p.json"),
                 "--rerun", str(tmp_path / "x.rrd"), "--rerun-matches", "99999"]) == 2
    assert "99999" in capsys.readouterr().err
    assert not (tmp_path / "x.rrd").exists()
