"""Per-instance diagnostics: visible share, true matches, oracle pose and the causes."""

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rio3d.benchmark import diagnostics as dg
from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.runner import (
    PAIR_FORMAT,
    BenchmarkConfig,
    _instance_record,
    _pair_file,
    run_benchmark,
)
from rio3d.benchmark.tables import causes_table
from rio3d.dataset.conventions import matrix_to_json
from rio3d.dataset.predictions import Prediction
from rio3d.dataset.root import Dataset
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform

# --- the pure functions ---------------------------------------------------------------------


def test_symmetry_turns():
    assert len(dg.symmetry_turns(0)) == 1
    np.testing.assert_allclose(dg.symmetry_turns(1), [0, np.pi])
    np.testing.assert_allclose(dg.symmetry_turns(2), np.arange(4) * np.pi / 2)
    assert len(dg.symmetry_turns(3)) == dg.CINF_TURNS


def test_turn_about_keeps_the_axis():
    c = np.array([2.0, -1.0, 0.5])
    T = dg.turn_about(c, 0.7)
    np.testing.assert_allclose(apply_transform(T, c[None])[0], c, atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], rotation_z(0.7))


def test_visible_share_counts_points_near_the_rescan():
    obj = np.c_[np.linspace(0, 10, 100), np.zeros(100), np.zeros(100)]
    G = make_transform(rotation_z(0.3), [1.0, 2.0, 0.0])
    moved = apply_transform(G, obj)
    rescan = moved[:40] + [0.0, 0.0, 0.02]  # 2 cm off: within 3 cm
    far = moved[40:60] + [0.0, 0.0, 0.05]  # 5 cm off: not visible
    tree = cKDTree(np.r_[rescan, far])
    assert dg.visible_share(obj, G, tree) == pytest.approx(0.4)
    assert dg.visible_share(obj[:0], G, tree) == 0.0


def test_true_matches_under_symmetry_and_twins():
    rng = np.random.default_rng(0)
    src = rng.uniform(-0.3, 0.3, (50, 3)) + [4.0, 2.0, 0.4]
    centre = src.mean(0)
    G = make_transform(rotation_z(0.5), [0.3, -0.2, 0.0])
    quarter = dg.turn_about(centre, np.pi / 2)
    # a C4 object matched to where its quarter-turned self lies
    tgt = apply_transform(G @ quarter, src)
    tgt[:10] += 0.5  # ten false matches
    none = dg.ground_truth_hypotheses([G], 0, centre)
    c4 = dg.ground_truth_hypotheses([G], 2, centre)
    assert dg.true_matches(src, tgt, none, 0.06).sum() < 5  # only points near the axis
    mask = dg.true_matches(src, tgt, c4, 0.06)
    assert mask.sum() == 40 and not mask[:10].any()
    # an interchangeable twin's pose counts too
    twin = make_transform(translation=[1.0, 0.0, 0.0]) @ G
    tgt_twin = apply_transform(twin, src)
    assert dg.true_matches(src, tgt_twin, dg.ground_truth_hypotheses([G, twin], 0, centre),
                           0.06).sum() == 50
    # the oracle pose from the true matches alone is the twin's
    T = dg.oracle_pose(src, tgt_twin, np.ones(50, bool))
    np.testing.assert_allclose(T, twin, atol=1e-9)
    assert dg.oracle_pose(src, tgt, np.arange(50) < 2) is None
    assert dg.true_matches(src[:0], tgt[:0], c4, 0.06).shape == (0,)


def test_cinf_matches_any_turn():
    rng = np.random.default_rng(1)
    src = rng.uniform(-0.2, 0.2, (30, 3)) + [1.0, 1.0, 0.3]
    centre = src.mean(0)
    G = np.eye(4)
    tgt = apply_transform(dg.turn_about(centre, np.radians(37.5)), src)  # between two turns
    H = dg.ground_truth_hypotheses([G], 3, centre)
    assert dg.true_matches(src, tgt, H, 0.06).sum() == 30


@pytest.mark.parametrize(("args", "cause"), [
    ((True, 0.05, 0, False, False), "correct"),
    ((False, 0.1, 50, True, True), "not_visible"),
    ((False, 0.9, 2, True, True), "no_true_matches"),
    ((False, 0.9, 30, True, True), "refinement"),
    ((False, 0.9, 30, False, True), "wrong_hypothesis"),
    ((False, 0.9, 30, False, False), "other"),
    ((False, 0.9, 30, None, None), "other"),
    ((False, None, None, None, None), "other"),
])
def test_classify_precedence(args, cause):
    assert dg.classify(*args) == cause


