"""format_rows writes what numpy.savetxt and per-row formatting write."""

import io

import numpy as np

from rio3d.utils.text import format_rows


def test_same_text_as_savetxt():
    rng = np.random.default_rng(0)
    table = np.c_[rng.normal(0, 3, (1000, 3)).astype(np.float32).astype(np.float64),
                  rng.integers(0, 65535, (1000, 8)).astype(np.float64)]
    table[0, :3] = [-0.0, 1e-7, -2.5e-7]
    fmt = "%.6f %.6f %.6f" + " %d" * 8
    buf = io.BytesIO()
    np.savetxt(buf, table, fmt=fmt)
    assert format_rows(fmt, table, chunk=333).encode("ascii") == buf.getvalue()
    faces = rng.integers(0, 10**6, (500, 3))
    buf = io.BytesIO()
    np.savetxt(buf, faces, fmt="3 %d %d %d")
    assert format_rows("3 %d %d %d", faces).encode("ascii") == buf.getvalue()


def test_same_text_as_row_by_row_and_empty():
    rows = np.random.default_rng(1).random((77, 6))
    want = "".join("v %.6f %.6f %.6f %.6f %.6f %.6f\n" % tuple(r) for r in rows)
    assert format_rows("v %.6f %.6f %.6f %.6f %.6f %.6f", rows) == want
    assert format_rows("%d", np.zeros(0)) == ""
    assert format_rows("%d", np.arange(3)) == "0\n1\n2\n"
