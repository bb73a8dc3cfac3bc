"""Plain-text tables: the rows of an array formatted the way ``numpy.savetxt`` writes them,
in a few large formatting passes instead of one call per row."""

from __future__ import annotations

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
