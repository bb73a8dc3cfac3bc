"""Atomic file output: a crash or Ctrl-C never leaves a half-written file behind.

Everything is first written to a temporary sibling and then moved into place with
``os.replace``, which is atomic on POSIX and Windows file systems.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from rio3d.errors import DatasetError


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str, *, keep_unchanged: bool = False) -> None:
    """Write text to ``path`` atomically (UTF-8). With ``keep_unchanged``, a file that
    already holds exactly ``text`` is left as it is, modification time included, so that
    what is keyed on it (the benchmark's pair stamps read the dataset metadata's size and
    time) stays valid."""
    if keep_unchanged and _holds(Path(path), text):
        return
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def _holds(path: Path, text: str) -> bool:
    """Whether ``path`` is a file whose content is ``text`` (UTF-8)."""
    data = text.encode("utf-8")
    try:
        return path.stat().st_size == len(data) and path.read_bytes() == data
    except OSError:
        return False


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write bytes to ``path`` atomically."""
    with atomic_open(path, "wb") as f:
        f.write(data)


def write_json_atomic(path: str | Path, obj: Any, *, indent: int | None = 2,
                      keep_unchanged: bool = False) -> None:
    """Write ``obj`` as JSON to ``path`` atomically (``keep_unchanged``: as
    :func:`write_text_atomic`)."""
    write_text_atomic(path, json.dumps(obj, indent=indent) + "\n", keep_unchanged=keep_unchanged)


def remove_stale_temporaries(folder: str | Path) -> int:
    """Delete what :func:`atomic_open` and :func:`atomic_dir` leave in ``folder`` (not in its
    subfolders) when a process is killed mid-write: ``.NAME.*.tmp`` files and
    ``.NAME.*.partial`` folders. For a job that resumes in a folder nothing else writes to.
    Returns how many were removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    n = 0
    for p in folder.iterdir():
        if not p.name.startswith("."):
            continue
        if p.name.endswith(".tmp") and p.is_file():
            with contextlib.suppress(OSError):
                p.unlink()
                n += 1
        elif p.name.endswith(".partial") and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Build a folder under a temporary name; on success rename it to ``path``.

    An existing ``path`` is replaced only once the new folder is complete.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def load_json(path: str | Path) -> Any:
    """Read a JSON file, raising :class:`DatasetError` naming the file on any problem."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise DatasetError(path, "file not found") from None
    except IsADirectoryError:
        raise DatasetError(path, "is a folder, expected a JSON file") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror}") from None
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise DatasetError(path, "not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise DatasetError(path, f"malformed JSON at line {exc.lineno} column {exc.colno}: "
                                 f"{exc.msg}") from None
    except RecursionError:
        raise DatasetError(path, "malformed JSON: nested too deeply") from None


def read_json_or_none(path: str | Path) -> Any:
    """The decoded content of a JSON file, or None when it is missing, unreadable or
    malformed (for records a resumed job may find half-written or absent)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None


def file_signature(path: str | Path) -> list:
    """A file's name, size and modification time (None for both when it is missing): what a
    cache key records of an input file."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return [path.name, None, None]
    return [path.name, st.st_size, st.st_mtime_ns]
