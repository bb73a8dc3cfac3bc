"""The generator end to end on the tiny preset: a valid dataset, exact ground truth in the
3RScan convention, byte-identical output for a seed, and resuming."""

import hashlib
import json
import shutil

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rio3d.cli.main import main
from rio3d.dataset.conventions import instance_pose_in_rescan
from rio3d.dataset.root import Dataset
from rio3d.dataset.validate import validate_dataset
from rio3d.errors import RioError
from rio3d.geometry.transforms import apply_transform
from rio3d.synth.config import SynthConfig
from rio3d.synth.generate import generate_dataset, scene_splits


def digest(root):
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and ".synth" not in p.parts:
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "tiny"
    cfg = SynthConfig.preset_config("tiny", scenes=2, seed=5, rescans=1)
    generate_dataset(root, cfg, progress=False)
    return root, cfg


def test_dataset_is_complete_and_valid(tiny):
    root, _ = tiny
    assert validate_dataset(root) == []
    ds = Dataset(root)
    assert len(ds.scenes) == 2 and all(len(s.scans) == 1 for s in ds.scenes)
    for sid in ds.scan_ids:
        folder = root / sid
        for name in ("mesh.refined.v2.obj", "labels.instances.annotated.v2.ply",
                     "semseg.v2.json", "sequence/_info.txt", "sequence/frame-000000.color.jpg",
                     "sequence/frame-000000.depth.pgm", "sequence/frame-000000.pose.txt"):
            assert (folder / name).is_file(), name
        with ds.scan(sid).sequence() as seq:
            assert seq.color(0).shape == (540, 960, 3)
            assert seq.depth(0).shape == (172, 224)
    assert (root / "objects.json").is_file() and (root / "splits" / "train.txt").is_file()


def test_rigid_transforms_map_reference_onto_rescan(tiny):
    root, cfg = tiny
    ds = Dataset(root)
    checked = 0
    for scene, rescan in ds.pairs():
        ref, res = ds.scan(scene.reference), ds.scan(rescan.scan_id)
        instances = set(ref.labels.instance_ids()) & set(res.labels.instance_ids())
        labels = ref.instance_labels()
        for inst in instances:
            if labels.get(int(inst)) in ("wall", "floor", "ceiling", "door", "doorframe",
                                         "window"):
                continue  # structure: each scan sees other parts of it
            T = instance_pose_in_rescan(rescan, int(inst))
            if T is None:
                continue
            a = apply_transform(T, ref.instance_points(int(inst)))
            b = res.instance_points(int(inst))
            if len(a) < 30 or len(b) < 30:
                continue
            # the two reconstructions differ by noise and coverage, not by the pose: where one
            # scan saw less of the object, its points still lie on the other's
            d = min(np.median(cKDTree(b).query(a)[0]), np.median(cKDTree(a).query(b)[0]))
            assert d < 2.5 * cfg.voxel_size, (inst, d)
            checked += 1
    assert checked >= 5
    assert sum(len(r.rigid) for _, r in ds.pairs()) >= 1


def test_same_seed_same_bytes_and_resume(tiny, tmp_path):
    root, cfg = tiny
    again = tmp_path / "again"
    generate_dataset(again, cfg, progress=False)
    assert digest(again) == digest(root)
    # a crash after the first scene: its record and folders remain, the second is redone
    rec = json.loads((again / ".synth" / "scenes" / "scene-00001.json").read_text())
    for sid in [rec["scene"]["reference"]] + [r["reference"] for r in rec["scene"]["scans"]]:
        shutil.rmtree(again / sid)
    (again / ".synth" / "scenes" / "scene-00001.json").unlink()
    generate_dataset(again, cfg, progress=False)
    assert digest(again) == digest(root)


