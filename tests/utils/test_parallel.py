"""The one parallel-map helper: same results for any number of workers, any executor."""

import os

from rio3d.utils.parallel import parallel_map, serial


def square_and_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def thread_settings(_: int) -> tuple[str | None, int]:
    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


def test_serial_keeps_order_and_runs_here():
    out = list(parallel_map(square_and_pid, [3, 1, 2], workers=1))
    assert [r for r, _ in out] == [9, 1, 4]
    assert {p for _, p in out} == {os.getpid()}


def test_processes_give_the_same_results():
    out = list(parallel_map(square_and_pid, list(range(6)), workers=2))
    assert sorted(r for r, _ in out) == [x * x for x in range(6)]
    assert os.getpid() not in {p for _, p in out}


def test_a_custom_executor_plugs_in():
    seen = []

    def executor(fn, jobs):
        seen.append(len(jobs))
        return serial(fn, list(reversed(jobs)))

    out = list(parallel_map(square_and_pid, [1, 2, 3], workers=8, executor=executor))
    assert [r for r, _ in out] == [9, 4, 1] and seen == [3]


def test_no_jobs():
    assert list(parallel_map(square_and_pid, [], workers=2)) == []


def test_query_workers_follow_the_thread_setting(monkeypatch):
    from rio3d.utils.threads import query_workers

    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    assert query_workers(100_000) == 3
    assert query_workers(10) == 1  # a small query stays on one thread
    monkeypatch.setenv("OMP_NUM_THREADS", "not a number")
    assert query_workers(100_000) >= 1


def test_tree_query_is_the_trees_query(monkeypatch):
    """Split over the threads or not, the query gives the tree's own result."""
    import numpy as np
    from scipy.spatial import cKDTree

    from rio3d.utils.threads import tree_query

    rng = np.random.default_rng(0)
    tree = cKDTree(rng.random((500, 3)))
    for n in (5000, 4099, 10):  # split over 3 threads (unevenly), and on one
        q = rng.random((n, 3))
        for kw in ({"k": 2, "distance_upper_bound": 0.05}, {}):
            with monkeypatch.context() as m:
                m.setenv("OMP_NUM_THREADS", "3")
                got = tree_query(tree, q, **kw)
            want = tree.query(q, **kw)
            assert len(got) == len(want) == 2
            for g, w in zip(got, want, strict=True):
                assert g.shape == w.shape
                np.testing.assert_array_equal(g, w)


def test_workers_share_the_cores_out(monkeypatch):
    """Each of 2 spawned workers starts with the cores halved (at least 1) in PyTorch and in
    the environment, unless a count was chosen, which it inherits; this process's own
    environment is left as it was."""
    from rio3d.utils import threads

    def unset() -> None:  # every variable a thread count is read from (PyTorch reads
        # MKL_NUM_THREADS over OMP_NUM_THREADS: one left by the caller's shell would count)
        for var in threads._VARIABLES:
            monkeypatch.delenv(var, raising=False)

    unset()
    monkeypatch.setattr(threads, "_cores", lambda: 4)
    assert threads.worker_threads(2) == 2 and threads.worker_threads(8) == 1
    monkeypatch.undo()
    unset()
    want = max(1, threads._cores() // 2)
    out = list(parallel_map(thread_settings, [0, 1], workers=2))
    assert out == [(str(want), want)] * 2
    assert not any(var in os.environ for var in threads._VARIABLES)
    for var in threads._VARIABLES:  # a count chosen as set_threads(1) chooses it
        monkeypatch.setenv(var, "1")
    assert threads.worker_threads(2) is None
    assert list(parallel_map(thread_settings, [0, 1], workers=2)) == [("1", 1)] * 2
