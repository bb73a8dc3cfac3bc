"""Table 2: keypoint matching metrics and ``rio3d match-eval`` end to end."""

import json

import numpy as np
import pytest

from rio3d.benchmark.match_eval import TOPK, matching_metrics, precision_recall
from rio3d.cli.main import main

KEYS = {"f1", "accuracy", "precision", "fpr", "er", *(f"top{k}" for k in TOPK)}


def test_perfectly_separated_distances():
    n = 20
    m = matching_metrics(np.full(n, 0.1), np.full(n, 1.0), np.full((n, 50), 1.0))
    assert set(m) == KEYS
    assert m["f1"] == m["accuracy"] == m["precision"] == m["top1"] == 100
    assert m["fpr"] == m["er"] == 0


def test_metrics_by_hand():
    # 20 positives at 0..19 (95% recall keeps 19 of them: threshold 18.05), negatives: 10 of
    # 20 below the threshold
    pos = np.arange(20.0)
    neg = np.concatenate([np.full(10, 5.0), np.full(10, 50.0)])
    pool = np.full((20, 50), 100.0)
    pool[:, :3] = 9.5  # three pool negatives at 9.5: positives above it rank 4th
    m = matching_metrics(pos, neg, pool)
    tp, fp = 19, 10
    assert m["precision"] == pytest.approx(100 * tp / (tp + fp))
    assert m["fpr"] == pytest.approx(50.0)
    assert m["er"] == pytest.approx(50.0 + 5.0)
    assert m["accuracy"] == pytest.approx(100 * (tp + 10) / 40)
    assert m["top1"] == pytest.approx(50.0) and m["top3"] == pytest.approx(50.0)
    assert m["top5"] == m["top10"] == 100
    p, r = precision_recall(pos, neg)
    assert r[-1] == 1 and np.all(np.diff(r) >= 0) and np.all((p >= 0) & (p <= 1))


def test_match_eval_cli(tiny_dataset, tmp_path):
    out = tmp_path / "m"
    assert main(["match-eval", str(tiny_dataset), "--split", "test", "--methods", "fpfh,shot",
                 "--out", str(out), "--quiet", "--max-pairs", "60"]) == 0
    res = json.loads((out / "match_metrics.json").read_text())
    assert res["_pairs"]["pairs"] > 0
    for m in ("fpfh", "shot"):
        assert set(res[m]) == KEYS
        assert all(0 <= v <= 100 for v in res[m].values())
        assert res[m]["top10"] >= res[m]["top1"]
    assert (out / "precision_recall.png").stat().st_size > 1000
    # the same seed gives the same figures
    again = tmp_path / "m2"
    main(["match-eval", str(tiny_dataset), "--split", "test", "--methods", "fpfh",
          "--out", str(again), "--quiet", "--max-pairs", "60"])
    assert json.loads((again / "match_metrics.json").read_text())["fpfh"] == res["fpfh"]


def test_match_eval_without_moved_objects(tiny_dataset, tmp_path, capsys):
    assert main(["match-eval", str(tiny_dataset), "--split", "train", "--out",
                 str(tmp_path / "x"), "--quiet"]) != 0
    assert "no moved objects" in capsys.readouterr().err


def test_near_negatives_lie_near_the_partner(tiny_dataset):
    from rio3d.benchmark.match_eval import NEAR, dynamic_keypoint_pairs
    from rio3d.dataset.root import Dataset
    from rio3d.errors import UsageError

    ds = Dataset(tiny_dataset)
    for negatives in ("far", "near"):
        n = 0
        for b, _, _ in dynamic_keypoint_pairs(ds, "test", 0, max_pairs=60, negatives=negatives):
            d = np.linalg.norm(b.negatives - b.positives, axis=1)
            dp = np.linalg.norm(b.pool - b.positives[:, None], axis=2)
            if negatives == "far":
                assert d.min() > 0.5 and dp.min() > 0.5
            else:  # near wherever the rescan has points that near (always, in a room)
                assert d.min() >= NEAR[0] and d.max() <= NEAR[1]
                assert dp.min() >= NEAR[0] and dp.max() <= NEAR[1]
            n += len(d)
        assert n > 0
    with pytest.raises(UsageError, match="unknown negatives"):
        next(dynamic_keypoint_pairs(ds, "test", negatives="close"))


def test_match_eval_learned_evaluation_is_recorded(tiny_dataset, tmp_path):
    """``--learned-evaluation dense`` describes the keypoints as re-localization's dense
    evaluation does, and the run records how it described them."""
    for how in ("patch", "dense"):
        out = tmp_path / how
        assert main(["match-eval", str(tiny_dataset), "--split", "test", "--methods", "rio",
                     "--out", str(out), "--quiet", "--max-pairs", "20",
                     "--learned-evaluation", how]) == 0
        res = json.loads((out / "match_metrics.json").read_text())
        assert res["_pairs"]["learned_evaluation"] == how
        assert set(res["rio"]) == KEYS and all(0 <= v <= 100 for v in res["rio"].values())
