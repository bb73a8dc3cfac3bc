"""Plain-text tables: the rows of an array formatted the way ``numpy.savetxt`` writes them,
in a few large formatting passes instead of one call per row; and parsed back by pandas'
C reader, a few times faster than ``numpy.loadtxt`` for the same values."""

from __future__ import annotations

import csv
import functools
import io
import warnings

import numpy as np


def format_rows(row_format: str, table: np.ndarray, chunk: int = 65536) -> str:
    """``row_format % tuple(row)`` for every row of ``table``, each followed by a newline.

    The text is the same as ``numpy.savetxt(f, table, fmt=row_format)`` writes (the values
    are formatted as Python floats and ints, as savetxt formats numpy's), several times
    faster for the hundreds of thousands of rows of a scan's mesh.

    Args:
        row_format: a %-format for one row, with one conversion per column.
        table: (N, C) values (a 1-D array is one column).
        chunk: rows formatted per pass (bounds the size of the argument tuple).
    """
    t = np.asarray(table)
    if t.ndim == 1:
        t = t[:, None]
    line = row_format + "\n"
    parts = []
    for i in range(0, len(t), chunk):
        block = t[i:i + chunk]
        parts.append((line * len(block)) % tuple(block.ravel().tolist()))
    return "".join(parts)


_INT64_MAX = np.iinfo(np.int64).max


@functools.cache
def _exact_floats() -> dict[str, str]:
    """pandas' option for correctly rounded floats: its default from version 3 on (where
    the option is deprecated), ``round_trip`` before."""
    import pandas as pd

    return {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}


def parse_rows(block: bytes, kinds: str, rows: int | None = None) -> list[np.ndarray] | None:
    """The columns of a block of numbers separated by single spaces, one row per line (as
    :func:`format_rows` writes them), or None where the block is anything else, for the
    caller to read another way (``numpy.loadtxt`` takes any whitespace).

    Parsed by pandas' C reader (the pipeline has it already: Open3D imports it), a few
    times faster than ``numpy.loadtxt``; where it takes a block, its values are those
    ``numpy.loadtxt`` reads, to the bit (floats correctly rounded, as Python's ``float``).

    Args:
        block: the text; blank lines are skipped, as ``numpy.loadtxt`` skips them. (Any
            other whitespace, such as a tab, a leading or trailing space or two spaces in a
            row, gives None: one space as the separator is twice as fast as any whitespace.)
        kinds: one letter per column: ``f`` a float (float64), ``i`` an integer (int64).
        rows: how many rows there must be (None: any number, at least one).

    Returns:
        one array per column, or None for a block with another number of columns or rows
        on any line, a value that is not a plain number of its column's kind (an integer
        column takes no ``1.0``), ``nan``, quotes, or an integer beyond int64. (Where it
        returns None, ``numpy.loadtxt`` may still read the block, or refuse it.)
    """
    if not kinds or not block.strip():
        return None
    import pandas as pd

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            frame = pd.read_csv(io.BytesIO(block), sep=" ", header=None, index_col=False,
                                engine="c", na_filter=False, comment=None,
                                quoting=csv.QUOTE_NONE,
                                dtype={c: np.float64 for c, k in enumerate(kinds) if k == "f"},
                                **_exact_floats())
    except (ValueError, OverflowError, TypeError, IndexError, KeyError):
        return None  # (pandas' parser errors are ValueErrors)
    if frame.shape[1] != len(kinds) or (rows is not None and len(frame) != rows):
        return None
    columns = []
    for c, k in enumerate(kinds):
        col = frame[c].to_numpy()
        if k == "i":  # inferred: an integer column of "1.0" comes out float and is refused
            if col.dtype.kind not in "iu" or (col.dtype.kind == "u" and len(col)
                                              and int(col.max()) > _INT64_MAX):
                return None
            col = col.astype(np.int64)
        elif col.dtype != np.float64:
            return None
        columns.append(np.ascontiguousarray(col))
    return columns
