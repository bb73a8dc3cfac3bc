"""Fitting the verifier's ranker on benchmark runs (``rio3d train-verifier``).

A benchmark run made with ``--verify-record`` keeps, for each scored instance, every refined
pose's ranker inputs (``scored_features``), which of them the ground truth calls right at
20 cm and 20 degrees (``scored_correct_20``) and the one the run chose (``scored_chosen``),
in ``OUT/<method>/instances.json``. This module reads them back, fits a
:class:`~rio3d.pose.ranker.Ranker` on some runs and counts, on others, how many objects the
run's own choice, the ranker's and an oracle get right: the ranker's choice among the
recorded poses is exactly the pose a run with that ranker would return.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rio3d.errors import DatasetError, UsageError
from rio3d.pose.ranker import FEATURES, Ranker, choice_counts, fit_ranker
from rio3d.utils.io import write_json_atomic

Choice = tuple[np.ndarray, np.ndarray, int]
"""One recorded choice: the poses' features ``(K, F)``, whether each is right ``(K,)``,
and the index the run chose."""


@dataclass
class TrainVerifierConfig:
    """What ``rio3d train-verifier`` fits.

    Attributes:
        runs: benchmark output folders made with ``--verify-record``, fitted on.
        methods: the methods of each run whose choices are read.
        out: the ranker file to write.
        l2: the weight of the penalty on the (standardised) weights (0.03: the best of
            0.01, 0.03, 0.1, 0.3 and 1 in leave-one-set-out runs on the development sets,
            docs/benchmarks.md).
        validate: runs that are only counted, never fitted on.
    """

    runs: Sequence[Path]
    methods: Sequence[str]
    out: Path
    l2: float = 0.03
    validate: Sequence[Path] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.runs or not self.methods:
            raise UsageError("train-verifier needs at least one run and one method")
        if self.l2 < 0:
            raise UsageError("--l2 must not be negative")


def recorded_choices(run: Path, method: str) -> list[Choice]:
    """The recorded choices of one method of one benchmark run; a clear
    :class:`~rio3d.errors.DatasetError` naming the file where it lacks them."""
    path = Path(run) / method / "instances.json"
    try:
        records = json.loads(path.read_text())
    except OSError:
        raise DatasetError(path, f"missing (run rio3d benchmark with --methods {method} "
                           "--verify-record first)") from None
    except json.JSONDecodeError as e:
        raise DatasetError(path, f"not JSON ({e.msg}, line {e.lineno})") from None
    if not isinstance(records, list):
        raise DatasetError(path, "not a list of instances")
    out = []
    seen = 0
    for r in records:
        if not isinstance(r, dict) or r.get("scored_features") is None:
            continue
        seen += 1
        X = np.asarray(r["scored_features"], np.float64)
        y = np.asarray(r.get("scored_correct_20") or [], bool)
        if X.ndim != 2 or X.shape[1] != len(FEATURES) or len(y) != len(X):
            raise DatasetError(path, f"instance {r.get('instance')} has {X.shape} features "
                               f"for {len(y)} poses; expected (K, {len(FEATURES)})")
        chosen = r.get("scored_chosen")
        out.append((X, y, int(chosen) if chosen is not None else -1))
    if seen == 0 and records:
        raise DatasetError(path, "no recorded poses (run rio3d benchmark with "
                           "--verify-record)")
    return out


def choices_of(runs: Sequence[Path], methods: Sequence[str]) -> list[Choice]:
    """Every recorded choice of these methods in these runs, in order."""
    return [c for run in runs for m in methods for c in recorded_choices(run, m)]


def train_verifier(cfg: TrainVerifierConfig) -> tuple[Ranker, dict]:
    """Fit the ranker on ``cfg.runs``, write it to ``cfg.out`` and count the choices on the
    fitted and the validation runs: ``(ranker, {"fitted": counts, "validation": {run:
    {method: counts}}})`` (:func:`~rio3d.pose.ranker.choice_counts`)."""
    fitted = choices_of(cfg.runs, cfg.methods)
    about = {"runs": [str(r) for r in cfg.runs], "methods": list(cfg.methods),
             "objects": len(fitted)}
    ranker = fit_ranker([(X, y) for X, y, _ in fitted], cfg.l2, about)
    report = {"fitted": choice_counts(fitted, ranker), "validation": {}}
    for run in cfg.validate:
        report["validation"][str(run)] = {
            m: choice_counts(recorded_choices(run, m), ranker) for m in cfg.methods}
    ranker.about["fitted_counts"] = report["fitted"]
    write_json_atomic(cfg.out, ranker.to_json(), indent=1)
    return ranker, report


def counts_table(report: dict) -> str:
    """The counts of :func:`train_verifier` as a Markdown table."""
    lines = ["| runs | method | objects | run's choice right | ranker's right | a right pose "
             "scored |", "|---|---|---|---|---|---|"]

    def row(name: str, method: str, c: dict) -> None:
        lines.append(f"| {name} | {method} | {c['objects']} | {c['run']} | {c['ranker']} | "
                     f"{c['oracle']} |")

    row("fitted on", "all", report["fitted"])
    for run, per in report["validation"].items():
        for m, c in per.items():
            row(run, m, c)
    return "\n".join(lines)
