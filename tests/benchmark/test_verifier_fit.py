"""Fitting the verifier's ranker on benchmark runs: a run with ``--verify-record`` keeps each
refined pose's inputs and verdict, the fit reads them back, counts its choices, and a run
with the fitted ranker returns exactly the poses it chose."""

import json

import numpy as np
import pytest

from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
from rio3d.benchmark.verifier_fit import (
    TrainVerifierConfig,
    counts_table,
    recorded_choices,
    train_verifier,
)
from rio3d.errors import DatasetError, UsageError
from rio3d.pose.ranker import FEATURES
from rio3d.pose.relocalize import RelocalizerConfig


def _run(root, out, **verify) -> list[dict]:
    reloc = RelocalizerConfig()
    for k, v in verify.items():
        setattr(reloc.verify, k, v)
    run_benchmark(BenchmarkConfig(root=root, out=out, methods=("fpfh",), reloc=reloc),
                  progress=False)
    return json.loads((out / "fpfh" / "instances.json").read_text())


def test_a_recorded_run_fits_a_ranker_whose_run_returns_its_choices(tiny_dataset, tmp_path):
    plain = _run(tiny_dataset, tmp_path / "plain", ranker="off")
    kept = _run(tiny_dataset, tmp_path / "rec", record=True, ranker="off")
    # recording changes nothing that is scored
    assert [(r["instance"], r["rotation_error_deg"]) for r in plain] == \
        [(r["instance"], r["rotation_error_deg"]) for r in kept]
    assert "scored_features" not in plain[0]
    with_poses = [r for r in kept if r.get("scored_features") is not None]
    assert with_poses
    for r in with_poses:
        assert np.shape(r["scored_features"]) == (len(r["scored_correct_20"]), len(FEATURES))
        assert r["scored_correct_20"][r["scored_chosen"]] == r["correct_20"]
    ranker, report = train_verifier(TrainVerifierConfig(
        runs=[tmp_path / "rec"], methods=["fpfh"], out=tmp_path / "r.json", l2=1.0,
        validate=[tmp_path / "rec"]))
    counts = report["validation"][str(tmp_path / "rec")]["fpfh"]
    assert counts["objects"] == len(with_poses)
    assert counts["run"] == sum(r["correct_20"] for r in with_poses)
    assert counts["run"] <= counts["oracle"] and counts["ranker"] <= counts["oracle"]
    assert "| fitted on | all |" in counts_table(report)
    # a run with the fitted ranker returns the poses it chose among the recorded ones
    ranked = _run(tiny_dataset, tmp_path / "ranked", ranker=str(tmp_path / "r.json"))
    right = {(r["rescan"], r["instance"]): r["correct_20"] for r in ranked}
    for r in with_poses:
        choice = ranker.choose(np.asarray(r["scored_features"]))
        assert right[r["rescan"], r["instance"]] == r["scored_correct_20"][choice]
    assert sum(r["correct_20"] for r in ranked) == \
        counts["ranker"] + sum(r["correct_20"] for r in kept if r not in with_poses)


def test_a_run_without_records_is_named(tiny_dataset, tmp_path):
    _run(tiny_dataset, tmp_path / "plain")  # the shipped ranker, which records nothing
    with pytest.raises(DatasetError, match=r"instances\.json: no recorded poses"):
        recorded_choices(tmp_path / "plain", "fpfh")
    with pytest.raises(DatasetError, match=r"shot/instances\.json: missing"):
        recorded_choices(tmp_path / "plain", "shot")
    with pytest.raises(UsageError, match="at least one run"):
        TrainVerifierConfig(runs=[], methods=["fpfh"], out=tmp_path / "r.json")
