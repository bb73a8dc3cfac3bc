"""Thread-count independence of the numerical helpers in rio3d.utils.threads."""

import numpy as np
import pytest
from threadpoolctl import ThreadpoolController, threadpool_info

from rio3d.utils.threads import fixed_block_matmul, one_blas_thread


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


@pytest.mark.parametrize("shape", [(1000, 32, 3000), (7, 5, 9), (0, 4, 6), (300, 1, 2)])
def test_fixed_block_matmul_same_bits_for_any_thread_count(monkeypatch, shape):
    """Our threads (OMP_NUM_THREADS) and BLAS's own (as a process left them) change
    nothing, bit for bit; the product is numpy's within float32 rounding."""
    n, k, m = shape
    rng = np.random.default_rng(0)
    a = rng.standard_normal((n, k)).astype(np.float32)
    b = rng.standard_normal((m, k)).astype(np.float32).T  # a transposed view, as matching has
    outs = []
    ctl = ThreadpoolController()
    for threads in (1, 2, 3):
        monkeypatch.setenv("OMP_NUM_THREADS", str(threads))
        with ctl.limit(limits=threads, user_api="blas"):
            outs.append(fixed_block_matmul(a, b))
    for o in outs[1:]:
        assert o.dtype == np.float32 and np.array_equal(o, outs[0])
    np.testing.assert_allclose(outs[0], a @ b, rtol=1e-5, atol=1e-4)


def test_one_blas_thread_nests_and_restores():
    before = _blas_threads()
    with one_blas_thread():
        assert set(_blas_threads()) <= {1}
        with one_blas_thread():
            assert set(_blas_threads()) <= {1}
        assert set(_blas_threads()) <= {1}  # the outer block still holds the limit
    assert _blas_threads() == before


def test_one_blas_thread_restores_after_an_error():
    before = _blas_threads()
    with pytest.raises(ValueError), one_blas_thread():
        raise ValueError("boom")
    assert _blas_threads() == before
