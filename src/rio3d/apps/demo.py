"""``rio3d demo``: the whole path on a small synthetic dataset, with no arguments."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from dataclasses import dataclass, field
from pathlib import Path

from rio3d.benchmark.diagnostics import loss_counts
from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
from rio3d.benchmark.tables import causes_table, table3, table4
from rio3d.synth.config import SynthConfig
from rio3d.utils.cache import user_cache


def available_methods() -> tuple[str, ...]:
    """Every method that can run here: the hand-crafted ones and each learned one with
    weights installed or shipped with the package."""
    methods = ["fpfh", "shot"]
    if importlib.util.find_spec("torch") is None:  # the learned methods need it
        return tuple(methods)
    from rio3d.descriptors.weights import resolve_weights

    methods += [m for m in ("3dmatch", "rio-static", "rio") if resolve_weights(m)]
    return tuple(methods)


@dataclass
class DemoConfig:
    """The demo's settings.

    Attributes:
        out: where the benchmark output and the pictures go.
        cache: where the synthetic dataset is kept between runs (default
            ``$RIO3D_CACHE`` or ``~/.cache/rio3d``).
        scenes: synthetic test scenes.
        seed: their seed.
        methods: methods to run (default: every method that is built).
        workers: scenes processed in parallel.
        preset: the synthetic preset (``default``; tests use ``tiny``).
    """

    out: Path = Path("rio3d-out/demo")
    cache: Path | None = None
    scenes: int = 4
    seed: int = 2019
    methods: tuple[str, ...] = field(default_factory=available_methods)
    workers: int = 2
    preset: str = "default"

    def synth_config(self) -> SynthConfig:
        cfg = SynthConfig.preset_config(self.preset, scenes=self.scenes, seed=self.seed)
        cfg.max_rescans = 1  # one rescan per scene keeps the demo within minutes
        cfg.sequence = False
        cfg.split = (0.0, 0.0, 1.0)
        return cfg


def demo_dataset(cfg: DemoConfig, progress: bool = True) -> Path:
    """Generate the demo dataset, or reuse it from the cache (keyed on its settings)."""
    from rio3d.synth import GENERATOR_VERSION
    from rio3d.synth.generate import generate_dataset

    scfg = cfg.synth_config()
    key = hashlib.sha256(json.dumps([GENERATOR_VERSION, scfg.to_dict()],
                                    sort_keys=True).encode()).hexdigest()[:12]
    root = (cfg.cache or user_cache()) / f"demo-{key}"
    generate_dataset(root, scfg, workers=cfg.workers, progress=progress)
    return root


def write_pictures(root: Path, bench_out: Path, methods: tuple[str, ...], out: Path,
                   max_pairs: int = 6) -> list[Path]:
    """One picture per (method, pair): predicted poses next to the ground truth, in method
    order. Each pair's scans are read, and its rescan and ground truth drawn, once for all
    the methods (:class:`~rio3d.render.results.PairRenderer`)."""
    from rio3d.benchmark.evaluate import evaluate
    from rio3d.dataset.conventions import instance_pose_in_rescan
    from rio3d.dataset.predictions import read_predictions
    from rio3d.dataset.root import Dataset
    from rio3d.render.raycast import save_png
    from rio3d.render.results import PairRenderer, relocalization_picture

    ds = Dataset(root)
    poses: dict[str, dict[str, dict[int, object]]] = {}  # method -> rescan -> poses
    results: dict[str, list] = {}
    causes: dict[str, dict] = {}
    for m in methods:  # the evaluations first: they read the references' labels only
        preds = read_predictions(bench_out / m / "predictions.json")
        results[m] = evaluate(ds, preds).results
        inst_file = bench_out / m / "instances.json"
        causes[m] = ({(r["rescan"], r["instance"]): r["cause"]
                      for r in json.loads(inst_file.read_text())} if inst_file.is_file() else {})
        by_pair: dict[str, dict[int, object]] = {}
        for p in preds:
            by_pair.setdefault(p.rescan, {})[p.instance] = p.transform
        poses[m] = {rid: by_pair[rid] for rid in list(by_pair)[:max_pairs]}
    pairs = list(dict.fromkeys(rid for m in methods for rid in poses[m]))
    written: dict[tuple[str, str], Path] = {}
    for rid in pairs:  # then pair by pair, every method's picture of it
        scene = ds.scene_of(rid)
        rescan = ds.rescan(rid)
        renderer = PairRenderer(ds.scan(scene.reference).labels, ds.scan(rid).labels)
        for m in methods:
            if rid not in poses[m]:
                continue
            truth = {i: instance_pose_in_rescan(rescan, i) for i in poses[m][rid]}
            truth = {i: T for i, T in truth.items() if T is not None}
            caps, right = {}, {}
            for r in results[m]:
                if r.rescan == rid:
                    ok = r.error is not None and r.error.correct((0.2, 20.0))
                    right[r.instance] = ok
                    why = causes[m].get((r.rescan, r.instance))
                    caps[r.instance] = (f"{r.instance} {r.label}: "
                                        + ("correct" if ok else
                                           f"wrong, {why}" if why else "wrong")
                                        + ("" if r.error is None else
                                           f" ({r.error.rotation_deg:.0f} deg, "
                                           f"{100 * r.error.translation_m:.0f} cm)"))
            img = relocalization_picture(renderer.reference_labels, renderer.rescan_labels,
                                         poses[m][rid], truth, caps, title=f"({m})",
                                         correct=right, renderer=renderer)
            path = out / f"{m}-{rid[:8]}.png"
            save_png(path, img)
            written[m, rid] = path
    return [written[m, rid] for m in methods for rid in poses[m] if (m, rid) in written]


def run_demo(cfg: DemoConfig, progress: bool = True) -> dict[str, dict]:
    """Make or reuse the dataset, benchmark every method, print tables, write pictures and
    the report page (``OUT/report.html``)."""
    root = demo_dataset(cfg, progress)
    bench = BenchmarkConfig(root=root, out=cfg.out / "benchmark", split="test",
                            methods=cfg.methods, workers=cfg.workers)
    summaries = run_benchmark(bench, progress=progress)
    print("\nTable 3: re-localization recall and median errors of the correct predictions")
    print(table3(summaries))
    print("\nTable 4: recall per class at 20 cm, 20 deg")
    print(table4(summaries))
    print("\nWhy instances were lost (per instance: <method>/instances.json)")
    print(causes_table({m: loss_counts(json.loads(
        (bench.out / m / "instances.json").read_text())) for m in cfg.methods}))
    pics = write_pictures(root, bench.out, cfg.methods, cfg.out / "pictures")
    print(f"\ndataset:  {root}")
    print(f"results:  {bench.out} (predictions, metrics, timing per method; tables.md)")
    print(f"pictures: {cfg.out / 'pictures'} ({len(pics)} images: predicted poses next to "
          "the ground truth)")
    from rio3d.apps.report import ReportConfig, build_report

    print(f"report:   {build_report(ReportConfig(run=cfg.out))} (one HTML page of it all)")
    return summaries
