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


def _partly_scanned_table(toy, with_box: bool) -> None:
    """Rewrite the toy's reference so that only the -x part of table 5 (C4, 0.8 m wide) was
    scanned: its labelled vertices' box is centred 0.15 m off the table's axis. The
    annotation's box (when kept) is the whole table's, centred on the axis."""
    from rio3d.dataset.semseg import OrientedBox, read_semseg, write_semseg
    from tests.conftest import box_mesh, write_scan

    sizes = {1: (0.5, 0.4, 1.0), 2: (0.4, 0.3, 0.15), 3: (0.4, 0.3, 0.15), 4: (0.3, 0.3, 0.3)}
    labels = {1: "chair", 2: "pillow", 3: "pillow", 4: "box", 5: "table"}
    parts = [(i, labels[i], *box_mesh(toy.centres[i], sizes[i])) for i in sizes]
    c = toy.centres[5]
    parts.append((5, "table", *box_mesh(c + [-0.15, 0.0, 0.0], (0.5, 0.8, 0.8))))
    folder = toy.root / toy.ref
    write_scan(folder, toy.ref, parts)
    s = read_semseg(folder / "semseg.v2.json")
    for g in s.groups:
        if g.object_id == 5:
            g.obb = OrientedBox(c.copy(), np.array([0.8, 0.8, 0.8]), np.eye(3)) if with_box \
                else None
    write_semseg(folder / "semseg.v2.json", s)


@pytest.mark.parametrize("with_box", [True, False])
def test_symmetry_axis_from_the_annotated_box(toy, with_box):
    """A quarter turn of a C4 table about its true axis is correct when the annotation has a
    box; without one the axis comes from the partly scanned vertices, 15 cm off, and the
    same prediction is scored 21 cm off."""
    _partly_scanned_table(toy, with_box)
    c = toy.centres[5]
    R = rotation_z(np.pi / 2)
    pred = toy.T[5] @ make_transform(R, c - R @ c)
    ev = evaluate(Dataset(toy.root), [Prediction(toy.ref, toy.rescan, 5, pred)])
    r5 = next(r for r in ev.results if r.instance == 5)
    assert r5.error.rotation_deg == pytest.approx(0, abs=1e-5)
    if with_box:
        np.testing.assert_allclose(r5.centre[:2], c[:2], atol=1e-9)
        assert r5.error.translation_m == pytest.approx(0, abs=1e-6)
        assert r5.error.correct((0.1, 10.0))
    else:
        assert r5.error.translation_m == pytest.approx(0.15 * np.sqrt(2), abs=1e-3)
        assert not r5.error.correct((0.2, 20.0))
