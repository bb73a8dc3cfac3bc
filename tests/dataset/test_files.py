"""Round trips of every per-scan file, and the toy dataset read back."""

import io

import numpy as np
import pytest
from PIL import Image

from rio3d.dataset.obj import Mesh, read_obj, write_obj
from rio3d.dataset.ply import LabelledMesh, read_labels_ply, write_labels_ply
from rio3d.dataset.scan import Scan
from rio3d.dataset.semseg import OrientedBox, SegGroup, SemSeg, read_semseg, write_semseg
from rio3d.dataset.sequence import (
    Sequence,
    SequenceInfo,
    decode_pgm16,
    encode_pgm16,
    write_frame,
    write_info,
    zip_sequence,
)
from rio3d.errors import DatasetError


def test_obj_roundtrip_with_colors(tmp_path):
    rng = np.random.default_rng(0)
    m = Mesh(rng.normal(size=(10, 3)), rng.integers(0, 10, size=(6, 3)),
             rng.integers(0, 256, size=(10, 3)).astype(np.uint8))
    write_obj(tmp_path / "m.obj", m)
    back = read_obj(tmp_path / "m.obj")
    np.testing.assert_allclose(back.vertices, m.vertices, atol=1e-6)
    np.testing.assert_array_equal(back.faces, m.faces)
    np.testing.assert_array_equal(back.colors, m.colors)


def test_obj_textured_polygons_and_point_cloud(tmp_path):
    text = ("mtllib mesh.refined.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\n"
            "vt 1 1\nvt 0 1\nusemtl mat0\nf 1/1 2/2 3/3 4/4\n")
    (tmp_path / "q.obj").write_text(text)
    m = read_obj(tmp_path / "q.obj")
    np.testing.assert_array_equal(m.faces, [[0, 1, 2], [0, 2, 3]])
    assert m.material_library == "mesh.refined.mtl"
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                    "f 1/1/1 2/2/1 3/3/1\nf -3/1 -2/2 -1/3\n")
    t = read_obj(tmp_path / "t.obj")
    np.testing.assert_array_equal(t.faces, [[0, 1, 2], [0, 1, 2]])
    (tmp_path / "pc.obj").write_text("v 0 0 0\nv 1 2 3\n")
    pc = read_obj(tmp_path / "pc.obj")
    assert pc.is_point_cloud and pc.vertices.shape == (2, 3)


