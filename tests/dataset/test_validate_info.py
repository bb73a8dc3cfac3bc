import json

from rio3d.dataset.info import dataset_info, format_info
from rio3d.dataset.root import Dataset
from rio3d.dataset.validate import validate_dataset


def test_info_counts(toy):
    info = dataset_info(Dataset(toy.root))
    assert info == {
        "scenes": 1, "splits": {"train": 0, "validation": 0, "test": 1}, "scans": 2,
        "rescans": 1, "rescans_with_transform": 1, "rigid": 3, "rigid_with_transform": 3,
        "removed": 1, "nonrigid": 0, "symmetry": {"none": 2, "C2": 0, "C4": 1, "Cinf": 0},
        "ambiguity_groups": 1,
    }
    assert "ambiguity groups" in format_info(info, "x")


def test_info_without_scan_folders(tmp_path, toy):
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "3RScan.json").write_text((toy.root / "3RScan.json").read_text())
    assert dataset_info(Dataset(tmp_path / "meta"))["scans"] == 2
    assert validate_dataset(tmp_path / "meta") == []


def test_validate_clean(toy):
    assert validate_dataset(toy.root) == []


def test_validate_reports_each_problem_with_path(toy):
    ref = toy.root / toy.ref
    (ref / "semseg.v2.json").write_text("{")
    obj = (toy.root / toy.rescan / "mesh.refined.v2.obj")
    obj.write_text(obj.read_text() + "v 9 9 9 0.5 0.5 0.5\n")
    meta = json.loads((toy.root / "3RScan.json").read_text())
    meta[0]["scans"][0]["rigid"][0]["instance_rescan"] = 77
    (toy.root / "3RScan.json").write_text(json.dumps(meta))
    (toy.root / "splits" / "train.txt").write_text(f"{toy.ref}\n")
    problems = validate_dataset(toy.root)
    text = "\n".join(map(str, problems))
    assert "semseg.v2.json: malformed JSON" in text
    assert "labels.instances.annotated.v2.ply: 32 vertices, but mesh.refined.v2.obj has 33" in text
    assert "[77]" in text
    assert "train.txt" in text and "is a test scene" in text


def test_validate_missing_files(toy):
    (toy.root / toy.rescan / "labels.instances.annotated.v2.ply").unlink()
    problems = validate_dataset(toy.root)
    assert any("labels.instances.annotated.v2.ply: file missing" in str(p) for p in problems)
    assert validate_dataset(toy.root / "nothing")[0].message.startswith("dataset root not found")


def test_an_instance_both_rigid_and_nonrigid_is_named(toy):
    """A rigid change with a transform that the rescan also lists as non-rigid has no
    ground-truth pose: the validator names it, and the evaluator refuses it in one line."""
    import numpy as np
    import pytest

    from rio3d.benchmark.evaluate import evaluate
    from rio3d.dataset.predictions import Prediction
    from rio3d.errors import DatasetError

    meta = json.loads((toy.root / "3RScan.json").read_text())
    inst = meta[0]["scans"][0]["rigid"][0]["instance_reference"]
    meta[0]["scans"][0]["nonrigid"] = [inst]
    (toy.root / "3RScan.json").write_text(json.dumps(meta))
    text = "\n".join(map(str, validate_dataset(toy.root)))
    assert f"3RScan.json: rescan {toy.rescan}: instances [{inst}] are rigid changes and " \
        "also non-rigid or removed" in text
    with pytest.raises(DatasetError, match=f"instance {inst} has a rigid transform but is "
                                           "also listed as non-rigid"):
        evaluate(Dataset(toy.root), [Prediction(toy.ref, toy.rescan, inst, np.eye(4))])