def test_a_finished_dataset_generated_again_keeps_its_files(tiny, tmp_path):
    """Generating a finished dataset again (the demo does, each time it runs) rewrites
    nothing, modification times included: the benchmark's pair stamps read the metadata's
    size and time, and a rewritten 3RScan.json would make every finished pair run again."""
    from rio3d.benchmark.runner import BenchmarkConfig, pair_stamp

    root, cfg = tiny
    again = tmp_path / "again"
    shutil.copytree(root, again)
    files = [p for p in sorted(again.rglob("*")) if p.is_file()]
    times = {p: p.stat().st_mtime_ns for p in files}
    ds = Dataset(again)
    scene = ds.scenes_in("all")[0]
    bench = BenchmarkConfig(root=again, out=tmp_path / "b", methods=("fpfh",))
    stamp = pair_stamp(bench, "fpfh", scene.reference, scene.scans[0].scan_id)
    generate_dataset(again, cfg, progress=False)
    assert {p: p.stat().st_mtime_ns for p in files} == times
    assert pair_stamp(bench, "fpfh", scene.reference, scene.scans[0].scan_id) == stamp
    # metadata that does not hold what the records say is written again
    (again / "3RScan.json").write_text("[]\n")
    generate_dataset(again, cfg, progress=False)
    assert digest(again) == digest(root)


def test_other_settings_are_refused(tiny):
    root, _ = tiny
    other = SynthConfig.preset_config("tiny", scenes=2, seed=6, rescans=1)
    with pytest.raises(RioError, match="other settings"):
        generate_dataset(root, other, progress=False)


def test_splits_roughly_80_10_10():
    splits = scene_splits(SynthConfig(scenes=50))
    assert splits.count("test") == 5 and splits.count("validation") == 5
    small = scene_splits(SynthConfig(scenes=3))
    assert sorted(small) == ["test", "train", "validation"]


def test_cli_synth_and_render(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["synth", str(out), "--scenes", "1", "--preset", "tiny", "--rescans", "1",
                 "--no-sequence", "--preview", "--quiet", "--frames", "40"]) == 0
    ds = Dataset(out)
    sid = ds.scan_ids[0]
    assert not (out / sid / "sequence").exists()
    assert (out / "previews" / f"{sid}.png").is_file()
    png = tmp_path / "r.png"
    assert main(["render", str(out / sid), "--out", str(png), "--view", "perspective",
                 "--width", "200", "--height", "150"]) == 0
    from PIL import Image

    with Image.open(png) as im:
        assert im.size == (200, 150)
        assert np.asarray(im).std() > 5  # not a blank picture
    assert main(["render", str(tmp_path / "nope"), "--out", str(png)]) == 1


def test_annotated_boxes_hold_the_labelled_vertices(tiny):
    """Each instance's semseg box is its model's box at its true pose: the labelled vertices
    (which carry the scan's noise and drift) lie inside it, grown by a few centimetres."""
    root, _ = tiny
    ds = Dataset(root)
    checked = 0
    for sid in ds.scan_ids:
        scan = ds.scan(sid)
        for g in scan.semseg.groups:
            assert g.obb is not None
            pts = scan.instance_points(g.object_id)
            local = (pts - g.obb.centroid) @ g.obb.axes
            inside = np.all(np.abs(local) <= g.obb.axes_lengths / 2 + 0.05, axis=1)
            assert inside.mean() > 0.95, (sid, g.object_id, g.label, inside.mean())
            checked += 1
    assert checked >= 10


def test_another_generator_version_is_refused(tiny, tmp_path):
    root, cfg = tiny
    again = tmp_path / "old"
    shutil.copytree(root, again)
    path = again / ".synth" / "config.json"
    rec = json.loads(path.read_text())
    rec["generator_version"] = 3
    path.write_text(json.dumps(rec))
    with pytest.raises(RioError, match="generator version 3"):
        generate_dataset(again, cfg, progress=False)


def test_a_generation_killed_midway_resumes_exactly(tmp_path):
    """SIGKILL `rio3d synth` once its first scene is finished, while the second is being
    made, start it again, and the dataset is byte for byte an uninterrupted one."""
    from tests.conftest import run_killed

    args = ["synth", "--preset", "tiny", "--scenes", "2", "--seed", "11", "--rescans", "1",
            "--no-sequence", "--quiet"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert main([*args[:1], str(whole), *args[1:]]) == 0
    run_killed([*args[:1], str(killed), *args[1:]],
               lambda: (killed / ".synth" / "scenes" / "scene-00000.json").is_file())
    assert not (killed / ".synth" / "scenes" / "scene-00001.json").is_file()
    # what a kill in mid-write leaves (the kill's moment decides whether it does)
    (killed / "splits").mkdir(exist_ok=True)
    (killed / "splits" / ".train.txt.x1y2.tmp").write_text("half")
    (killed / ".some-scan.z3.partial").mkdir()
    assert main([*args[:1], str(killed), *args[1:]]) == 0
    assert digest(killed) == digest(whole)
