"""The benchmark runner (``rio3d benchmark``): every rescan of a split, every method.

Output, per method, in ``OUT/<method>/``: ``predictions.json`` (the evaluator's format),
``metrics.json`` (the evaluator's ``--json`` summary), ``timing.json``, ``instances.json``
(one entry per scored instance with its errors, what the pipeline saw and why it was lost;
see :mod:`rio3d.benchmark.diagnostics`), and ``pairs/`` with one file per finished pair,
which is what makes an interrupted run resume where it stopped: each pair file carries a
stamp of what it depends on (:func:`pair_stamp`), and one whose stamp differs from the
current run's is computed again, so a resumed run never mixes in stale results.
``OUT/tables.md`` holds Tables 3 and 4 of the paper and the failure causes for the methods
run. Every file is written atomically.
"""

from __future__ import annotations

import hashlib
import json
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from rio3d.benchmark import diagnostics as dg
from rio3d.benchmark.evaluate import InstanceResult, evaluate, instance_centre
from rio3d.benchmark.metrics import THRESHOLDS
from rio3d.benchmark.tables import causes_table, paper_tables, table3, table4
from rio3d.dataset.conventions import matrix_from_json, matrix_to_json, valid_ground_truth_poses
from rio3d.dataset.predictions import Prediction, parse_predictions, write_predictions
from rio3d.dataset.root import SPLIT_NAMES, Dataset
from rio3d.descriptors.store import FeatureStore
from rio3d.errors import DatasetError, UsageError
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.symmetry import Symmetry
from rio3d.pose.ranker import ranker_digest
from rio3d.pose.relocalize import RelocalizerConfig
from rio3d.pose.scoring import pose_scorer
from rio3d.utils.config import check_choice, config_to_dict
from rio3d.utils.io import (
    file_signature,
    read_json_or_none,
    write_json_atomic,
    write_text_atomic,
)
from rio3d.utils.parallel import parallel_map
from rio3d.utils.threads import one_blas_thread
from rio3d.utils.timing import Timer

STAGES = ("geometry", "keypoints", "descriptors", "feature_cache", "changes", "matching",
          "ransac", "search", "refine")
RUN_FILE = "run.json"
"""A finished run's settings (``rio3d report`` shows them)."""
PAIR_FORMAT = 3
"""Version of the pair files; a pair file of another version is computed again (3: the
instances hold the verifier's scores of the chosen pose and of the truth)."""


@dataclass
class BenchmarkConfig:
    """What ``rio3d benchmark`` runs.

    Attributes:
        root: dataset root.
        out: output folder.
        split: ``train``, ``validation``, ``test`` or ``all``.
        methods: descriptor names.
        workers: scenes processed in parallel.
        reloc: the re-localization settings shared by all methods.
        translation_error: the evaluator's translation error (``centre`` or ``literal``).
        limit: process at most this many pairs (None for all).
        weights: learned method -> weights file, over the installed and shipped ones
            (``--weights METHOD=PATH``).
        feature_cache: a folder where features are kept between runs and read back
            (:mod:`rio3d.descriptors.store`; ``--feature-cache DIR``); None computes them.
            The predictions are the same either way, so it is not part of a pair's stamp;
            what was read is timed as ``feature_cache``, not as ``descriptors``.
    """

    root: Path
    out: Path
    split: str = "test"
    methods: tuple[str, ...] = ("fpfh", "shot")
    workers: int = 1
    reloc: RelocalizerConfig = field(default_factory=RelocalizerConfig)
    translation_error: Literal["centre", "literal"] = "centre"
    limit: int | None = None
    weights: dict[str, Path] = field(default_factory=dict)
    feature_cache: Path | None = None

    def __post_init__(self) -> None:
        check_choice("BenchmarkConfig", "split", self.split, SPLIT_NAMES)
        check_choice("BenchmarkConfig", "translation_error", self.translation_error,
                     ("centre", "literal"))
        if self.workers < 1 or (self.limit is not None and self.limit < 1) or not self.methods:
            raise UsageError("BenchmarkConfig: workers and limit must be at least 1, and "
                             "methods must not be empty")


