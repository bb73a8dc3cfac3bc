import numpy as np
import pytest

from rio3d.benchmark.evaluate import evaluate
from rio3d.dataset.predictions import Prediction, read_predictions, write_predictions
from rio3d.dataset.root import Dataset
from rio3d.errors import DatasetError
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import make_transform


def test_perfect_predictions(toy, tmp_path):
    preds = [Prediction(toy.ref, toy.rescan, i, toy.T[i], 1.0) for i in (1, 2, 5)]
    write_predictions(tmp_path / "p.json", preds)
    ev = evaluate(Dataset(toy.root), read_predictions(tmp_path / "p.json"))
    s = ev.summary
    assert s["instances"] == 3
    assert s["at_10cm_10deg"]["recall"] == 100.0
    per = s["per_class_at_20cm_20deg"]
    assert per["seating"] == 100.0 and per["cushions"] == 100.0
    assert per["table / cabinet"] == 100.0 and per["items"] is None


def test_missing_prediction_is_a_failure_and_twin_counts(toy):
    # Instance 2 (pillow) predicted where its twin 3 lies: correct via the ambiguity group.
    T_twin = toy.T[3] @ toy.amb
    preds = [Prediction(toy.ref, toy.rescan, 2, T_twin)]
    ev = evaluate(Dataset(toy.root), preds)
    assert ev.summary["instances"] == 3
    assert ev.summary["at_10cm_10deg"]["recall"] == pytest.approx(100 / 3)
    r2 = next(r for r in ev.results if r.instance == 2)
    assert r2.error.via == 3 and r2.rio7 == "cushions"


def test_symmetric_table_turned_counts(toy):
    c = toy.centres[5]
    R = rotation_z(np.pi / 2)
    turn = make_transform(R, c - R @ c)
    preds = [Prediction(toy.ref, toy.rescan, 5, toy.T[5] @ turn)]
    ev = evaluate(Dataset(toy.root), preds)
    r5 = next(r for r in ev.results if r.instance == 5)
    assert r5.error.rotation_deg == pytest.approx(0, abs=1e-5)


def test_wrong_ids(toy):
    ds = Dataset(toy.root)
    with pytest.raises(DatasetError, match="not a rescan"):
        evaluate(ds, [Prediction(toy.ref, "nope", 1, np.eye(4))])
    with pytest.raises(DatasetError, match="its reference is"):
        evaluate(ds, [Prediction("other", toy.rescan, 1, np.eye(4))])


def test_predictions_file_errors(tmp_path):
    p = tmp_path / "p.json"
    p.write_text('{"predictions": [{"reference": "a", "rescan": "b", "instance": 1, '
                 '"transform": [1, 2, 3]}]}')
    with pytest.raises(DatasetError, match=r"predictions\[0\].transform"):
        read_predictions(p)
    p.write_text('{"predictions": [{"reference": "a", "rescan": "b", "instance": "x"}]}')
    with pytest.raises(DatasetError, match="instance"):
        read_predictions(p)