@pytest.mark.parametrize("text", [
    "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nf 1 2 3\nf -3 -2 -1\n",
    "# made here\r\nmtllib m.mtl\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nusemtl a\r\nf 1 2 3\r\n",
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
    "v 0 0 0\nf 1 1 1\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
    "v 0 0 0\nv 1 0 0 \nv 1 1 0",
])
def test_obj_block_parser_equals_line_parser(tmp_path, text):
    """The block parser takes the common layout and leaves every other file to the line
    parser; either way the mesh is the one the line parser reads."""
    from rio3d.dataset.obj import _read_lines

    path = tmp_path / "m.obj"
    path.write_bytes(text.encode())
    got = read_obj(path)
    want = _read_lines(path, text)
    for name in ("vertices", "faces", "colors", "uvs", "face_uvs", "material",
                 "material_library"):
        a, b = getattr(got, name), getattr(want, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(a, b, err_msg=name)


@pytest.mark.parametrize(("text", "needle"), [
    ("", "no vertices"), ("v 0 0\nv 1 1 1\n", "expected"), ("v 0 0 0\nf 1 2 3\n", "out of range"),
    ("v 0 0 0\nv 0 0 x\n", "vertex"), ("v 0 0 0\nf 1 a 1\n", "face"),
    ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2\n", "2 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 1 1 nan\n", "not finite"), ("v 0 0 0\nv \nv 1 1 1\n", "vertex"),
])
def test_obj_errors(tmp_path, text, needle):
    (tmp_path / "bad.obj").write_text(text)
    with pytest.raises(DatasetError, match=needle) as ei:
        read_obj(tmp_path / "bad.obj")
    assert ei.value.path == tmp_path / "bad.obj"


def test_ply_roundtrip_exact_layout(tmp_path):
    n = 5
    rng = np.random.default_rng(0)
    lm = LabelledMesh(rng.normal(size=(n, 3)).astype(np.float32),
                      rng.integers(0, 256, (n, 3)).astype(np.uint8), np.array([[0, 1, 2]]),
                      np.array([0, 1, 1, 7, 65535]), np.arange(n), np.full(n, 40),
                      np.full(n, 13), np.full(n, 27))
    write_labels_ply(tmp_path / "l.ply", lm)
    header = (tmp_path / "l.ply").read_bytes().split(b"end_header")[0].decode()
    assert "format ascii 1.0" in header
    order = [ln.split()[-1] for ln in header.splitlines() if ln.startswith("property") and
             "list" not in ln]
    assert order == ["x", "y", "z", "red", "green", "blue", "objectId", "globalId", "NYU40",
                     "Eigen13", "RIO27"]
    assert "property ushort objectId" in header and "property uchar RIO27" in header
    assert "property list uchar int vertex_indices" in header
    back = read_labels_ply(tmp_path / "l.ply")
    np.testing.assert_allclose(back.vertices, lm.vertices, atol=1e-6)  # micrometres
    for k in ("object_id", "global_id", "nyu40", "eigen13", "rio27", "colors", "faces"):
        np.testing.assert_array_equal(getattr(back, k), getattr(lm, k))
    assert back.instance_ids().tolist() == [1, 7, 65535]


def _ascii_ply(vertex_lines, face_lines, extra_prop=""):
    head = ["ply", "format ascii 1.0", "comment made by hand",
            f"element vertex {len(vertex_lines)}", "property float x", "property float y",
            "property float z", "property ushort objectId"]
    if extra_prop:
        head.append(extra_prop)
    head += [f"element face {len(face_lines)}", "property list uchar int vertex_indices",
             "end_header"]
    return "\n".join(head + vertex_lines + face_lines) + "\n"


@pytest.mark.parametrize("faces, extra", [
    (["3 0 1 2", "3 0 2 3"], ""),  # triangles: the fast reader
    (["4 0 1 2 3"], ""),  # a quad: plyfile, fanned into triangles
    (["3 0 1 2"], "property double quality"),  # an extra property: kept either way
])
def test_ply_fast_reader_matches_plyfile(tmp_path, faces, extra):
    from rio3d.dataset import ply as ply_mod

    q = " 0.5" if extra else ""
    verts = [f"0 0 0 1{q}", f"1 0 0 1{q}", f"1 1 0 2{q}", f"0 1 0.125 0{q}"]
    path = tmp_path / "h.ply"
    path.write_text(_ascii_ply(verts, faces, extra))
    back = read_labels_ply(path)
    assert back.faces.tolist() == [[0, 1, 2], [0, 2, 3]][:2 if len(faces[0]) > 7 or
                                                           len(faces) == 2 else 1]
    assert back.object_id.tolist() == [1, 1, 2, 0]
    assert back.vertices[3].tolist() == [0, 1, 0.125]
    if extra:
        assert back.extra["quality"].tolist() == [0.5] * 4
    fast = ply_mod._read_simple_ascii(path)
    assert (fast is not None) == (not faces[0].startswith("4"))


def _outcome(read, path):
    """What a reader makes of a file: its arrays, or the error it names."""
    try:
        got = read(path)
    except DatasetError as exc:
        return ("error", str(exc))
    return {k: (None if v is None else np.asarray(v) if not isinstance(v, dict) else
                {i: np.asarray(a) for i, a in v.items()})
            for k, v in vars(got).items()}


def _same(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        return a == b
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, dict):
            assert x.keys() == y.keys() and all(np.array_equal(x[i], y[i]) and
                                                x[i].dtype == y[i].dtype for i in x), k
        elif isinstance(x, np.ndarray):
            assert np.array_equal(x, y) and x.dtype == y.dtype, k
        else:
            assert x == y, k
    return True


_BODIES = [
    ["0 0 0 1", "1 0 0 1", "1 1 0 2", "0 1 0.125 65535"],  # the common layout
    ["0\t0 0 1", "1 0  0 1", " 1 1 0 2", "0 1 0.125 0 "],  # other whitespace
    ["0 0 0 1", "", "1 0 0 1", "1 1 0 2", "0 1 0.125 0"],  # a blank line
    ["0 0 0 1.0", "1 0 0 1", "1 1 0 2", "0 1 0.125 0"],  # a float in an integer column
    ["0 0 0 70000", "1 0 0 1", "1 1 0 2", "0 1 0.125 0"],  # beyond ushort
    ["0 0 0 -1", "1 0 0 1", "1 1 0 2", "0 1 0.125 0"],  # below ushort
    ["0 0 nan 1", "1 0 0 1", "1 1 0 2", "0 1 1e39 0"],  # not finite
    ["0 0 0 1", "1 0 0 1", "1 1 0 2", "0 1 1e39 0"],  # beyond float32 (pandas reads it)
    ["0 0 0 1", "1 0 0 1", "1 1 0 2"],  # one line short
]


@pytest.mark.parametrize("body", _BODIES)
@pytest.mark.parametrize("faces", [["3 0 1 2", "3 0 2 3"], [], ["3 0 1 2", "3 0 2 3", "3 1 2 3"],
                                   ["3 0 1 2", "3 0 2"], ["3 0 1 2", "4 0 1 2 3"]])
def test_ply_pandas_path_reads_what_loadtxt_reads(tmp_path, monkeypatch, body, faces):
    """Where pandas' reader takes a labels PLY, the result is numpy.loadtxt's; where it
    declines, loadtxt (or plyfile) reads or refuses the file as before."""
    from rio3d.dataset import ply as ply_mod

    path = tmp_path / "p.ply"  # the header says four vertices whatever the body holds
    path.write_text(_ascii_ply(body, faces).replace(f"element vertex {len(body)}",
                                                    "element vertex 4"))
    fast = _outcome(read_labels_ply, path)
    monkeypatch.setattr(ply_mod, "parse_rows", lambda *a, **k: None)
    assert _same(fast, _outcome(read_labels_ply, path))


def test_ply_pandas_path_on_a_written_scan(tmp_path, monkeypatch):
    from rio3d.dataset import ply as ply_mod

    n = 3000
    rng = np.random.default_rng(3)
    lm = LabelledMesh(rng.normal(0, 4, (n, 3)).astype(np.float32),
                      rng.integers(0, 256, (n, 3)).astype(np.uint8),
                      rng.integers(0, n, (2 * n, 3)), rng.integers(0, 65536, n),
                      rng.integers(0, 65536, n), rng.integers(0, 41, n),
                      rng.integers(0, 14, n), rng.integers(0, 28, n))
    write_labels_ply(tmp_path / "l.ply", lm)
    taken = []
    real = ply_mod.parse_rows
    monkeypatch.setattr(ply_mod, "parse_rows",
                        lambda *a, **k: taken.append(real(*a, **k)) or taken[-1])
    fast = _outcome(read_labels_ply, tmp_path / "l.ply")
    assert len(taken) == 2 and all(t is not None for t in taken)  # pandas read it all
    monkeypatch.setattr(ply_mod, "parse_rows", lambda *a, **k: None)
    assert _same(fast, _outcome(read_labels_ply, tmp_path / "l.ply"))


@pytest.mark.parametrize("text", [
    "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nf 1 2 3\nf -3 -2 -1\n",
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1  0 0\nv 1 1 0\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3 \n",
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1.0 2 3\n", "v 0 0 0\nv 1 0 0\nv 1 1 nan\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 1 1\nf 1 2 3\n", "v 0 0 0 0.5\nv 1 0 0 0.5\nv 1 1 0 1\n",
])
def test_obj_pandas_path_reads_what_loadtxt_reads(tmp_path, monkeypatch, text):
    from rio3d.dataset import obj as obj_mod

    path = tmp_path / "m.obj"
    path.write_text(text)
    fast = _outcome(read_obj, path)
    monkeypatch.setattr(obj_mod, "parse_rows", lambda *a, **k: None)
    assert _same(fast, _outcome(read_obj, path))


def test_ply_bad_values_name_the_file(tmp_path):
    path = tmp_path / "b.ply"
    path.write_text(_ascii_ply(["0 0 0 1", "1 0 0 x"], []))
    with pytest.raises(DatasetError) as ei:
        read_labels_ply(path)
    assert ei.value.path == path


def test_ply_truncated(tmp_path):
    lm = LabelledMesh(np.zeros((50, 3), np.float32), np.zeros((50, 3), np.uint8),
                      np.zeros((0, 3), int), *(np.zeros(50, int) for _ in range(5)))
    write_labels_ply(tmp_path / "l.ply", lm)
    data = (tmp_path / "l.ply").read_bytes()
    (tmp_path / "t.ply").write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError) as ei:
        read_labels_ply(tmp_path / "t.ply")
    assert ei.value.path == tmp_path / "t.ply"


