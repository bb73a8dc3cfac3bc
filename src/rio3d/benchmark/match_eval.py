"""Keypoint matching of dynamic patches (paper, Table 2): ``rio3d match-eval``.

The pairs are keypoints on the moved objects of a split's reference scans, carried into the
rescans by the ground truth and refined there (as the dynamic training pairs are made), each
balanced by one negative: a rescan point at least 0.5 m from the true partner. At the
descriptor distance that keeps 95% of the positives (95% recall) we report F1, accuracy,
precision, the false-positive rate and the error rate (FPR + FNR); top-k is how often the
positive ranks among the k nearest against 50 random negatives. All in percent.

``negatives="near"`` is a harder protocol beside the paper's: every negative (the balancing
one and the 50 ranked against) lies 0.1 to 0.5 m from the true partner, in the same rescan,
where re-localization has to tell a place from its neighbours.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rio3d.dataset.ply import LabelledMesh
from rio3d.dataset.root import Dataset
from rio3d.models.mining import NEAR_NEGATIVES, moved_object_pairs
from rio3d.utils.io import write_json_atomic
from rio3d.volumes.keypoints import (
    HarrisConfig,
    harris_response,
    uniform_keypoints,
)
from rio3d.volumes.scene import GeometryConfig, SceneGeometry

TOPK = (1, 3, 5, 10)
REFINE_RADIUS = 0.05
"""Table 2's refinement radius (metres): one voxel of the keypoint grid, tighter than the
training pairs' 6 cm."""
N_NEGATIVES = 50
NEGATIVES = ("far", "near")
"""far: the paper's protocol (negatives at least 0.5 m from the partner); near: 0.1 to 0.5 m."""
NEAR = NEAR_NEGATIVES
"""Distances of the near negatives from the true partner (metres): the training's."""


@dataclass
class PairBatch:
    """Keypoint pairs between one reference scan and one rescan."""

    reference: str
    rescan: str
    anchors: np.ndarray  # (N, 3) in the reference
    positives: np.ndarray  # (N, 3) in the rescan
    negatives: np.ndarray  # (N, 3) one per anchor, in the rescan
    pool: np.ndarray  # (N, 50, 3) ranking negatives, in the rescan


def dynamic_keypoint_pairs(ds: Dataset, split: str = "test", seed: int = 0,
                           per_object: int = 30, max_pairs: int = 3000,
                           negatives: str = "far"
                           ) -> Iterator[tuple[PairBatch, SceneGeometry, SceneGeometry]]:
    """Balanced positive and negative keypoint pairs on the moved objects of a split, one
    (reference, rescan) pair at a time, with the geometry of both scans.

    Only the current reference's geometry is kept between pairs (a split's worth of volumes
    does not fit in memory); describe each batch before asking for the next one.
    ``negatives`` is ``far`` (the paper's) or ``near`` (:data:`NEAR`; a partner with no rescan
    point that near falls back to far ones).

    Raises:
        UsageError: an unknown ``negatives``.
    """
    if negatives not in NEGATIVES:
        from rio3d.errors import UsageError

        raise UsageError(f"unknown negatives {negatives!r} (expected one of "
                         f"{', '.join(NEGATIVES)})")
    rng = np.random.default_rng(seed)
    hcfg = HarrisConfig(nms_radius=0.05, max_object=per_object, min_object=10)
    gcfg = GeometryConfig()
    reference: tuple[str, SceneGeometry, np.ndarray, LabelledMesh] | None = None
    total = 0
    for scene, rescan in ds.pairs(split):
        if total >= max_pairs:
            break
        if not any(e.transform is not None for e in rescan.rigid):
            continue
        if reference is None or reference[0] != scene.reference:
            reference = None  # free the previous reference first
            G0 = SceneGeometry.from_scan(ds.scan(scene.reference), gcfg)
            reference = (scene.reference, G0, harris_response(G0.keypoint_volume(), hcfg),
                         ds.scan(scene.reference).labels)
        _, G0, r0, labels = reference
        G1 = SceneGeometry.from_scan(ds.scan(rescan.scan_id), gcfg)
        v0, v1 = G0.keypoint_volume(), G1.keypoint_volume()
        r1 = harris_response(v1, hcfg)
        A, P, _ = moved_object_pairs(v0, r0, v1, r1, labels, rescan, hcfg, per_object,
                                     REFINE_RADIUS)
        if len(A) == 0:
            continue
        cand = uniform_keypoints(G1.vertices, 0.05)
        dist = [np.linalg.norm(cand - p, axis=1) for p in P]
        far = [cand[d > 0.5] for d in dist]
        if negatives == "near":
            near = [cand[(d >= NEAR[0]) & (d <= NEAR[1])] for d in dist]
            far = [n if len(n) else f for n, f in zip(near, far, strict=True)]
        neg = np.stack([f[rng.integers(len(f))] for f in far])
        pool = np.stack([f[rng.integers(len(f), size=N_NEGATIVES)] for f in far])
        total += len(A)
        yield PairBatch(scene.reference, rescan.scan_id, A, P, neg, pool), G0, G1


