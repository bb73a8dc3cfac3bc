import json

import numpy as np
import pytest

from rio3d.dataset.meta import objects_to_json, parse_objects, parse_scenes, scenes_to_json
from rio3d.dataset.root import Dataset
from rio3d.errors import DatasetError

T16 = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0.25, 0, 1]

REAL_LIKE = [
    {"reference": "a", "type": "train", "ambiguity": [[{"instance_source": 3,
                                                        "instance_target": 4,
                                                        "transform": T16}]],
     "scans": [{"reference": "a1", "transform": T16,
                "rigid": [{"instance_reference": 3, "instance_rescan": 3, "symmetry": 2,
                           "transform": T16}],
                "nonrigid": [9], "removed": [5], "light_change": True}]},
    {"reference": "b", "type": "test",
     "scans": [{"reference": "b1", "rigid": [1, 2], "nonrigid": [], "removed": []}]},
]


def test_parse_every_field_and_roundtrip(tmp_path):
    scenes = parse_scenes(json.loads(json.dumps(REAL_LIKE)), tmp_path / "3RScan.json")
    a, b = scenes
    assert a.split == "train" and b.split == "test"
    r = a.scans[0]
    np.testing.assert_allclose(r.transform[:3, 3], [0.5, 0.25, 0])
    assert r.rigid[0].symmetry == 2 and r.removed == [5] and r.nonrigid == [9]
    assert r.extra == {"light_change": True}
    assert a.ambiguity[0][0].instance_target == 4
    # test split: bare ids, no transforms
    assert b.scans[0].transform is None
    assert [e.instance_reference for e in b.scans[0].rigid] == [1, 2]
    assert all(e.transform is None for e in b.scans[0].rigid)
    assert scenes_to_json(scenes) == REAL_LIKE


@pytest.mark.parametrize(("data", "needle"), [
    ({}, "expected a list of scenes"),
    ([{"type": "train"}], "missing key 'reference'"),
    ([{"reference": "a", "type": "dev"}], "is not one of"),
    ([{"reference": "a", "scans": [{"reference": "b", "transform": [1, 2]}]}], "16 numbers"),
    ([{"reference": "a", "scans": [{"reference": "b", "rigid": [{"instance_reference": 1,
                                                                 "symmetry": 9}]}]}],
     "symmetry"),
    ([{"reference": "a", "scans": [{"reference": "a"}]}], "more than once"),
])
def test_bad_structure(tmp_path, data, needle):
    with pytest.raises(DatasetError) as ei:
        parse_scenes(data, tmp_path / "3RScan.json")
    assert needle in str(ei.value)
    assert str(tmp_path / "3RScan.json") in str(ei.value)


def test_objects_json_roundtrip(tmp_path):
    data = {"scans": [{"scan": "a", "objects": [
        {"id": "12", "global_id": "5", "label": "chair", "ply_color": "#aec7e8",
         "attributes": {"color": ["red"]}, "nyu40": "5"}]}]}
    objs = parse_objects(data, tmp_path / "objects.json")
    assert objs["a"][0].id == 12 and objs["a"][0].global_id == 5
    assert objects_to_json(objs) == data


def test_dataset_opens_metadata_only(tmp_path):
    (tmp_path / "3RScan.json").write_text(json.dumps(REAL_LIKE))
    ds = Dataset(tmp_path)
    assert ds.scan_ids == ["a", "a1", "b", "b1"]
    assert ds.scene_of("a1").reference == "a"
    assert ds.is_reference("a") and not ds.is_reference("a1")
    assert [r.scan_id for _, r in ds.pairs("test")] == ["b1"]
    assert ds.objects == {} and ds.split_files == {}
    with pytest.raises(DatasetError, match="unknown scan id"):
        ds.scan("zzz")
    with pytest.raises(DatasetError, match="not a rescan"):
        ds.rescan("a")


def test_dataset_keeps_its_recent_scans_open(tmp_path, monkeypatch):
    import rio3d.dataset.root as root

    (tmp_path / "3RScan.json").write_text(json.dumps(REAL_LIKE))
    ds = Dataset(tmp_path)
    a = ds.scan("a")
    assert ds.scan("a") is a  # what it has read is read once
    monkeypatch.setattr(root, "OPEN_SCANS", 2)
    ds.scan("a1")
    assert ds.scan("a") is a  # asked for again: the most recent
    ds.scan("b")
    ds.scan("b1")
    assert len(ds._open) == 2 and ds.scan("a") is not a  # bounded: the oldest let go


def test_missing_root_and_file(tmp_path):
    with pytest.raises(DatasetError, match="not found"):
        Dataset(tmp_path / "nope")
    with pytest.raises(DatasetError, match=r"3RScan\.json: file not found"):
        Dataset(tmp_path)
    (tmp_path / "3RScan.json").write_text("[{")
    with pytest.raises(DatasetError, match="malformed JSON"):
        Dataset(tmp_path)
