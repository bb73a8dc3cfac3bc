"""The RGB-D sequence of a scan, from ``sequence/`` or straight from ``sequence.zip``.

Per frame ``frame-000000.color.jpg`` (colour), ``frame-000000.depth.pgm`` (16-bit binary PGM,
big-endian, millimetres; 0 = invalid) and ``frame-000000.pose.txt`` (row-major camera-to-world
in the scan's own coordinates, OpenCV camera axes). ``_info.txt`` holds sizes and intrinsics.

As in 3RScan, the images are stored as the sensor delivered them, turned by 90 degrees (the
device was held sideways); the intrinsics and poses describe the stored images, so nothing
needs to be rotated for fusion. Only a display would turn them upright.
"""

from __future__ import annotations

import io
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from rio3d.dataset.conventions import pose_from_text, pose_to_text
from rio3d.errors import DatasetError
from rio3d.utils.io import write_bytes_atomic, write_text_atomic

_FRAME = re.compile(r"frame-(\d+)\.(color\.jpg|color\.png|depth\.pgm|pose\.txt)$")


@dataclass
class SequenceInfo:
    """The content of ``_info.txt``.

    Intrinsics are 4x4 (row-major in the file): fx at [0, 0], cx at [0, 2], fy at [1, 1],
    cy at [1, 2].
    """

    color_width: int
    color_height: int
    depth_width: int
    depth_height: int
    depth_shift: float
    color_intrinsic: np.ndarray
    depth_intrinsic: np.ndarray
    color_extrinsic: np.ndarray = field(default_factory=lambda: np.eye(4))
    depth_extrinsic: np.ndarray = field(default_factory=lambda: np.eye(4))
    num_frames: int = 0
    extra: dict[str, str] = field(default_factory=dict)

    def depth_K(self) -> np.ndarray:
        """The 3x3 depth camera matrix."""
        return np.array(self.depth_intrinsic[:3, :3])

    def color_K(self) -> np.ndarray:
        """The 3x3 colour camera matrix."""
        return np.array(self.color_intrinsic[:3, :3])


_INFO_KEYS = {
    "m_colorWidth": "color_width", "m_colorHeight": "color_height",
    "m_depthWidth": "depth_width", "m_depthHeight": "depth_height",
    "m_depthShift": "depth_shift", "m_calibrationColorIntrinsic": "color_intrinsic",
    "m_calibrationColorExtrinsic": "color_extrinsic",
    "m_calibrationDepthIntrinsic": "depth_intrinsic",
    "m_calibrationDepthExtrinsic": "depth_extrinsic", "m_frames.size": "num_frames",
}


def parse_info(text: str, path: Path) -> SequenceInfo:
    """Parse ``_info.txt`` (``key = value`` lines)."""
    vals: dict[str, str] = {}
    extra: dict[str, str] = {}
    for ln in text.splitlines():
        if "=" not in ln:
            continue
        k, v = (s.strip() for s in ln.split("=", 1))
        if k in _INFO_KEYS:
            vals[_INFO_KEYS[k]] = v
        else:
            extra[k] = v
    for need in ("color_width", "color_height", "depth_width", "depth_height",
                 "color_intrinsic", "depth_intrinsic"):
        if need not in vals:
            key = next(k for k, a in _INFO_KEYS.items() if a == need)
            raise DatasetError(path, f"missing {key}")

    def mat(name: str) -> np.ndarray:
        if name not in vals:
            return np.eye(4)
        try:
            m = np.array([float(x) for x in vals[name].split()], dtype=np.float64)
        except ValueError:
            raise DatasetError(path, f"{name}: not numbers") from None
        if m.size != 16:
            raise DatasetError(path, f"{name}: expected 16 numbers, got {m.size}")
        return m.reshape(4, 4)

    def num(name: str, default: float | None = None) -> float:
        if name not in vals:
            return float(default)
        try:
            return float(vals[name])
        except ValueError:
            raise DatasetError(path, f"{name}: {vals[name]!r} is not a number") from None

    return SequenceInfo(
        color_width=int(num("color_width")), color_height=int(num("color_height")),
        depth_width=int(num("depth_width")), depth_height=int(num("depth_height")),
        depth_shift=num("depth_shift", 1000.0),
        color_intrinsic=mat("color_intrinsic"), depth_intrinsic=mat("depth_intrinsic"),
        color_extrinsic=mat("color_extrinsic"), depth_extrinsic=mat("depth_extrinsic"),
        num_frames=int(num("num_frames", 0)), extra=extra,
    )