def test_semseg_roundtrip_axes_convention(tmp_path):
    axes = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # columns: x axis = (0, 1, 0)
    s = SemSeg("scan", [SegGroup(3, 3, "chair", [1, 2], OrientedBox(np.ones(3), np.array(
        [1.0, 2, 3]), axes), {"partId": 3})], {"sceneId": "x"})
    write_semseg(tmp_path / "s.json", s)
    import json

    raw = json.loads((tmp_path / "s.json").read_text())
    # normalizedAxes holds the first axis first
    assert raw["segGroups"][0]["obb"]["normalizedAxes"][:3] == [0.0, 1.0, 0.0]
    back = read_semseg(tmp_path / "s.json")
    np.testing.assert_allclose(back.groups[0].obb.axes, axes)
    assert back.groups[0].extra == {"partId": 3} and back.extra == {"sceneId": "x"}
    assert back.label_of(3) == "chair"


def test_obb_from_points_is_gravity_aligned():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, size=(500, 3)) * [2.0, 0.5, 0.3]
    box = OrientedBox.from_points(pts)
    np.testing.assert_allclose(box.axes[:, 2], [0, 0, 1])
    np.testing.assert_allclose(sorted(box.axes_lengths), [0.6, 1.0, 4.0], atol=0.05)


def _info():
    K = np.eye(4)
    K[0, 0], K[0, 2], K[1, 1], K[1, 2] = 176.594, 114.613, 240.808, 85.7915
    Kc = np.eye(4)
    Kc[0, 0], Kc[0, 2], Kc[1, 1], Kc[1, 2] = 756.832, 492.889, 756.026, 270.419
    return SequenceInfo(960, 540, 224, 172, 1000.0, Kc, K, num_frames=2,
                        extra={"m_versionNumber": "4"})


