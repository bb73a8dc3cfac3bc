"""Wavefront OBJ meshes (``mesh.refined.v2.obj``).

Written here rather than taken from Open3D or trimesh because both may reorder or duplicate
vertices (to split texture seams), and the 3RScan labels PLY is aligned with the OBJ's vertex
order: vertex ``i`` of the OBJ is vertex ``i`` of the PLY. This reader keeps the order, reads
vertex colours (``v x y z r g b``) and texture coordinates, triangulates polygons as fans and
accepts an OBJ without faces (a point cloud).
"""

from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rio3d.errors import DatasetError
from rio3d.utils.io import atomic_open
from rio3d.utils.text import format_rows, parse_rows

_AFTER_SLASH = re.compile(r"/\S*")


@dataclass
class Mesh:
    """A triangle mesh or, with no faces, a point cloud.

    Attributes:
        vertices: ``(N, 3)`` float64 positions in metres.
        faces: ``(F, 3)`` int64 vertex indices (0-based); ``(0, 3)`` for a point cloud.
        colors: ``(N, 3)`` uint8 vertex colours, or None.
        uvs: ``(T, 2)`` texture coordinates, or None.
        face_uvs: ``(F, 3)`` indices into ``uvs``, or None.
        material_library: the ``mtllib`` file name, or None.
        material: the ``usemtl`` name, or None.
    """

    vertices: np.ndarray
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    colors: np.ndarray | None = None
    uvs: np.ndarray | None = None
    face_uvs: np.ndarray | None = None
    material_library: str | None = None
    material: str | None = None

    @property
    def is_point_cloud(self) -> bool:
        return len(self.faces) == 0


def _floats(lines: list[str], path: Path, what: str) -> np.ndarray:
    """Parse the numeric part of same-shaped lines into a 2-D array."""
    if not lines:
        return np.zeros((0, 0))
    ncol = len(lines[0].split())
    try:
        flat = np.array(" ".join(lines).split(), dtype=np.float64)
    except ValueError as exc:
        raise DatasetError(path, f"{what}: {exc}") from None
    if flat.size != ncol * len(lines):
        rows = [ln.split() for ln in lines]
        bad = next(i for i, r in enumerate(rows) if len(r) != ncol)
        raise DatasetError(path, f"{what} {bad + 1} has {len(rows[bad])} numbers, "
                                 f"expected {ncol}")
    _check_finite(flat, path, what)
    return flat.reshape(len(lines), ncol)


def _check_finite(values: np.ndarray, path: Path, what: str) -> None:
    if not np.all(np.isfinite(values)):
        raise DatasetError(path, f"{what}: not finite")


def _face_indices(tokens: list[str], slot: int) -> list[int]:
    out = []
    for t in tokens:
        parts = t.split("/")
        if slot < len(parts) and parts[slot]:
            out.append(int(parts[slot]))
        else:
            out.append(0)
    return out


def _resolve(idx: np.ndarray, n: int, path: Path, what: str) -> np.ndarray:
    idx = np.where(idx < 0, idx + n + 1, idx) - 1
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise DatasetError(path, f"{what} index out of range (1..{n})")
    return idx.astype(np.int64)


def read_obj(path: str | Path) -> Mesh:
    """Read an OBJ file, keeping the vertex order.

    The common layout (a run of ``v`` lines and a run of ``f a b c`` lines, no texture
    coordinates) is parsed in blocks by numpy; any other file line by line. Both give the
    same mesh.

    Raises:
        DatasetError: the file is missing, has no vertices, or is malformed.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DatasetError(path, "file not found") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror}") from None
    blocks = _blocks(data)
    if blocks is None:
        return _read_lines(path, data.decode("utf-8", errors="replace"))
    v, f, mtllib, usemtl = blocks
    _check_finite(v, path, "vertex")  # (the line parser checks as it parses)
    vertices, colors = _vertex_columns(path, v)
    faces = _resolve(f, len(vertices), path, "face vertex") if len(f) else \
        np.zeros((0, 3), np.int64)
    return Mesh(vertices, faces, colors, None, None, mtllib, usemtl)


_MAX_OTHER_LINES = 10_000
"""The block parser hands a file with more lines than this that are neither ``v`` nor
``f`` lines to the line parser."""


def _blocks(data: bytes) -> tuple[np.ndarray, np.ndarray, str | None, str | None] | None:
    """``(vertex rows, 1-based triangle rows, mtllib, usemtl)`` of an OBJ whose ``v`` lines
    and ``f`` lines each form one run, whose faces are triangles of plain vertex indices and
    which has no texture coordinates; None for any other file (or any doubt), which the line
    parser then reads and, where malformed, names the problem of."""
    buf = np.frombuffer(data, np.uint8)
    if len(buf) < 2:
        return None
    newline = np.flatnonzero(buf == 10)
    starts = np.r_[0, newline + 1]
    starts = starts[starts < len(buf)]
    ends = np.r_[newline, len(buf)][:len(starts)]
    first, second = buf[starts], buf[np.minimum(starts + 1, len(buf) - 1)]
    space = second == 32
    is_v = (first == ord("v")) & space
    is_f = (first == ord("f")) & space
    other = np.flatnonzero(~(is_v | is_f))
    if len(other) > _MAX_OTHER_LINES:
        return None
    mtllib = usemtl = None
    for i in other:
        ln = data[starts[i]:ends[i]].decode("utf-8", errors="replace")
        if ln.startswith("vt "):
            return None
        if ln.startswith("mtllib "):
            mtllib = ln[7:].strip()
        elif ln.startswith("usemtl "):
            usemtl = ln[7:].strip()
    rows = []
    for kind, mask in (("v", is_v), ("f", is_f)):
        lines = np.flatnonzero(mask)
        if len(lines) == 0:
            rows.append(None)
            continue
        if lines[-1] - lines[0] + 1 != len(lines):
            return None  # not one run
        block = data[starts[lines[0]] + 2:ends[lines[-1]]].replace(b"\n" + kind.encode() + b" ",
                                                                   b"\n")
        if kind == "f" and b"/" in block:
            return None
        table = _table(block, kind)
        if table is None:
            return None
        if len(table) != len(lines) or (kind == "f" and table.shape[1] != 3):
            return None
        rows.append(table)
    if rows[0] is None:
        return None
    faces = rows[1] if rows[1] is not None else np.zeros((0, 3), np.int64)
    return rows[0], faces, mtllib, usemtl


def _table(block: bytes, kind: str) -> np.ndarray | None:
    """The rows of a block of ``v`` lines (floats, as many columns as its first line) or
    ``f`` lines (three integers), their keywords removed: by pandas' C reader
    (:func:`~rio3d.utils.text.parse_rows`), else by ``numpy.loadtxt`` (the same values);
    None where neither takes it."""
    first = block[:block.find(b"\n")] if b"\n" in block else block
    width = len(first.split()) if kind == "v" else 3
    columns = parse_rows(block, ("f" if kind == "v" else "i") * width)
    if columns is not None:
        return np.stack(columns, axis=1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return np.loadtxt(io.BytesIO(block), dtype=np.float64 if kind == "v"
                              else np.int64, comments=None, ndmin=2)
    except (ValueError, OverflowError):
        return None


def _vertex_columns(path: Path, v: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Positions and (uint8) colours of the rows of ``v`` lines."""
    if v.shape[1] not in (3, 4, 6, 7):
        raise DatasetError(path, f"vertex lines have {v.shape[1]} numbers, expected 3 or 6")
    vertices = v[:, :3].copy()
    colors = None
    if v.shape[1] >= 6:
        c = v[:, -3:]
        scale = 255.0 if c.max(initial=0) <= 1.0 else 1.0
        colors = np.clip(np.rint(c * scale), 0, 255).astype(np.uint8)
    return vertices, colors