def test_cause_counts_lists_every_cause():
    c = dg.cause_counts(["correct", "other", "correct"])
    assert list(c) == list(dg.CAUSES) and c["correct"] == 2 and c["other"] == 1
    assert sum(c.values()) == 3


def test_truth_scored_higher_only_for_the_lost():
    assert dg.truth_scored_higher(False, 0.4, 0.9) is True
    assert dg.truth_scored_higher(False, 0.9, 0.4) is False
    assert dg.truth_scored_higher(False, 0.5, 0.5) is False  # a tie favours no one
    assert dg.truth_scored_higher(True, 0.4, 0.9) is None  # found: nothing to tell
    assert dg.truth_scored_higher(False, None, 0.9) is None
    assert dg.truth_scored_higher(False, 0.4, None) is None
    recs = [{"truth_scored_higher": True}, {"truth_scored_higher": False},
            {"truth_scored_higher": None}, {}, {"truth_scored_higher": True}]
    assert dg.truth_higher_count(recs) == 2
    counts = dg.loss_counts([{"cause": "other", "correct_20": False,
                              "truth_scored_higher": True}])
    assert counts[dg.TRUTH_HIGHER] == 1 and counts[dg.SCORED_RIGHT] == 0
    table = causes_table({"m": counts})
    assert "| lost, the verifier's score higher for the truth than for the chosen pose | 1 |" \
        in table


def test_scored_right_counts_only_the_lost():
    recs = [{"correct_20": True, "scored_right_20": True},
            {"correct_20": False, "scored_right_20": True},
            {"correct_20": False, "scored_right_20": False},
            {"correct_20": False, "scored_right_20": None}, {"correct_20": False}]
    assert dg.scored_right_count(recs) == 1


# --- the records, on the hand-made toy scene (every answer known) --------------------------


def _toy_result(toy, instance):
    ds = Dataset(toy.root)
    wrong = make_transform(translation=[3.0, 0.0, 0.0]) @ toy.T[instance]
    ev = evaluate(ds, [Prediction(toy.ref, toy.rescan, instance, wrong)])
    return next(r for r in ev.results if r.instance == instance), wrong


def _diag(**kw):
    d = {"instance": 1, "keypoints": 40, "matches": 120, "inliers": 9, "visible_share": 0.9,
         "true_matches": 30, "coarse_transform": None, "oracle_transform": None}
    d.update(kw)
    return d


def test_records_of_constructed_cases(toy):
    r, wrong = _toy_result(toy, 1)
    right = matrix_to_json(toy.T[1])
    cases = {
        "not_visible": _diag(visible_share=0.1, coarse_transform=right, oracle_transform=right),
        "no_true_matches": _diag(true_matches=2, coarse_transform=right),
        "refinement": _diag(coarse_transform=right, oracle_transform=right),
        "wrong_hypothesis": _diag(coarse_transform=matrix_to_json(wrong),
                                  oracle_transform=right),
        "other": _diag(coarse_transform=matrix_to_json(wrong),
                       oracle_transform=matrix_to_json(wrong)),
    }
    for cause, d in cases.items():
        rec = _instance_record(r, d)
        assert rec["cause"] == cause, cause
        assert rec["correct_10"] is False and rec["correct_20"] is False
        assert rec["translation_error_m"] == pytest.approx(3.0)
        assert rec["label"] == "chair" and rec["symmetry"] == "none"
        assert (rec["keypoints"], rec["matches"], rec["inliers"]) == (40, 120, 9)


def test_record_of_a_correct_pose_and_of_a_missing_one(toy):
    ds = Dataset(toy.root)
    # the C4 table turned by a further quarter turn is still correct
    quarter = dg.turn_about(toy.centres[5], np.pi / 2)
    ev = evaluate(ds, [Prediction(toy.ref, toy.rescan, 5, toy.T[5] @ quarter)])
    by = {r.instance: r for r in ev.results}
    rec = _instance_record(by[5], _diag(instance=5, visible_share=0.0))
    assert rec["cause"] == "correct" and rec["correct_10"] and rec["symmetry"] == "C4"
    # no prediction at all: errors are null, and without diagnostics the cause is "other"
    rec = _instance_record(by[1], None)
    assert rec["rotation_error_deg"] is None and rec["translation_error_m"] is None
    assert rec["cause"] == "other" and rec["keypoints"] is None


# --- the benchmark writes them --------------------------------------------------------------

KEYS = {"reference", "rescan", "instance", "label", "rio7", "symmetry", "correct_10",
        "correct_20", "rotation_error_deg", "translation_error_m", "visible_share",
        "keypoints", "matches", "inliers", "true_matches", "cause"}