def _pair_file(out: Path, method: str, rescan: str) -> Path:
    return out / method / "pairs" / f"{rescan}.json"


def weights_digest(method: str, overrides: Mapping[str, str | Path] | None = None
                   ) -> str | None:
    """The SHA-256 of the weights a learned method loads (None for hand-crafted ones); of a
    combination, the digests of its parts joined by ``+``. ``overrides`` are the
    ``--weights`` files (see :func:`rio3d.descriptors.weights.resolve_weights`)."""
    from rio3d.descriptors import method_parts
    from rio3d.descriptors.weights import weights_record

    parts = method_parts(method)
    if len(parts) > 1:
        digests = [weights_digest(p, overrides) for p in parts]
        return None if all(d is None for d in digests) else "+".join(str(d) for d in digests)
    rec = weights_record(method, overrides)
    return None if rec is None else rec["sha256"]


def weights_used(method: str, overrides: Mapping[str, str | Path] | None = None,
                 evaluation: str | None = None) -> dict[str, dict]:
    """Each learned descriptor of a method with the weights it loads (source, path,
    SHA-256) and, given the run's ``evaluation`` setting, the evaluation it resolves to
    (``patch`` or ``dense``): what ``OUT/<method>/weights.json`` records."""
    from rio3d.descriptors import method_parts
    from rio3d.descriptors.weights import weights_record

    out = {}
    for p in method_parts(method):
        rec = weights_record(p, overrides)
        if rec is None:
            continue
        if evaluation is not None and rec["sha256"] is not None:
            from rio3d.descriptors.learned import LearnedDescriptor

            d = LearnedDescriptor.load(p, rec["path"], evaluation=evaluation)
            rec["evaluation"] = "dense" if d.dense else "patch"
        out[p] = rec
    return out


def pair_stamp(cfg: BenchmarkConfig, method: str, reference: str, rescan: str) -> str:
    """What a pair file's content depends on, hashed: the pipeline settings, the method and
    its weights' content, the size and modification time of the dataset's metadata and of
    both scans' files, the pair file format, the package version and the FPFH
    implementation (every method's change masks align the scans by FPFH). A pair file whose
    stamp differs is computed again."""
    from rio3d import __version__
    from rio3d.dataset.scan import LABELS_FILE, MESH_FILE, SEMSEG_FILE
    from rio3d.descriptors.fpfh import FPFH_IMPLEMENTATION

    root = Path(cfg.root)
    files = [file_signature(root / "3RScan.json")]
    for sid in (reference, rescan):
        files += [file_signature(root / sid / f) for f in (MESH_FILE, LABELS_FILE, SEMSEG_FILE)]
    key = [PAIR_FORMAT, __version__, method, weights_digest(method, cfg.weights),
           config_to_dict(cfg.reloc), files, FPFH_IMPLEMENTATION,
           ranker_digest(cfg.reloc.verify.ranker)]
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]


def _pair_done(out: Path, method: str, rescan: str, stamp: str) -> bool:
    """A finished pair file made with exactly these settings, weights and inputs."""
    rec = read_json_or_none(_pair_file(out, method, rescan))
    return isinstance(rec, dict) and rec.get("format") == PAIR_FORMAT \
        and rec.get("stamp") == stamp


