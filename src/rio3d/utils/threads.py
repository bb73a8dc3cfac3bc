"""How many threads the numerical libraries use (``--threads N``).

PyTorch is told directly; Open3D and the BLAS behind numpy read ``OMP_NUM_THREADS`` (and
their own variables) when their runtime starts, so the variables are set too, and the
processes a command spawns inherit them. Call :func:`set_threads` before the work starts:
the command line does so before it imports Open3D. Worker processes share the cores out
(:func:`worker_threads`) unless a count was chosen. The pipeline's results do not depend on
the thread count (seeded streams, deterministic reductions), which a test checks.

OpenBLAS's matrix products differ in their last bits between thread counts, and between
row counts of the same rows: a product whose result must not depend on the thread count
runs in blocks of fixed rows, each on one BLAS thread (:func:`one_blas_thread`), spread over
:func:`thread_pool` (:func:`fixed_block_matmul`).
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator

import numpy as np

_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def set_threads(n: int | None) -> None:
    """Use at most ``n`` threads in PyTorch, Open3D and BLAS (None leaves the defaults)."""
    if n is None:
        return
    if n < 1:
        from rio3d.errors import UsageError

        raise UsageError(f"the number of threads must be at least 1, not {n}")
    for var in _VARIABLES:
        os.environ[var] = str(n)
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        return
    torch.set_num_threads(n)


def worker_threads(workers: int) -> int | None:
    """Threads for each of ``workers`` processes that share this machine: its cores divided
    among them (at least 1), or None where the thread count was chosen already
    (``OMP_NUM_THREADS`` set, as :func:`set_threads` does), which the workers inherit."""
    if os.environ.get("OMP_NUM_THREADS"):
        return None
    return max(1, _cores() // max(1, workers))


@contextlib.contextmanager
def kept_thread_variables() -> Iterator[None]:
    """The thread-count variables (``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``,
    ``OPENBLAS_NUM_THREADS``) as they were before the block, whatever it set."""
    saved = {var: os.environ.get(var) for var in _VARIABLES}
    try:
        yield
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


@contextlib.contextmanager
def worker_environment(workers: int) -> Iterator[None]:
    """The environment of :func:`set_threads` with :func:`worker_threads` threads while the
    block runs (processes spawned inside it inherit it), and the previous one after."""
    n = worker_threads(workers)
    with kept_thread_variables():
        if n is not None:
            os.environ.update(dict.fromkeys(_VARIABLES, str(n)))
        yield


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def query_workers(points: int, least: int = 4096) -> int:
    """Threads for a KD-tree query of ``points`` points (``workers`` of scipy's
    ``cKDTree.query``, whose results do not depend on it): the thread count of
    :func:`set_threads` (``OMP_NUM_THREADS``; every core where unset) for a query of at
    least ``least`` points, else 1 (a thread costs more than it saves on a small one)."""
    return 1 if points < least else thread_count()


def thread_count() -> int:
    """The thread count of :func:`set_threads` (``OMP_NUM_THREADS``; every core where
    unset)."""
    try:
        n = int(os.environ.get("OMP_NUM_THREADS", "0"))
    except ValueError:
        n = 0
    return n if n > 0 else _cores()


_POOLS: dict = {}


def thread_pool(n: int):
    """A ``concurrent.futures.ThreadPoolExecutor`` of ``n`` threads kept for the process
    (made on first use), for work that releases the GIL (numpy copies, KD-tree queries):
    starting threads for each call costs as much as a small piece of work. Work run on it
    must not wait on the pool itself (a pool of busy threads would never free one)."""
    if n not in _POOLS:
        from concurrent.futures import ThreadPoolExecutor

        _POOLS[n] = ThreadPoolExecutor(n, thread_name_prefix="rio3d")
    return _POOLS[n]


def tree_query(tree, points, **kwargs):
    """``tree.query(points, **kwargs)`` on the threads of :func:`query_workers` (the same
    result on any number), for a :class:`rio3d.geometry.nearest.NearestTree` or a scipy
    ``cKDTree``. The points are split into one contiguous part per thread, each queried on
    one thread of :func:`thread_pool` (both trees answer a call on the calling thread;
    scipy's own ``workers`` starts new threads on every call, and the pose stage makes
    thousands)."""
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    one = {"workers": 1} if isinstance(tree, cKDTree) else {}
    n = query_workers(len(p))
    if n == 1:
        return tree.query(p, **one, **kwargs)
    step = -(-len(p) // n)
    parts = list(thread_pool(n).map(lambda a: tree.query(p[a:a + step], **one, **kwargs),
                              range(0, len(p), step)))
    return tuple(np.concatenate([part[i] for part in parts]) for i in range(len(parts[0])))


_BLAS = {"depth": 0, "limiter": None, "controller": None}
_BLAS_LOCK = threading.Lock()


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """numpy's BLAS on one thread while the block runs (``threadpoolctl``), and as it was
    after. The limit is the process's: blocks nested or entered from several threads at once
    share one limit, lifted when the last of them ends. It covers the BLAS libraries loaded
    when it is first used (numpy's is loaded with numpy; a controller costs milliseconds to
    make, so it is made once)."""
    with _BLAS_LOCK:
        if _BLAS["depth"] == 0:
            if _BLAS["controller"] is None:
                from threadpoolctl import ThreadpoolController

                _BLAS["controller"] = ThreadpoolController()
            _BLAS["limiter"] = _BLAS["controller"].limit(limits=1, user_api="blas")
        _BLAS["depth"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS["depth"] -= 1
            if _BLAS["depth"] == 0:
                _BLAS["limiter"].restore_original_limits()
                _BLAS["limiter"] = None


def fixed_block_matmul(a: np.ndarray, b: np.ndarray, block: int = 256) -> np.ndarray:
    """``a @ b`` with the same bits for any number of threads: rows of ``a`` in blocks of
    ``block`` (fixed, so that no block's rows depend on the thread count), each product on
    one BLAS thread, the blocks spread over the threads of :func:`query_workers`."""
    a, b = np.asarray(a), np.asarray(b)
    out = np.empty((len(a), b.shape[1]), np.result_type(a, b))
    starts = range(0, len(a), block)

    def work(s: int) -> None:
        np.matmul(a[s:s + block], b, out=out[s:s + block])

    # threads pay off only where each has work (a product of a million multiplications)
    big = len(a) * b.shape[0] * b.shape[1] >= 1 << 20
    n = min(thread_count(), len(starts)) if big else 1
    with one_blas_thread():
        if n <= 1:
            for s in starts:
                work(s)
        else:
            list(thread_pool(n).map(work, starts))
    return out
