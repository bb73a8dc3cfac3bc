"""The benchmark runner (``rio3d benchmark``): every rescan of a split, every method.

Output, per method, in ``OUT/<method>/``: ``predictions.json`` (the evaluator's format),
``metrics.json`` (the evaluator's ``--json`` summary), ``timing.json``, and ``pairs/`` with
one file per finished pair, which is what makes an interrupted run resume where it stopped.
``OUT/tables.md`` holds Tables 3 and 4 of the paper for the methods run. Every file is written
atomically.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rio3d.benchmark.evaluate import evaluate
from rio3d.benchmark.predictions import Prediction, parse_predictions, write_predictions
from rio3d.benchmark.tables import paper_tables, table3, table4
from rio3d.dataset.root import Dataset
from rio3d.pose.relocalize import RelocalizerConfig, Timer
from rio3d.utils.io import write_json_atomic, write_text_atomic

STAGES = ("geometry", "keypoints", "descriptors", "matching", "ransac", "refine")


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
    """

    root: Path
    out: Path
    split: str = "test"
    methods: tuple[str, ...] = ("fpfh", "shot")
    workers: int = 1
    reloc: RelocalizerConfig = field(default_factory=RelocalizerConfig)
    translation_error: str = "centre"
    limit: int | None = None


def _pair_file(out: Path, method: str, rescan: str) -> Path:
    return out / method / "pairs" / f"{rescan}.json"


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


def run_scene(cfg: BenchmarkConfig, reference: str, rescans: list[str]) -> list[tuple[str, str]]:
    """Run every method on the rescans of one scene, writing one file per pair; returns the
    (method, rescan) pairs it wrote. Geometry is shared between methods and rescans."""
    from rio3d.descriptors import make_descriptor
    from rio3d.pose.pipeline import relocalize_pair

    ds = Dataset(cfg.root)
    geoms: dict = {}
    done = []
    descriptors = {}
    for rid in rescans:
        geom_seconds = 0.0
        for method in cfg.methods:
            path = _pair_file(cfg.out, method, rid)
            if path.is_file():
                continue
            if method not in descriptors:
                descriptors[method] = make_descriptor(method)
            timer = Timer()
            res = relocalize_pair(ds, reference, rid, descriptors[method], cfg.reloc,
                                  geometries=geoms, timer=timer)
            # building a scan's geometry is paid once for all methods: charge each method
            # the cost of the first build (what it would pay on its own)
            if timer.seconds.get("geometry", 0.0) > geom_seconds:
                geom_seconds = timer.seconds["geometry"]
            timer.seconds["geometry"] = geom_seconds
            write_json_atomic(path, {
                "reference": reference, "rescan": rid, "method": method,
                "predictions": [p.to_json() for p in res.predictions()],
                "seconds": {s: timer.seconds.get(s, 0.0) for s in STAGES},
                "described_keypoints": timer.counts.get("descriptors", 0),
            }, indent=None)
            done.append((method, rid))
        # the reference stays for the scene's next rescan; a finished rescan is dropped
        geoms.pop(rid, None)
    return done


def _worker(args: tuple[BenchmarkConfig, str, list[str]]) -> list[tuple[str, str]]:
    cfg, ref, rescans = args
    return run_scene(cfg, ref, rescans)


def summarize_method(cfg: BenchmarkConfig, method: str, ds: Dataset,
                     pairs: list[str]) -> dict:
    """Merge a method's pair files into predictions, metrics and timing files."""
    preds: list[Prediction] = []
    seconds = defaultdict(float)
    keypoints = 0
    for rid in pairs:
        path = _pair_file(cfg.out, method, rid)
        rec = json.loads(path.read_text())
        preds += parse_predictions({"predictions": rec["predictions"]}, path)
        for s, v in rec["seconds"].items():
            seconds[s] += v
        keypoints += rec["described_keypoints"]
    mdir = cfg.out / method
    write_predictions(mdir / "predictions.json", preds)
    ev = evaluate(ds, preds, cfg.translation_error, rescans=pairs)  # type: ignore[arg-type]
    write_json_atomic(mdir / "metrics.json", ev.summary)
    n = max(len(pairs), 1)
    per_pair = {s: seconds.get(s, 0.0) / n for s in STAGES}
    per_pair["total"] = sum(per_pair.values())
    desc_s = seconds.get("descriptors", 0.0)
    write_json_atomic(mdir / "timing.json", {
        "pairs": len(pairs), "seconds_per_pair": per_pair,
        "keypoints_per_second": keypoints / desc_s if desc_s > 0 else 0.0})
    return ev.summary


def run_benchmark(cfg: BenchmarkConfig, progress: bool = True) -> dict[str, dict]:
    """Run (or resume) the benchmark; returns each method's summary."""
    from tqdm import tqdm

    ds = Dataset(cfg.root)
    jobs = _scene_jobs(ds, cfg.split, cfg.limit)
    pairs = [r for _, rs in jobs for r in rs]
    cfg.out.mkdir(parents=True, exist_ok=True)
    bars = {m: tqdm(total=len(pairs), desc=f"{m:>8}", unit="pair", position=i,
                    disable=not progress, leave=True)
            for i, m in enumerate(cfg.methods)}
    for m in cfg.methods:
        bars[m].update(sum(_pair_file(cfg.out, m, r).is_file() for r in pairs))
    todo = [(ref, [r for r in rs if any(not _pair_file(cfg.out, m, r).is_file()
                                        for m in cfg.methods)]) for ref, rs in jobs]
    todo = [(ref, rs) for ref, rs in todo if rs]
    if cfg.workers <= 1 or len(todo) <= 1:
        for ref, rs in todo:
            for m, _ in run_scene(cfg, ref, rs):
                bars[m].update(1)
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(min(cfg.workers, len(todo))) as pool:
            for done in pool.imap_unordered(_worker, [(cfg, ref, rs) for ref, rs in todo]):
                for m, _ in done:
                    bars[m].update(1)
    for b in bars.values():
        b.close()
    summaries = {m: summarize_method(cfg, m, ds, pairs) for m in cfg.methods}
    write_text_atomic(cfg.out / "tables.md", tables_markdown(summaries, cfg))
    return summaries


def tables_markdown(summaries: dict[str, dict], cfg: BenchmarkConfig) -> str:
    """The tables file: this run's Tables 3 and 4, then the paper's for comparison."""
    return (f"# Re-localization benchmark\n\nDataset `{cfg.root}`, split `{cfg.split}`, "
            f"translation error `{cfg.translation_error}`, keypoints "
            f"`{cfg.reloc.keypoints.method}`, refinement `{cfg.reloc.refine}`.\n\n"
            "## Table 3: recall and median errors of the correct predictions\n\n"
            f"{table3(summaries)}\n\n## Table 4: recall per class at 20 cm, 20 deg\n\n"
            f"{table4(summaries)}\n\n## The paper's tables (real 3RScan test set)\n\n"
            f"{paper_tables()}\n")