class _TruthOfPair:
    """What the diagnostics need of the ground truth of one pair, built once per rescan and
    shared by the methods: the rescan's vertex tree, each instance's valid poses and
    symmetry hypotheses, and its visible share."""

    def __init__(self, ds: Dataset, reference: str, rescan: str, rescan_vertices: np.ndarray
                 ) -> None:
        scene, record = ds.scene_of(rescan), ds.rescan(rescan)
        ref = ds.scan(reference)
        tree = NearestTree(rescan_vertices)
        self.hypotheses: dict[int, np.ndarray] = {}
        self.poses: dict[int, np.ndarray] = {}
        self.visible: dict[int, float | None] = {}
        for e in record.rigid:
            inst = e.instance_reference
            gts = valid_ground_truth_poses(scene, record, inst)
            pts = ref.instance_points(inst)
            if e.transform is None or not gts or len(pts) == 0:
                self.visible[inst] = None
                continue
            centre = instance_centre(ref, inst, e.symmetry)
            self.hypotheses[inst] = dg.ground_truth_hypotheses(
                [g.transform for g in gts], e.symmetry, centre)
            self.visible[inst] = dg.visible_share(pts, gts[0].transform, tree)
            self.poses[inst] = np.stack([g.transform for g in gts])

    def scores(self, pose, score: Callable[[np.ndarray, bool], np.ndarray]
               ) -> dict[str, float | None]:
        """The verifier's geometric score (``score(transforms, refine)``, the pose stage's
        :func:`~rio3d.pose.scoring.pose_scorer` for this object) of the chosen pose
        and of the best valid ground-truth pose, as annotated or refined by the pose
        stage's ICP, whichever scores higher (``chosen_score``, ``truth_score``)."""
        gts = self.poses.get(pose.instance)
        chosen = float(score(pose.transform[None], False)[0])
        truth = None if gts is None else float(max(score(gts, False).max(),
                                                   score(gts, True).max()))
        return {"chosen_score": round(chosen, 6),
                "truth_score": None if truth is None else round(truth, 6)}

    def diagnose(self, pose, threshold: float, record: bool = False,
                 score: Callable[[np.ndarray, bool], np.ndarray] | None = None) -> dict:
        """The record of one estimated pose (see :func:`_instance_record`); with ``record``
        (``--verify-record``), also its refined poses' ranker inputs and the index chosen;
        with ``score``, the verifier's scores of the chosen pose and the truth
        (:meth:`scores`)."""
        inst = pose.instance
        rec = {"instance": int(inst), "keypoints": int(pose.keypoints),
               "matches": int(pose.matches), "inliers": int(pose.inliers),
               "coarse_transform": None if pose.coarse_transform is None
               else matrix_to_json(pose.coarse_transform),
               "visible_share": self.visible.get(inst), "true_matches": None,
               "oracle_transform": None,
               "scored_transforms": None if pose.scored is None
               else [matrix_to_json(T) for T in pose.scored]}
        if score is not None:
            rec.update(self.scores(pose, score))
        if record and pose.scored_features is not None:  # VerifyConfig.record
            rec["scored_features"] = np.round(pose.scored_features, 6).tolist()
            rec["scored_chosen"] = pose.chosen
        H = self.hypotheses.get(inst)
        if H is not None and pose.correspondences is not None:
            src, tgt = pose.correspondences
            mask = dg.true_matches(src, tgt, H, threshold)
            rec["true_matches"] = int(mask.sum())
            T = dg.oracle_pose(src, tgt, mask)
            rec["oracle_transform"] = None if T is None else matrix_to_json(T)
        return rec


def _scene_jobs(ds: Dataset, split: str, limit: int | None) -> list[tuple[str, list[str]]]:
    jobs, n = [], 0
    for scene in ds.scenes_in(split):
        rescans = []
        for r in scene.scans:
            if limit is not None and n >= limit:
                break
            rescans.append(r.scan_id)
            n += 1
        if rescans:
            jobs.append((scene.reference, rescans))
    return jobs


