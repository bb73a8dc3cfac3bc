"""benchmarks/truth_fit.py on a tiny generated dataset: every object's ground truth and its
half turn refined and measured against the rescan."""

import json
import runpy
import sys
from pathlib import Path

import pytest

from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "truth_fit.py"


def test_the_truth_fits_its_rescan_and_each_lost_object_gets_a_row(tiny_dataset, tmp_path,
                                                                    capsys, monkeypatch):
    out = tmp_path / "bench"
    run_benchmark(BenchmarkConfig(root=tiny_dataset, out=out, methods=("fpfh",)),
                  progress=False)
    path = out / "fpfh" / "instances.json"
    records = json.loads(path.read_text())
    for r in records:  # every object counted as lost, so that each gets a row
        r["correct_20"] = False
    path.write_text(json.dumps(records))
    monkeypatch.setattr(sys, "argv", ["truth_fit.py", str(out), "--root", str(tiny_dataset),
                                      "--method", "fpfh", "--all"])
    runpy.run_path(str(SCRIPT), run_name="__main__")
    text = capsys.readouterr().out
    assert f"{len(records)} lost objects of fpfh" in text
    rows = [line.split("|") for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| rescan")]
    assert len(rows) == len(records)
    truth_after = [float(row[4].split(",")[1]) for row in rows]
    moved = [float(row[4].split(",")[2]) for row in rows]
    half_moved = [float(row[5].split(",")[2]) for row in rows]
    # the generated ground truth sits on its rescan: ICP from it barely moves it, and from
    # its half turn it moves further
    assert max(moved) < 0.05
    assert sum(half_moved) > 2 * sum(moved)
    assert sum(t >= 0.5 for t in truth_after) >= len(rows) / 2
    assert "median share" in text


def test_a_missing_run_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["truth_fit.py", str(tmp_path / "none"), "--root",
                                      str(tmp_path)])
    with pytest.raises(SystemExit, match=r"instances\.json: missing"):
        runpy.run_path(str(SCRIPT), run_name="__main__")