def _write_seq(folder):
    rng = np.random.default_rng(0)
    frames = []
    for i in range(2):
        color = rng.integers(0, 256, (540, 960, 3)).astype(np.uint8)
        depth = rng.uniform(0.5, 4, (172, 224)).astype(np.float32)
        depth[0, 0] = 0
        pose = np.eye(4)
        pose[:3, 3] = [i, 2, 3]
        write_frame(folder, i, color, depth, pose)
        frames.append((color, depth, pose))
    write_info(folder, _info())
    return frames


@pytest.mark.parametrize("zipped", [False, True])
def test_sequence_roundtrip_folder_and_zip(tmp_path, zipped):
    scan = tmp_path / "scan"
    frames = _write_seq(scan / "sequence")
    if zipped:
        zip_sequence(scan / "sequence", scan / "sequence.zip")
        import shutil

        shutil.rmtree(scan / "sequence")
    with Sequence.open(scan) as seq:
        assert seq.frame_ids == [0, 1]
        assert seq.info.depth_width == 224 and seq.info.extra == {"m_versionNumber": "4"}
        np.testing.assert_allclose(seq.info.depth_K()[0, 0], 176.594)
        for i, (_color, depth, pose) in enumerate(frames):
            d = seq.depth(i)
            assert d.dtype == np.float32 and d.shape == (172, 224)
            assert np.abs(d - depth).max() <= 0.0005 + 1e-6  # millimetre quantisation
            assert d[0, 0] == 0
            np.testing.assert_allclose(seq.pose(i), pose)
            assert seq.color(i).shape == (540, 960, 3)


def test_pgm_is_standard_big_endian_and_pillow_reads_it(tmp_path):
    d = np.array([[1, 256], [65535, 0]], np.uint16)
    data = encode_pgm16(d)
    assert data.startswith(b"P5\n2 2\n65535\n")
    assert data[-8:] == b"\x00\x01\x01\x00\xff\xff\x00\x00"
    with Image.open(io.BytesIO(data)) as im:
        np.testing.assert_array_equal(np.asarray(im).astype(np.uint16), d)
    np.testing.assert_array_equal(decode_pgm16(data, tmp_path), d)
    with pytest.raises(DatasetError, match="truncated"):
        decode_pgm16(data[:-3], tmp_path / "x.pgm")


def test_truncated_zip(tmp_path):
    scan = tmp_path / "scan"
    _write_seq(scan / "sequence")
    zip_sequence(scan / "sequence", tmp_path / "full.zip")
    import shutil

    shutil.rmtree(scan / "sequence")
    data = (tmp_path / "full.zip").read_bytes()
    (scan / "sequence.zip").write_bytes(data[: len(data) // 3])
    with pytest.raises(DatasetError) as ei, Sequence.open(scan) as seq:
        seq.depth(1)
    assert "sequence.zip" in str(ei.value)


def test_scan_lazy_loading(toy):
    scan = Scan(toy.root / toy.ref)
    assert "mesh" not in scan.__dict__
    assert len(scan.mesh.vertices) == len(scan.labels.vertices) == 40
    assert scan.instance_labels()[1] == "chair"
    np.testing.assert_allclose(scan.instance_centre(1), toy.centres[1], atol=1e-5)
    with pytest.raises(DatasetError, match="no labelled vertex"):
        scan.instance_centre(99)