def describe_batch(b: PairBatch, descriptor, G0: SceneGeometry, G1: SceneGeometry
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Descriptor distances of one batch: positives ``(N,)``, negatives ``(N,)`` and the
    ranking pool ``(N, 50)``."""
    fa = descriptor.compute(G0, b.anchors)
    pts = np.concatenate([b.positives, b.negatives, b.pool.reshape(-1, 3)])
    f = descriptor.compute(G1, pts)
    n = len(b.anchors)
    fp, fn, fpool = f[:n], f[n:2 * n], f[2 * n:].reshape(n, N_NEGATIVES, -1)
    return (np.linalg.norm(fa - fp, axis=1), np.linalg.norm(fa - fn, axis=1),
            np.linalg.norm(fa[:, None] - fpool, axis=2))


def matching_metrics(d_pos: np.ndarray, d_neg: np.ndarray, d_pool: np.ndarray,
                     recall: float = 0.95) -> dict[str, float]:
    """The Table 2 metrics (percent) at the threshold giving ``recall`` on the positives."""
    thr = float(np.quantile(d_pos, recall))
    n = len(d_pos)
    tp = int((d_pos <= thr).sum())
    fp = int((d_neg <= thr).sum())
    fn, tn = n - tp, n - fp
    precision = tp / max(tp + fp, 1)
    rec = tp / n
    rank = (d_pool < d_pos[:, None]).sum(axis=1)
    out = {
        "f1": 100 * 2 * precision * rec / max(precision + rec, 1e-12),
        "accuracy": 100 * (tp + tn) / (2 * n),
        "precision": 100 * precision,
        "fpr": 100 * fp / n,
        "er": 100 * (fp / n + fn / n),
    }
    for k in TOPK:
        out[f"top{k}"] = 100 * float(np.mean(rank < k))
    return out


def precision_recall(d_pos: np.ndarray, d_neg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Precision and recall as the distance threshold sweeps."""
    thr = np.unique(np.concatenate([d_pos, d_neg]))
    tp = np.searchsorted(np.sort(d_pos), thr, side="right")
    fp = np.searchsorted(np.sort(d_neg), thr, side="right")
    return tp / np.maximum(tp + fp, 1), tp / len(d_pos)


def run_match_eval(root: Path, methods: tuple[str, ...], out: Path, split: str = "test",
                   seed: int = 0, max_pairs: int = 3000, progress: bool = True,
                   weights: Mapping[str, str | Path] | None = None,
                   negatives: str = "far", device: str = "cpu",
                   learned_evaluation: str = "patch") -> dict[str, dict]:
    """Evaluate each method on the same pairs; write ``match_metrics.json`` (with the weights
    each learned method loaded) and a precision-recall picture into ``out``. ``weights``
    overrides a learned method's installed or shipped weights; ``negatives`` picks the
    protocol (``far``, the paper's, or ``near``); ``device`` is where the learned networks
    run; ``learned_evaluation`` how they describe (``patch``, the default: each sampled
    keypoint itself; ``dense`` or ``auto`` as re-localization does, each keypoint at its
    nearest lattice point where the evaluation is dense)."""
    from tqdm import tqdm

    from rio3d.descriptors import make_descriptor

    ds = Dataset(root)
    from rio3d.descriptors.weights import weights_record

    # by default Table 2 describes the sampled keypoints themselves: learned methods per
    # patch (dense evaluation moves each point to the nearest lattice point first)
    descriptors = {m: make_descriptor(m, weights, learned_evaluation=learned_evaluation,
                                      device=device)
                   for m in methods}
    dists: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {m: [] for m in methods}
    n_pairs = 0
    with tqdm(total=max_pairs, desc="match-eval", unit="pair", disable=not progress) as bar:
        for b, G0, G1 in dynamic_keypoint_pairs(ds, split, seed, max_pairs=max_pairs,
                                                negatives=negatives):
            for m, d in descriptors.items():
                dists[m].append(describe_batch(b, d, G0, G1))
            n_pairs += len(b.anchors)
            bar.update(min(len(b.anchors), max_pairs - bar.n))
    if not n_pairs:
        from rio3d.errors import RioError

        raise RioError(f"no moved objects with transforms in the {split} split of {root}")
    results, curves = {}, {}
    for m in methods:
        dp, dn, dpool = (np.concatenate(x) for x in zip(*dists[m], strict=True))
        results[m] = matching_metrics(dp, dn, dpool)
        curves[m] = precision_recall(dp, dn)
    used = {m: weights_record(m, weights) for m in methods}
    results_meta = {"pairs": n_pairs, "split": split, "negatives": negatives,
                    "learned_evaluation": learned_evaluation,
                    "weights": {m: r for m, r in used.items() if r is not None}}
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "match_metrics.json", {**results, "_pairs": results_meta})
    _plot(curves, out / "precision_recall.png")
    return results


def _plot(curves: dict, path: Path) -> None:
    from rio3d.render.plots import new_figure, save_figure

    fig, ax = new_figure(5, 4)
    for m, (p, r) in curves.items():
        ax.plot(r, p, label=m)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_title("dynamic keypoint matching")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def table2(results: dict[str, dict]) -> str:
    """Table 2 in Markdown."""
    keys = ("f1", "accuracy", "precision", "fpr", "er", "top1", "top3", "top5", "top10")
    head = "| method | F1 | accuracy | precision | FPR | ER | top-1 | top-3 | top-5 | top-10 |"
    lines = [head, "|---|" + "---|" * len(keys)]
    for m, r in results.items():
        if m.startswith("_"):
            continue
        lines.append(f"| {m} | " + " | ".join(f"{r[k]:.2f}" for k in keys) + " |")
    return "\n".join(lines)