def _read_lines(path: Path, text: str) -> Mesh:
    """The line parser: any OBJ the block parser does not take."""
    vlines: list[str] = []
    vtlines: list[str] = []
    flines: list[str] = []
    mtllib = usemtl = None
    for ln in text.splitlines():
        if ln.startswith("v "):
            vlines.append(ln[2:])
        elif ln.startswith("f "):
            flines.append(ln[2:])
        elif ln.startswith("vt "):
            vtlines.append(ln[3:])
        elif ln.startswith("mtllib "):
            mtllib = ln[7:].strip()
        elif ln.startswith("usemtl "):
            usemtl = ln[7:].strip()
    if not vlines:
        raise DatasetError(path, "no vertices ('v' lines): not an OBJ mesh")
    vertices, colors = _vertex_columns(path, _floats(vlines, path, "vertex"))
    uvs = _floats(vtlines, path, "texture coordinate")[:, :2] if vtlines else None
    n = len(vertices)
    faces = np.zeros((0, 3), np.int64)
    face_uvs = None
    if flines:
        try:
            if all(len(f.split()) == 3 for f in flines):
                joined = " ".join(flines)
                vi = np.array(_AFTER_SLASH.sub("", joined).split(), dtype=np.int64).reshape(-1, 3)
                faces = _resolve(vi, n, path, "face vertex")
                if uvs is not None and "/" in flines[0]:
                    ti = np.array([_face_indices(f.split(), 1) for f in flines], np.int64)
                    if np.all(ti != 0):
                        face_uvs = _resolve(ti, len(uvs), path, "face texture")
            else:
                tris = []
                for f in flines:
                    idx = [int(t.split("/")[0]) for t in f.split()]
                    if len(idx) < 3:
                        raise DatasetError(path, f"a face has {len(idx)} vertices")
                    tris.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
                faces = _resolve(np.array(tris, np.int64).reshape(-1, 3), n, path, "face vertex")
        except ValueError as exc:
            raise DatasetError(path, f"malformed face line: {exc}") from None
    return Mesh(vertices, faces, colors, uvs, face_uvs, mtllib, usemtl)


def write_obj(path: str | Path, mesh: Mesh) -> None:
    """Write a mesh as OBJ (vertex colours as ``v x y z r g b`` in [0, 1]), atomically."""
    path = Path(path)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    parts: list[str] = []
    if mesh.material_library:
        parts.append(f"mtllib {mesh.material_library}\n")
    if mesh.colors is not None:
        c = np.asarray(mesh.colors, dtype=np.float64) / 255.0
        rows = np.concatenate([v, c], axis=1)
        parts.append(format_rows("v %.6f %.6f %.6f %.6f %.6f %.6f", rows))
    else:
        parts.append(format_rows("v %.6f %.6f %.6f", v))
    has_uv = mesh.uvs is not None and mesh.face_uvs is not None
    if has_uv:
        parts.append(format_rows("vt %.6f %.6f", np.asarray(mesh.uvs)))
    if mesh.material:
        parts.append(f"usemtl {mesh.material}\n")
    f = np.asarray(mesh.faces, dtype=np.int64) + 1
    if len(f):
        if has_uv:
            ft = np.asarray(mesh.face_uvs, dtype=np.int64) + 1
            parts.append(format_rows("f %d/%d %d/%d %d/%d", np.stack([f, ft], axis=2)
                                     .reshape(-1, 6)))
        else:
            parts.append(format_rows("f %d %d %d", f))
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("".join(parts))