@one_blas_thread()  # the diagnostics' bits, as the poses', must not depend on the threads
def run_scene(cfg: BenchmarkConfig, reference: str, rescans: list[str]) -> list[tuple[str, str]]:
    """Run every method on the rescans of one scene, writing one file per pair; returns the
    (method, rescan) pairs it wrote. Geometry is shared between methods and rescans."""
    from rio3d.pose.methods import method_components
    from rio3d.pose.pipeline import default_instances, relocalize_pair

    ds = Dataset(cfg.root)
    geoms: dict = {}
    done = []
    descriptors = {}
    store = None if cfg.feature_cache is None else FeatureStore(cfg.feature_cache)
    # the reference's volumes are built once, around the objects of all its rescans
    ref_scan = ds.scan(reference)
    wanted = [ref_scan.instance_points(i) for r in rescans for i in default_instances(ds, r)]
    volume_points = np.concatenate(wanted) if wanted else None
    for rid in rescans:
        geom_seconds = 0.0
        truth = None
        for method in cfg.methods:
            path = _pair_file(cfg.out, method, rid)
            stamp = pair_stamp(cfg, method, reference, rid)
            if _pair_done(cfg.out, method, rid, stamp):
                continue
            if method not in descriptors:
                descriptors[method] = method_components(
                    method, cfg.weights, cfg.reloc.learned_evaluation, cfg.reloc.device,
                    cfg.reloc.learned_precision, cfg.reloc.fpfh_voxel)
            timer = Timer()
            descs, search = descriptors[method]
            res = relocalize_pair(ds, reference, rid, descs, cfg.reloc, geometries=geoms,
                                  timer=timer, search=search, volume_points=volume_points,
                                  store=store)
            # building a scan's geometry is paid once for all methods: charge each method
            # the cost of the first build (what it would pay on its own)
            if timer.seconds.get("geometry", 0.0) > geom_seconds:
                geom_seconds = timer.seconds["geometry"]
            timer.seconds["geometry"] = geom_seconds
            if truth is None:  # after the pipeline, so that it is not timed as a stage
                truth = _TruthOfPair(ds, reference, rid, geoms[rid].vertices)
            write_json_atomic(path, {
                "format": PAIR_FORMAT, "stamp": stamp,
                "reference": reference, "rescan": rid, "method": method,
                "predictions": [p.to_json() for p in res.predictions()],
                "instances": [truth.diagnose(p, cfg.reloc.ransac.threshold,
                                             cfg.reloc.verify.record,
                                             pose_scorer(cfg.reloc, geoms[reference],
                                                         ref_scan.instance_points(p.instance),
                                                         geoms[rid], res.changes, p.instance))
                              for p in res.poses],
                "seconds": {s: timer.seconds.get(s, 0.0) for s in STAGES},
                "described_keypoints": timer.counts.get("descriptors", 0),
                "cached_keypoints": timer.counts.get("feature_cache", 0),
            }, indent=None)
            done.append((method, rid))
        # the reference stays for the scene's next rescan; a finished rescan is dropped
        geoms.pop(rid, None)
    return done


def _worker(args: tuple[BenchmarkConfig, str, list[str]]) -> list[tuple[str, str]]:
    cfg, ref, rescans = args
    return run_scene(cfg, ref, rescans)


def _instance_record(r: InstanceResult, diag: dict | None) -> dict:
    """One entry of ``instances.json``: the evaluator's verdict, what the pipeline saw and
    the cause."""
    e = r.error
    ok = [e is not None and e.correct(t) for t in THRESHOLDS]
    diag = diag or {}

    def correct_20(key: str) -> bool | None:
        T = diag.get(key)
        return None if T is None else r.error_of(matrix_from_json(T)).correct(THRESHOLDS[1])

    visible, true_count = diag.get("visible_share"), diag.get("true_matches")
    coarse_ok = correct_20("coarse_transform")
    oracle_ok = correct_20("oracle_transform")
    scored = diag.get("scored_transforms")
    each = None if scored is None or e is None else [
        r.error_of(matrix_from_json(T)).correct(THRESHOLDS[1]) for T in scored]
    scored_ok = None if each is None else any(each)
    recorded = {}
    if diag.get("scored_features") is not None and each is not None:
        # what a verifier ranker is fitted on (rio3d.pose.ranker, rio3d train-verifier)
        recorded = {"scored_correct_20": each, "scored_features": diag["scored_features"],
                    "scored_chosen": diag.get("scored_chosen")}
    return {
        "reference": r.reference, "rescan": r.rescan, "instance": int(r.instance),
        "label": r.label, "rio7": r.rio7, "symmetry": Symmetry.parse(int(r.symmetry)).short_name,
        "correct_10": ok[0], "correct_20": ok[1],
        "rotation_error_deg": None if e is None else e.rotation_deg,
        "translation_error_m": None if e is None else e.translation_m,
        "visible_share": visible,
        "keypoints": diag.get("keypoints"), "matches": diag.get("matches"),
        "inliers": diag.get("inliers"), "true_matches": true_count,
        "coarse_correct_20": coarse_ok, "oracle_correct_20": oracle_ok,
        "scored_right_20": scored_ok,
        "chosen_score": diag.get("chosen_score"), "truth_score": diag.get("truth_score"),
        "truth_scored_higher": dg.truth_scored_higher(ok[1], diag.get("chosen_score"),
                                                      diag.get("truth_score")),
        "cause": dg.classify(ok[1], visible, true_count, coarse_ok, oracle_ok),
        **recorded,
    }