def info_to_text(info: SequenceInfo) -> str:
    def m(a: np.ndarray) -> str:
        return " ".join(f"{x:.9g}" for x in np.asarray(a, dtype=np.float64).reshape(16))

    lines = [f"{k} = {v}" for k, v in info.extra.items()]
    lines += [
        f"m_colorWidth = {info.color_width}", f"m_colorHeight = {info.color_height}",
        f"m_depthWidth = {info.depth_width}", f"m_depthHeight = {info.depth_height}",
        f"m_depthShift = {info.depth_shift:g}",
        f"m_calibrationColorIntrinsic = {m(info.color_intrinsic)}",
        f"m_calibrationColorExtrinsic = {m(info.color_extrinsic)}",
        f"m_calibrationDepthIntrinsic = {m(info.depth_intrinsic)}",
        f"m_calibrationDepthExtrinsic = {m(info.depth_extrinsic)}",
        f"m_frames.size = {info.num_frames}",
    ]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# 16-bit PGM


def encode_pgm16(depth_mm: np.ndarray) -> bytes:
    """Encode a uint16 image as binary PGM (P5, maxval 65535, big-endian as the standard says)."""
    d = np.asarray(depth_mm)
    if d.ndim != 2:
        raise ValueError("depth must be a 2-D array")
    h, w = d.shape
    return f"P5\n{w} {h}\n65535\n".encode("ascii") + d.astype(">u2").tobytes()


def decode_pgm16(data: bytes, path: Path) -> np.ndarray:
    """Decode a binary PGM (8 or 16 bit) into a uint16 array."""
    tokens: list[bytes] = []
    pos = 0
    n = len(data)
    while len(tokens) < 4:
        while pos < n and data[pos:pos + 1].isspace():
            pos += 1
        if pos < n and data[pos:pos + 1] == b"#":
            while pos < n and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise DatasetError(path, "truncated PGM header")
        tokens.append(data[start:pos])
    pos += 1  # the single whitespace after maxval
    if tokens[0] != b"P5":
        raise DatasetError(path, f"not a binary PGM (magic {tokens[0][:8]!r})")
    try:
        w, h, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise DatasetError(path, "malformed PGM header") from None
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise DatasetError(path, f"bad PGM size {w}x{h} or maxval {maxval}")
    dtype = ">u2" if maxval > 255 else "u1"
    need = w * h * np.dtype(dtype).itemsize
    if n - pos < need:
        raise DatasetError(path, f"truncated PGM: {n - pos} of {need} pixel bytes")
    return np.frombuffer(data, dtype=dtype, count=w * h, offset=pos).reshape(h, w).astype(
        np.uint16)


# ---------------------------------------------------------------------------------------------
# reading


