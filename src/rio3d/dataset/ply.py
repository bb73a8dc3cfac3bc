"""``labels.instances.annotated.v2.ply``: the scan mesh with per-vertex labels.

Read with ``plyfile`` (ASCII or binary, any extra properties kept), except for the common
ASCII layout of vertices with scalar properties and triangle faces, which numpy's C text
parser reads about 50 times faster than plyfile's line-by-line ASCII reader (4 s for a
room); written as ASCII with the exact property order and types of 3RScan::

    float x, float y, float z, uchar red, uchar green, uchar blue,
    ushort objectId, ushort globalId, uchar NYU40, uchar Eigen13, uchar RIO27
    face: list uchar int vertex_indices
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyParseError

from rio3d.errors import DatasetError
from rio3d.utils.io import atomic_open
from rio3d.utils.text import format_rows, parse_rows

LABEL_PROPERTIES: tuple[tuple[str, str], ...] = (
    ("x", "f4"), ("y", "f4"), ("z", "f4"),
    ("red", "u1"), ("green", "u1"), ("blue", "u1"),
    ("objectId", "u2"), ("globalId", "u2"),
    ("NYU40", "u1"), ("Eigen13", "u1"), ("RIO27", "u1"),
)
"""Vertex properties of the labels PLY, in file order, with their numpy types."""


@dataclass
class LabelledMesh:
    """The labels PLY: vertices, colours, faces and per-vertex label ids.

    Attributes:
        vertices: ``(N, 3)`` float32.
        colors: ``(N, 3)`` uint8.
        faces: ``(F, 3)`` int64 (``(0, 3)`` for a point cloud).
        object_id: ``(N,)`` instance id of each vertex (0 = unlabelled).
        global_id, nyu40, eigen13, rio27: ``(N,)`` class ids.
        extra: any further vertex properties found in the file, by name.
        properties: the vertex property names of the file.
    """

    vertices: np.ndarray
    colors: np.ndarray
    faces: np.ndarray
    object_id: np.ndarray
    global_id: np.ndarray
    nyu40: np.ndarray
    eigen13: np.ndarray
    rio27: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    properties: tuple[str, ...] = tuple(n for n, _ in LABEL_PROPERTIES)
    """The vertex property names as found in the file, in file order."""

    def instance_ids(self) -> np.ndarray:
        """The sorted labelled instance ids (0 excluded)."""
        ids = np.unique(self.object_id)
        return ids[ids != 0]

    def instance_mask(self, instance: int) -> np.ndarray:
        """Which vertices belong to an instance."""
        return self.object_id == instance

    def instance_points(self, instance: int) -> np.ndarray:
        """The vertices of one instance, ``(M, 3)`` float64 (empty when it has none)."""
        return self.vertices[self.object_id == instance].astype(np.float64)


_FIELD_OF = {"objectId": "object_id", "globalId": "global_id", "NYU40": "nyu40",
             "Eigen13": "eigen13", "RIO27": "rio27"}


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def _read_simple_ascii(path: Path) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Vertices (a structured array) and triangles of an ASCII PLY whose only elements are
    ``vertex`` (scalar properties) and optionally ``face`` (one list property, all
    triangles); None for any other file, which then goes through plyfile (and its error
    messages)."""
    import io

    with open(path, "rb") as fh:
        if fh.readline().strip() != b"ply":
            return None
        elements: list[tuple[str, int, list[tuple[str, ...]]]] = []
        ascii_ = False
        for _ in range(1000):
            line = fh.readline()
            if not line:
                return None
            words = line.decode("ascii", "replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "end_header":
                break
            if words[0] == "format":
                ascii_ = words[1:2] == ["ascii"]
            elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
                elements.append((words[1], int(words[2]), []))
            elif words[0] == "property" and elements:
                elements[-1][2].append(tuple(words[1:]))
            else:
                return None
        else:
            return None
        body = fh.read()
    if not ascii_ or not elements or elements[0][0] != "vertex":
        return None
    (_, nv, vprops), rest = elements[0], elements[1:]
    if any(len(p) != 2 or p[0] not in _PLY_TYPES for p in vprops):
        return None
    if rest and (len(rest) > 1 or rest[0][0] != "face" or len(rest[0][2]) != 1
                 or rest[0][2][0][:1] != ("list",)):
        return None
    dtype = np.dtype([(name, _PLY_TYPES[t]) for t, name in vprops])
    fast = _parse_body(body, dtype, nv, rest[0][1] if rest else 0)
    if fast is not None:
        return fast
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            vert = np.loadtxt(io.BytesIO(body), dtype=dtype, max_rows=nv, ndmin=1,
                              comments=None)
            faces = None
            if rest and rest[0][1]:
                nf = rest[0][1]
                tri = np.loadtxt(io.BytesIO(body), dtype=np.int64, skiprows=nv, max_rows=nf,
                                 ndmin=2, comments=None)
                if tri.shape != (nf, 4) or np.any(tri[:, 0] != 3):
                    return None
                faces = tri[:, 1:]
    except (ValueError, OverflowError, TypeError):
        return None
    if len(vert) != nv:
        return None
    return vert, faces


def _parse_body(body: bytes, dtype: np.dtype, nv: int, nf: int
                ) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The vertex records and triangles of an ASCII PLY's body by pandas' C reader
    (:func:`~rio3d.utils.text.parse_rows`): the same values as ``numpy.loadtxt`` reads
    into ``dtype``, or None where the body is not exactly ``nv`` vertex lines and ``nf``
    triangle lines (blank lines, a value out of its type's range, anything else), for
    ``numpy.loadtxt`` to read or refuse."""
    if nv == 0:
        return None
    buf = np.frombuffer(body, np.uint8)
    newline = np.flatnonzero(buf == 10)
    if len(newline) < nv:
        return None
    split = int(newline[nv - 1]) + 1  # the first nv lines hold the vertices
    kinds = "".join("f" if dtype[k].kind == "f" else "i" for k in range(len(dtype)))
    columns = parse_rows(body[:split], kinds, rows=nv)
    if columns is None:
        return None
    vert = np.empty(nv, dtype)
    for name, col in zip(dtype.names, columns, strict=True):
        want = dtype[name]
        if want.kind in "iu":
            info = np.iinfo(want)
            if len(col) and (col.min() < info.min or col.max() > info.max):
                return None
        with np.errstate(over="ignore"):  # a float beyond float32 is inf, refused later
            vert[name] = col
    faces = None
    if nf:
        tri = parse_rows(body[split:], "iiii", rows=nf)
        if tri is None or np.any(tri[0] != 3):
            return None
        faces = np.stack(tri[1:], axis=1)
    elif body[split:].strip():
        return None  # (loadtxt would not read past the vertices either: let it decide)
    return vert, faces


def read_labels_ply(path: str | Path) -> LabelledMesh:
    """Read a labels PLY (every vertex property kept).

    Raises:
        DatasetError: missing file, truncated or malformed PLY, missing x/y/z or objectId.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "file not found")
    try:
        fast = _read_simple_ascii(path)
    except (OSError, MemoryError) as exc:
        raise DatasetError(path, f"unreadable: {exc}") from None
    if fast is not None:
        return _labelled_mesh(path, *fast)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # numpy's "no data" on empty rows
            ply = PlyData.read(str(path))
    except PlyParseError as exc:
        raise DatasetError(path, f"malformed PLY: {exc}") from None
    except (ValueError, IndexError, TypeError, EOFError, UnicodeDecodeError, OSError,
            MemoryError, KeyError, AttributeError, OverflowError) as exc:
        raise DatasetError(path, f"malformed or truncated PLY: {type(exc).__name__}: "
                                 f"{str(exc)[:200]}") from None
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise DatasetError(path, "no 'vertex' element")
    faces = None
    if "face" in names and len(ply["face"].data):
        fdata = ply["face"].data
        key = "vertex_indices" if "vertex_indices" in fdata.dtype.names else fdata.dtype.names[0]
        lists = fdata[key]
        try:
            faces = np.stack(lists).astype(np.int64)
        except ValueError:  # polygons of different sizes
            faces = None
        if faces is None or faces.ndim != 2 or faces.shape[1] > 3:  # fanned into triangles
            tris = [(f[0], f[k], f[k + 1]) for f in lists for k in range(1, len(f) - 1)]
            faces = np.asarray(tris, np.int64).reshape(-1, 3)
    return _labelled_mesh(path, ply["vertex"].data, faces)


def _labelled_mesh(path: Path, vert: np.ndarray, faces: np.ndarray | None) -> LabelledMesh:
    """Check and unpack the vertex records and faces of a labels PLY."""
    props = vert.dtype.names or ()
    for need in ("x", "y", "z", "objectId"):
        if need not in props:
            raise DatasetError(path, f"vertex property {need!r} missing (have {list(props)})")
    n = len(vert)
    xyz = np.stack([vert["x"], vert["y"], vert["z"]], axis=1).astype(np.float32)
    if not np.all(np.isfinite(xyz)):
        raise DatasetError(path, "vertex coordinates are not finite")
    if all(c in props for c in ("red", "green", "blue")):
        colors = np.stack([vert["red"], vert["green"], vert["blue"]], axis=1).astype(np.uint8)
    else:
        colors = np.full((n, 3), 128, np.uint8)
    labels = {}
    for name, attr in _FIELD_OF.items():
        labels[attr] = (np.asarray(vert[name]).astype(np.int64) if name in props
                        else np.zeros(n, np.int64))
    if faces is None:
        faces = np.zeros((0, 3), np.int64)
    else:
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise DatasetError(path, "faces are not triangles")
        if faces.size and (faces.min() < 0 or faces.max() >= n):
            raise DatasetError(path, f"face vertex index out of range (0..{n - 1})")
    extra = {p: np.asarray(vert[p]) for p in props
             if p not in ("x", "y", "z", "red", "green", "blue", *_FIELD_OF)}
    return LabelledMesh(xyz, colors, faces, extra=extra, properties=tuple(props), **labels)


def write_labels_ply(path: str | Path, mesh: LabelledMesh) -> None:
    """Write a labels PLY in 3RScan's ASCII layout, atomically.

    Written directly (:func:`rio3d.utils.text.format_rows`, a few formatting passes)
    rather than through plyfile, whose ASCII writer formats row by row and takes seconds for
    a room-sized mesh.
    """
    n = len(mesh.vertices)
    cols = [np.asarray(mesh.vertices, dtype=np.float32).astype(np.float64)]
    cols.append(np.asarray(mesh.colors, dtype=np.uint8).astype(np.float64))
    for name, attr in _FIELD_OF.items():
        vals = np.asarray(getattr(mesh, attr)).reshape(n)
        info = np.iinfo(dict(LABEL_PROPERTIES)[name])
        if vals.size and (vals.min() < info.min or vals.max() > info.max):
            raise ValueError(f"{name} values must fit {dict(LABEL_PROPERTIES)[name]}")
        cols.append(vals.astype(np.float64)[:, None])
    table = np.concatenate(cols, axis=1)
    faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    types = {"f4": "float", "u1": "uchar", "u2": "ushort"}
    header = ["ply", "format ascii 1.0", f"element vertex {n}"]
    header += [f"property {types[t]} {name}" for name, t in LABEL_PROPERTIES]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices",
               "end_header"]
    with atomic_open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        if n:
            f.write(format_rows("%.6f %.6f %.6f" + " %d" * 8, table).encode("ascii"))
        if len(faces):
            f.write(format_rows("3 %d %d %d", faces).encode("ascii"))