def summarize_method(cfg: BenchmarkConfig, method: str, ds: Dataset,
                     pairs: list[str]) -> tuple[dict, dict[str, int]]:
    """Merge a method's pair files into predictions, metrics, timing and instances files;
    returns the evaluator's summary and its loss counts
    (:func:`~rio3d.benchmark.diagnostics.loss_counts`)."""
    preds: list[Prediction] = []
    diags: dict[tuple[str, int], dict] = {}
    seconds = defaultdict(float)
    keypoints = cached = 0
    for rid in pairs:
        path = _pair_file(cfg.out, method, rid)
        rec = json.loads(path.read_text())
        preds += parse_predictions({"predictions": rec["predictions"]}, path)
        for d in rec.get("instances", []):
            diags[(rid, int(d["instance"]))] = d
        for s, v in rec["seconds"].items():
            seconds[s] += v
        keypoints += rec["described_keypoints"]
        cached += rec.get("cached_keypoints", 0)
    mdir = cfg.out / method
    write_predictions(mdir / "predictions.json", preds)
    ev = evaluate(ds, preds, cfg.translation_error, rescans=pairs)  # type: ignore[arg-type]
    write_json_atomic(mdir / "metrics.json", ev.summary)
    records = [_instance_record(r, diags.get((r.rescan, r.instance))) for r in ev.results]
    write_json_atomic(mdir / "instances.json", records, indent=1)
    n = max(len(pairs), 1)
    per_pair = {s: seconds.get(s, 0.0) / n for s in STAGES}
    per_pair["total"] = sum(per_pair.values())
    desc_s = seconds.get("descriptors", 0.0)
    write_json_atomic(mdir / "weights.json",
                      weights_used(method, cfg.weights, cfg.reloc.learned_evaluation))
    write_json_atomic(mdir / "timing.json", {
        "pairs": len(pairs), "seconds_per_pair": per_pair,
        "keypoints_per_second": keypoints / desc_s if desc_s > 0 else 0.0,
        "keypoints_read_from_cache": cached})
    return ev.summary, dg.loss_counts(records)


