"""Truncated and garbled inputs give a clean DatasetError naming the file, never a crash."""

import json
import zipfile

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rio3d.dataset.meta import parse_objects, parse_scenes, read_scenes
from rio3d.dataset.obj import read_obj
from rio3d.dataset.ply import LabelledMesh, read_labels_ply, write_labels_ply
from rio3d.dataset.predictions import parse_predictions
from rio3d.dataset.semseg import parse_semseg
from rio3d.dataset.sequence import Sequence, decode_pgm16
from rio3d.errors import DatasetError

FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True) |
    st.text(max_size=4) | st.sampled_from(["reference", "scans", "rigid", "transform"]),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(
        st.sampled_from(["reference", "type", "scans", "rigid", "transform", "removed",
                         "nonrigid", "ambiguity", "instance_reference", "symmetry",
                         "instance_source", "instance_target", "segGroups", "objectId",
                         "label", "obb", "predictions", "rescan", "instance", "scan",
                         "objects", "id", "centroid"]), children, max_size=6),
    max_leaves=25)


def _clean(fn, *args):
    try:
        fn(*args)
    except DatasetError as exc:
        assert exc.path is not None
        assert str(exc.path) in str(exc)


@FUZZ
@given(json_values)
def test_json_parsers_never_crash(tmp_path, data):
    p = tmp_path / "f.json"
    for fn in (parse_scenes, parse_objects, parse_semseg, parse_predictions):
        _clean(fn, data, p)


def _valid_meta_bytes() -> bytes:
    T = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]
    return json.dumps([{"reference": "a", "type": "train", "scans": [
        {"reference": "b", "transform": T, "rigid": [{"instance_reference": 1,
                                                      "instance_rescan": 1, "symmetry": 0,
                                                      "transform": T}],
         "nonrigid": [], "removed": []}]}]).encode()


@FUZZ
@given(st.integers(0, 400), st.binary(max_size=8))
def test_truncated_or_garbled_3rscan_json(tmp_path, cut, junk):
    p = tmp_path / "3RScan.json"
    data = _valid_meta_bytes()
    p.write_bytes(data[:cut] + junk)
    _clean(read_scenes, p)


def _ply_bytes(tmp_path) -> bytes:
    n = 20
    lm = LabelledMesh(np.random.default_rng(0).normal(size=(n, 3)).astype(np.float32),
                      np.zeros((n, 3), np.uint8), np.array([[0, 1, 2], [2, 3, 4]]),
                      *(np.ones(n, int) for _ in range(5)))
    write_labels_ply(tmp_path / "ok.ply", lm)
    return (tmp_path / "ok.ply").read_bytes()


@FUZZ
@given(st.data())
def test_truncated_or_garbled_ply(tmp_path, data):
    raw = _ply_bytes(tmp_path)
    cut = data.draw(st.integers(0, len(raw) - 1))
    junk = data.draw(st.binary(max_size=6))
    pos = data.draw(st.integers(0, len(raw) - 1))
    garbled = raw[:pos] + junk + raw[pos + len(junk):]
    for blob in (raw[:cut], garbled):
        p = tmp_path / "bad.ply"
        p.write_bytes(blob)
        _clean(read_labels_ply, p)


@FUZZ
@given(st.text(alphabet="vf 0123456789./-\nxe", max_size=120))
def test_garbled_obj(tmp_path, text):
    p = tmp_path / "m.obj"
    p.write_text(text)
    _clean(read_obj, p)


@FUZZ
@given(st.binary(max_size=40))
def test_garbled_pgm(tmp_path, blob):
    _clean(decode_pgm16, b"P5\n2 2\n65535\n"[: len(blob) % 14] + blob, tmp_path / "d.pgm")


@FUZZ
@given(st.integers(0, 2000))
def test_truncated_sequence_zip(tmp_path, cut):
    scan = tmp_path / "s"
    scan.mkdir(exist_ok=True)
    full = tmp_path / "full.zip"
    if not full.exists():
        with zipfile.ZipFile(full, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("_info.txt", "m_colorWidth = 4\nm_colorHeight = 2\nm_depthWidth = 2\n"
                        "m_depthHeight = 2\nm_calibrationColorIntrinsic = "
                        + " ".join(["1"] * 16) + "\nm_calibrationDepthIntrinsic = "
                        + " ".join(["1"] * 16) + "\n")
            zf.writestr("frame-000000.depth.pgm", b"P5\n2 2\n65535\n" + bytes(8))
            zf.writestr("frame-000000.pose.txt", " ".join(["1"] * 16))
    blob = full.read_bytes()
    (scan / "sequence.zip").write_bytes(blob[: cut % (len(blob) + 1)])

    def read_all():
        with Sequence.open(scan) as seq:
            for f in seq.frame_ids:
                seq.depth(f)
                seq.pose(f)

    _clean(read_all)