class Sequence:
    """Lazy access to the frames of a ``sequence/`` folder or a ``sequence.zip``.

    Example:
        >>> seq = Sequence.open(scan_dir)          # doctest: +SKIP
        >>> depth = seq.depth(0)                   # (172, 224) float32 metres, 0 = invalid
    """

    def __init__(self, source: Path, names: dict[str, str], zf: zipfile.ZipFile | None) -> None:
        self.source = source
        self._names = names  # relative name -> member or file path
        self._zip = zf
        info_key = "_info.txt"
        if info_key not in names:
            raise DatasetError(source, "no _info.txt in the sequence")
        self.info = parse_info(self._read(info_key).decode("utf-8", "replace"),
                               self._where(info_key))
        ids = set()
        for name in names:
            m = _FRAME.match(name)
            if m:
                ids.add(int(m.group(1)))
        self.frame_ids = sorted(ids)

    # construction ---------------------------------------------------------------------------
    @staticmethod
    def open(scan_dir: str | Path) -> Sequence:
        """Open the sequence of a scan folder: ``sequence/`` if present, else ``sequence.zip``."""
        scan_dir = Path(scan_dir)
        folder = scan_dir / "sequence"
        if folder.is_dir():
            names = {p.name: str(p) for p in folder.iterdir() if p.is_file()}
            return Sequence(folder, names, None)
        zpath = scan_dir / "sequence.zip"
        if zpath.is_file():
            try:
                zf = zipfile.ZipFile(zpath)
            except (zipfile.BadZipFile, OSError, EOFError) as exc:
                raise DatasetError(zpath, f"not a readable zip: {exc}") from None
            names = {}
            for member in zf.namelist():
                base = member.rsplit("/", 1)[-1]
                if base:
                    names[base] = member
            return Sequence(zpath, names, zf)
        raise DatasetError(scan_dir, "no sequence/ folder or sequence.zip")

    def close(self) -> None:
        if self._zip is not None:
            self._zip.close()

    def __enter__(self) -> Sequence:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return len(self.frame_ids)

    # raw access -----------------------------------------------------------------------------
    def _where(self, name: str) -> Path:
        return Path(self._names[name]) if self._zip is None else Path(f"{self.source}!{name}")

    def _read(self, name: str) -> bytes:
        if name not in self._names:
            raise DatasetError(self.source, f"{name} is missing")
        try:
            if self._zip is None:
                return Path(self._names[name]).read_bytes()
            return self._zip.read(self._names[name])
        except (zipfile.BadZipFile, OSError, EOFError, KeyError) as exc:
            raise DatasetError(self._where(name), f"cannot read: {exc}") from None
        except Exception as exc:  # zlib errors of a truncated archive
            raise DatasetError(self._where(name), f"corrupt zip member: {exc}") from None

    # frames ---------------------------------------------------------------------------------
    def pose(self, frame: int) -> np.ndarray:
        """Camera-to-world 4x4 pose of a frame, in the scan's coordinates."""
        name = f"frame-{frame:06d}.pose.txt"
        return pose_from_text(self._read(name).decode("utf-8", "replace"), path=self._where(name))

    def depth(self, frame: int) -> np.ndarray:
        """Depth in metres, float32 ``(depth_height, depth_width)``; 0 marks no measurement."""
        name = f"frame-{frame:06d}.depth.pgm"
        raw = decode_pgm16(self._read(name), self._where(name))
        return raw.astype(np.float32) / np.float32(self.info.depth_shift)

    def depth_raw(self, frame: int) -> np.ndarray:
        """Depth as stored (uint16, units of 1/depth_shift metres)."""
        name = f"frame-{frame:06d}.depth.pgm"
        return decode_pgm16(self._read(name), self._where(name))

    def color(self, frame: int) -> np.ndarray:
        """Colour image, uint8 ``(color_height, color_width, 3)``."""
        name = f"frame-{frame:06d}.color.jpg"
        if name not in self._names:
            name = f"frame-{frame:06d}.color.png"
        data = self._read(name)
        try:
            with Image.open(io.BytesIO(data)) as im:
                return np.asarray(im.convert("RGB"))
        except (UnidentifiedImageError, OSError, SyntaxError) as exc:
            raise DatasetError(self._where(name), f"unreadable image: {exc}") from None

    def poses(self) -> np.ndarray:
        """All camera poses, ``(F, 4, 4)``."""
        return np.stack([self.pose(i) for i in self.frame_ids]) if self.frame_ids else np.zeros(
            (0, 4, 4))


# ---------------------------------------------------------------------------------------------
# writing


def encode_jpeg(color: np.ndarray, quality: int = 90) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.asarray(color, dtype=np.uint8)).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def depth_to_mm(depth_m: np.ndarray, depth_shift: float = 1000.0) -> np.ndarray:
    """Metres to the stored integer units (rounded; invalid and out-of-range become 0)."""
    d = np.asarray(depth_m, dtype=np.float64) * depth_shift
    d = np.where(np.isfinite(d) & (d > 0) & (d < 65535.5), np.rint(d), 0)
    return d.astype(np.uint16)


def write_frame(folder: str | Path, frame: int, color: np.ndarray, depth_m: np.ndarray,
                pose: np.ndarray, depth_shift: float = 1000.0, jpeg_quality: int = 90) -> None:
    """Write one frame's colour, depth and pose files into a ``sequence/`` folder."""
    folder = Path(folder)
    write_bytes_atomic(folder / f"frame-{frame:06d}.color.jpg", encode_jpeg(color, jpeg_quality))
    write_bytes_atomic(folder / f"frame-{frame:06d}.depth.pgm",
                       encode_pgm16(depth_to_mm(depth_m, depth_shift)))
    write_text_atomic(folder / f"frame-{frame:06d}.pose.txt", pose_to_text(pose))


def write_info(folder: str | Path, info: SequenceInfo) -> None:
    write_text_atomic(Path(folder) / "_info.txt", info_to_text(info))


def zip_sequence(folder: str | Path, zip_path: str | Path) -> None:
    """Pack a ``sequence/`` folder into a zip (members at the archive root, sorted)."""
    folder = Path(folder)
    zip_path = Path(zip_path)
    tmp = zip_path.with_name(f".{zip_path.name}.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED) as zf:
        for p in sorted(folder.iterdir()):
            if p.is_file():
                zi = zipfile.ZipInfo(p.name, date_time=(2019, 1, 1, 0, 0, 0))
                zf.writestr(zi, p.read_bytes())
    tmp.replace(zip_path)