def run_benchmark(cfg: BenchmarkConfig, progress: bool = True) -> dict[str, dict]:
    """Run (or resume) the benchmark; returns each method's summary."""
    from tqdm import tqdm

    ds = Dataset(cfg.root)
    jobs = _scene_jobs(ds, cfg.split, cfg.limit)
    pairs = [r for _, rs in jobs for r in rs]
    if not pairs:
        raise DatasetError(ds.root / "3RScan.json", f"the {cfg.split} split has no rescans")
    cfg.out.mkdir(parents=True, exist_ok=True)
    bars = {m: tqdm(total=len(pairs), desc=f"{m:>8}", unit="pair", position=i,
                    disable=not progress, leave=True)
            for i, m in enumerate(cfg.methods)}
    done = {(m, r): _pair_done(cfg.out, m, r, pair_stamp(cfg, m, ref, r))
            for ref, rs in jobs for r in rs for m in cfg.methods}
    for m in cfg.methods:
        bars[m].update(sum(done[m, r] for r in pairs))
    todo = [(ref, [r for r in rs if not all(done[m, r] for m in cfg.methods)])
            for ref, rs in jobs]
    todo = [(ref, rs) for ref, rs in todo if rs]
    for done in parallel_map(_worker, [(cfg, ref, rs) for ref, rs in todo], cfg.workers):
        for m, _ in done:
            bars[m].update(1)
    for b in bars.values():
        b.close()
    summaries, causes = {}, {}
    for m in cfg.methods:
        summaries[m], causes[m] = summarize_method(cfg, m, ds, pairs)
    write_json_atomic(cfg.out / RUN_FILE, {"format": 1, "config": config_to_dict(cfg)})
    write_text_atomic(cfg.out / "tables.md", tables_markdown(summaries, cfg, causes))
    return summaries


def _weights_line(cfg: BenchmarkConfig) -> str:
    """The weights the learned methods of a run loaded, as a sentence (empty for none)."""
    seen: dict[str, dict] = {}
    for m in cfg.methods:
        seen.update(weights_used(m, cfg.weights, cfg.reloc.learned_evaluation))
    if not seen:
        return ""
    parts = [f"`{d}` {r['source']} (`{r['path']}`, sha256 {str(r['sha256'])[:12]}"
             + (f", evaluated {r['evaluation']}" if "evaluation" in r else "") + ")"
             for d, r in seen.items()]
    return " Weights: " + "; ".join(parts) + ". " + _learned_views_words(cfg.reloc)


def _learned_views_words(rc: RelocalizerConfig) -> str:
    """How the learned descriptors' views were described and matched, as a sentence."""
    views = f"{rc.learned_turns} turn{'s' if rc.learned_turns > 1 else ''}" + (
        f" matched as `{rc.learned_pool}`" if rc.learned_turns > 1 else "")
    return (f"Learned views: {views}, context `{rc.learned_context}`, turns from "
            f"`{rc.learned_align}`, features' agreement from the "
            f"`{rc.verify.feature_views}` view.")


def _ranker_words(name: str) -> str:
    """What chooses among the refined poses, in words."""
    if name == "off":
        return "the best score"
    return "the shipped ranker" if name == "shipped" else f"the ranker `{name}`"


def tables_markdown(summaries: dict[str, dict], cfg: BenchmarkConfig,
                    causes: dict[str, dict[str, int]] | None = None) -> str:
    """The tables file: this run's Tables 3 and 4 and failure causes, then the paper's
    tables for comparison."""
    return (f"# Re-localization benchmark\n\nDataset `{cfg.root}`, split `{cfg.split}`, "
            f"translation error `{cfg.translation_error}`, keypoints "
            f"`{cfg.reloc.keypoints.method}`, hub-penalised match sets "
            f"`{cfg.reloc.match_hubs:g}`, hypotheses "
            f"`{'gravity' if cfg.reloc.ransac.dof == 4 else '6dof'}`, {cfg.reloc.candidates} "
            f"candidates scored by `{cfg.reloc.verify.score}` ({cfg.reloc.verify.refine_top} "
            f"refined before the choice, {cfg.reloc.verify.turns} turns each; chosen by "
            f"{_ranker_words(cfg.reloc.verify.ranker)}), change masks "
            f"`{cfg.reloc.changes.mode}`, refinement `{cfg.reloc.refine}`."
            f"{_weights_line(cfg)}\n\n"
            "## Table 3: recall and median errors of the correct predictions\n\n"
            f"{table3(summaries)}\n\n## Table 4: recall per class at 20 cm, 20 deg\n\n"
            f"{table4(summaries)}\n\n"
            + (f"## Why instances were lost (`<method>/instances.json`)\n\n"
               f"{causes_table(causes)}\n\n" if causes else "")
            + "## The paper's tables (real 3RScan test set)\n\n"
            f"{paper_tables()}\n")