def test_benchmark_writes_instances_json(tiny_dataset, tmp_path):
    cfg = BenchmarkConfig(root=tiny_dataset, out=tmp_path / "b", methods=("fpfh",))
    summaries = run_benchmark(cfg, progress=False)
    recs = json.loads((tmp_path / "b" / "fpfh" / "instances.json").read_text())
    assert len(recs) == summaries["fpfh"]["instances"] > 0
    for r in recs:
        assert set(r) >= KEYS
        assert r["cause"] in dg.CAUSES
        assert (r["cause"] == "correct") == r["correct_20"]
        assert 0.0 <= r["visible_share"] <= 1.0
        assert 0 <= r["true_matches"] <= r["matches"]
        assert 0 <= r["inliers"] <= r["matches"]
        # the chosen pose is one the verifier scored: a correct one was there to be chosen
        assert not r["correct_20"] or r["scored_right_20"] is True
        # the verifier's scores of the chosen pose and the truth, and which it prefers
        assert -1.0 <= r["chosen_score"] <= 1.0 and -1.0 <= r["truth_score"] <= 1.0
        assert r["truth_scored_higher"] == (None if r["correct_20"] else
                                            r["truth_score"] > r["chosen_score"])
    recall = 100.0 * sum(r["correct_20"] for r in recs) / len(recs)
    assert recall == pytest.approx(summaries["fpfh"]["at_20cm_20deg"]["recall"])
    tables = (tmp_path / "b" / "tables.md").read_text()
    assert "Why instances were lost" in tables and "| no_true_matches |" in tables
    lost_right = sum(1 for r in recs if not r["correct_20"] and r["scored_right_20"])
    assert f"| lost, a right pose among those the verifier scored | {lost_right} |" in tables
    higher = sum(1 for r in recs if r["truth_scored_higher"])
    assert ("| lost, the verifier's score higher for the truth than for the chosen pose | "
            f"{higher} |") in tables
    # a correct instance has true matches; an object found must have been seen
    assert all(r["true_matches"] >= dg.MIN_TRUE_MATCHES for r in recs if r["correct_20"])


def test_pair_files_of_an_older_format_are_recomputed(tiny_dataset, tmp_path):
    cfg = BenchmarkConfig(root=tiny_dataset, out=tmp_path / "b", methods=("fpfh",), limit=1)
    run_benchmark(cfg, progress=False)
    (path,) = _pair_file(cfg.out, "fpfh", "x").parent.glob("*.json")
    rec = json.loads(path.read_text())
    assert rec["format"] == PAIR_FORMAT
    old = {k: v for k, v in rec.items() if k not in ("format", "instances")}
    path.write_text(json.dumps(old))
    run_benchmark(cfg, progress=False)
    new = json.loads(path.read_text())
    assert new["format"] == PAIR_FORMAT
    assert new["instances"] == rec["instances"] and new["predictions"] == rec["predictions"]


def test_changed_settings_or_inputs_are_never_reused(tiny_dataset, tmp_path):
    """The same command again reuses every pair file; other settings, or a scan file that
    changed, recompute them (the stale-resume case: --refine none --seed 7)."""
    import os

    from rio3d.pose.relocalize import RelocalizerConfig

    out = tmp_path / "b"
    cfg = BenchmarkConfig(root=tiny_dataset, out=out, methods=("fpfh",), limit=1)
    run_benchmark(cfg, progress=False)
    (path,) = (out / "fpfh" / "pairs").glob("*.json")
    first = json.loads(path.read_text())
    run_benchmark(cfg, progress=False)
    assert json.loads(path.read_text()) == first  # reused as it was
    other = RelocalizerConfig(refine="none")
    other.ransac.seed = 7
    run_benchmark(BenchmarkConfig(root=tiny_dataset, out=out, methods=("fpfh",), limit=1,
                                  reloc=other), progress=False)
    second = json.loads(path.read_text())
    assert second["stamp"] != first["stamp"]
    assert second["predictions"] != first["predictions"]
    preds = json.loads((out / "fpfh" / "predictions.json").read_text())["predictions"]
    assert preds == second["predictions"]
    # a scan file that changed (its modification time) is a new input
    mesh = tiny_dataset / first["rescan"] / "mesh.refined.v2.obj"
    st = mesh.stat()
    try:
        os.utime(mesh, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        run_benchmark(BenchmarkConfig(root=tiny_dataset, out=out, methods=("fpfh",), limit=1,
                                      reloc=other), progress=False)
        assert json.loads(path.read_text())["stamp"] != second["stamp"]
    finally:
        os.utime(mesh, ns=(st.st_atime_ns, st.st_mtime_ns))
