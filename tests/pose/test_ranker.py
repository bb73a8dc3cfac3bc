"""The verifier's ranker: its inputs on constructed poses, its fit on constructed choices,
its file, and its settings validated with a clear error (the pipeline with it:
tests/pose/test_relocalize.py; fitted on benchmark runs: tests/benchmark/test_verifier_fit.py)."""

import json

import numpy as np
import pytest

from rio3d.errors import UsageError
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import make_transform
from rio3d.pose.ranker import (
    FEATURES,
    INPUTS,
    Ranker,
    choice_counts,
    fit_ranker,
    load_ranker,
    pose_features,
    ranker_digest,
    shipped_path,
)


def _column(name: str) -> int:
    return FEATURES.index(name)


def test_pose_features_of_constructed_poses():
    """Three refined poses of an object centred at the origin: two within a few centimetres
    and degrees of each other (consensus), one half-turned and 1 m away; ICP moved the
    first by 10 cm; the room's alignment is the identity."""
    refined = np.stack([make_transform(rotation_z(0.0), [0.0, 0.0, 0.0]),
                        make_transform(rotation_z(np.radians(5)), [0.03, 0.0, 0.0]),
                        make_transform(rotation_z(np.pi), [1.0, 0.0, 0.0])])
    tried = refined.copy()
    tried[0, :3, 3] = [0.1, 0.0, 0.0]
    ones = np.ones(3)
    X = pose_features(refined, tried, np.zeros(3), ones * 0.8, ones * 0.1, ones * 0.6,
                      ones * 0.7, ones * 0.3, ones * 0.2, ones * 0.5, ones * 0.4,
                      np.array([0, 0, 1 / 3]), np.array([1.0, 0.0, -1.0]), np.eye(4))
    assert X.shape == (3, len(FEATURES))
    np.testing.assert_allclose(X[:, _column("consensus")], [0.5, 0.5, 0.0])
    np.testing.assert_allclose(X[:, _column("room_turn")], [0.0, 5 / 180, 1.0], atol=1e-9)
    np.testing.assert_allclose(X[:, _column("room_shift")], [0.0, 0.03, 1.0], atol=1e-9)
    np.testing.assert_allclose(X[:, _column("icp_shift")], [0.1, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(X[:, _column("icp_turn")], 0.0, atol=1e-9)
    np.testing.assert_allclose(X[:, _column("turn_cos")], [1.0, 0.0, -1.0])
    np.testing.assert_allclose(X[:, _column("surface")], 0.8)
    np.testing.assert_allclose(X[:, _column("color")], 0.6)
    # without the room's alignment the room terms are 0
    Y = pose_features(refined, tried, np.zeros(3), ones, ones, ones, ones, ones, ones, ones,
                      ones, ones, ones, None)
    assert not Y[:, [_column("room_turn"), _column("room_shift")]].any()


def _choices(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Objects of 6 poses each: the right one has the higher ``features`` column, and the
    ``surface`` column is noise that favours a wrong one half the time."""
    out = []
    for _ in range(n):
        X = rng.normal(size=(6, len(FEATURES)))
        y = np.zeros(6, bool)
        right = int(rng.integers(6))
        y[right] = True
        X[right, _column("features")] += 2.5
        out.append((X, y))
    return out


def test_fit_learns_the_telling_feature_and_generalises():
    rng = np.random.default_rng(0)
    fitted = fit_ranker(_choices(rng, 200), l2=0.1)
    w = fitted.weights
    base = w[:len(FEATURES)]
    assert base[_column("features")] > 3 * np.abs(np.delete(base, _column("features"))).max()
    held = [(X, y, 0) for X, y in _choices(rng, 200)]
    counts = choice_counts(held, fitted)
    assert counts["objects"] == 200 and counts["oracle"] == 200
    assert counts["ranker"] >= 170 > 60 >= counts["run"]  # the run's index 0: chance
    assert fitted.about["objects_fitted"] == 200 and fitted.about["converged"]


def test_objects_all_right_or_all_wrong_teach_nothing():
    X = np.zeros((3, len(FEATURES)))
    with pytest.raises(UsageError, match="none has both"):
        fit_ranker([(X, np.ones(3, bool)), (X, np.zeros(3, bool))])


def test_the_file_round_trips_and_bad_files_are_named(tmp_path):
    r = fit_ranker(_choices(np.random.default_rng(1), 30), about={"runs": ["x"]})
    path = tmp_path / "r.json"
    path.write_text(json.dumps(r.to_json()))
    back = load_ranker(str(path))
    np.testing.assert_array_equal(back.weights, r.weights)
    X = np.random.default_rng(2).normal(size=(5, len(FEATURES)))
    np.testing.assert_array_equal(back.scores(X), r.scores(X))
    assert back.features == INPUTS
    assert back.about["runs"] == ["x"]
    assert load_ranker("off") is None and load_ranker(None) is None
    assert ranker_digest("off") is None and len(ranker_digest(str(path))) == 16
    with pytest.raises(UsageError, match=r"missing\.json: cannot read"):
        load_ranker(str(tmp_path / "missing.json"))
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(UsageError, match=r"bad\.json: not JSON"):
        load_ranker(str(tmp_path / "bad.json"))
    other = r.to_json() | {"features": ["surface"]}
    (tmp_path / "other.json").write_text(json.dumps(other))
    with pytest.raises(UsageError, match=r"other\.json: its features"):
        load_ranker(str(tmp_path / "other.json"))
    (tmp_path / "short.json").write_text(json.dumps(r.to_json() | {"weights": [1.0]}))
    with pytest.raises(UsageError, match=r"short\.json: a ranker needs one weight"):
        load_ranker(str(tmp_path / "short.json"))


def test_the_shipped_ranker_loads():
    r = load_ranker("shipped")
    assert shipped_path().is_file() and r.features == INPUTS
    assert r.about.get("runs"), "the shipped ranker says what it was fitted on"


def test_a_ranker_with_more_weights_than_features_is_refused():
    with pytest.raises(UsageError, match="one weight, mean and scale"):
        Ranker(np.zeros(3), np.zeros(len(INPUTS)), np.ones(len(INPUTS)))
    with pytest.raises(UsageError, match="scales above 0"):
        Ranker(np.zeros(len(INPUTS)), np.zeros(len(INPUTS)), np.zeros(len(INPUTS)))
