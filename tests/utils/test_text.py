"""format_rows writes what numpy.savetxt and per-row formatting write; parse_rows reads
back what numpy.loadtxt reads, or declines."""

import io

import numpy as np
import pytest

from rio3d.utils.text import format_rows, parse_rows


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


def test_parse_rows_reads_what_loadtxt_reads():
    rng = np.random.default_rng(2)
    x = np.c_[rng.normal(0, 3, 2000), 10 ** rng.uniform(-30, 30, 2000),
              rng.uniform(-1e-4, 1e-4, 2000)]
    for fmt in ("%.6f %.6f %.6f", "%.17g %.17g %.17g", "%.3e %r %.9f"):
        text = ("\n".join(fmt % (a, b, c) for a, b, c in x.tolist()) + "\n").encode()
        want = np.loadtxt(io.BytesIO(text), comments=None)
        got = parse_rows(text, "fff", rows=len(x))
        assert got is not None
        for c in range(3):
            assert got[c].dtype == np.float64
            np.testing.assert_array_equal(got[c], want[:, c])  # to the bit
    ints = np.c_[rng.integers(-(2 ** 62), 2 ** 62, 500), rng.integers(0, 3, 500)]
    text = format_rows("%d %d", ints).encode()
    got = parse_rows(text, "ii")
    assert [c.dtype for c in got] == [np.int64, np.int64]
    np.testing.assert_array_equal(np.stack(got, axis=1), ints)
    # a float column takes integers; blank lines are skipped, as loadtxt skips them
    got = parse_rows(b"1 2.5\n\n3 -4e-2\r\n", "ff")
    np.testing.assert_array_equal(np.stack(got, axis=1), [[1, 2.5], [3, -0.04]])


@pytest.mark.parametrize(("text", "kinds"), [
    (b"", "f"), (b"\n\n", "f"), (b"1 2 3\n", ""),
    (b"1 2 3\n4 5\n", "fff"), (b"1 2 3\n4 5 6 7\n", "fff"), (b"1 2 3 # c\n", "fff"),
    (b"1\t2 3\n", "fff"), (b"1  2 3\n", "fff"), (b" 1 2 3\n", "fff"), (b"1 2 3 \n", "fff"),
    (b"nan 2 3\n", "fff"), (b"1 x 3\n", "fff"), (b'1 "2" 3\n', "fff"), (b"0x10 1 2\n", "fff"),
    (b"1.0 2 3\n", "iii"), (b"1 2 3.5\n", "iii"), (b"1e3 2 3\n", "iii"),
    (b"99999999999999999999 1 2\n", "iii"), (b"18446744073709551615 1 2\n", "iii"),
])
def test_parse_rows_declines_anything_else(text, kinds):
    assert parse_rows(text, kinds) is None


def test_parse_rows_counts_rows():
    assert parse_rows(b"1\n2\n", "i", rows=3) is None
    assert parse_rows(b"1\n2\n", "i", rows=2)[0].tolist() == [1, 2]
