"""One way to run independent jobs in parallel, with a progress bar.

:func:`parallel_map` applies a picklable function to every job and yields the results as they
finish. With one worker it runs in this process, in order; with more it uses a pool of
spawned processes (the same on every platform, and safe with Open3D and torch). The pool is
one *executor*; another one (a Ray cluster, for example) plugs in through the ``executor``
argument: any callable ``(function, jobs) -> iterable of results``.

Every caller makes each job's result depend on the job alone (its own seeded random stream),
so the results do not depend on the number of workers or on their order of completion.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from rio3d.utils.o3d import install_lazy_open3d_ml

Executor = Callable[[Callable[[Any], Any], Sequence[Any]], Iterable[Any]]


def _init_worker() -> None:
    install_lazy_open3d_ml()


def process_pool(workers: int) -> Executor:
    """An executor over ``workers`` spawned processes (results in order of completion).

    The workers share the cores out: each is started with the thread count of
    :func:`~rio3d.utils.threads.worker_threads` in its environment (PyTorch, Open3D and BLAS
    read it as they start). Two workers of two threads each on two cores make every
    parallel section wait for a thread the other worker holds (a per-patch learned
    descriptor of the demo took 101 s a pair that way, 69 s with one thread each). A thread
    count chosen by the caller (``--threads``, or ``OMP_NUM_THREADS`` already set) is
    inherited as it is."""

    def run(fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[Any]:
        import multiprocessing as mp

        from rio3d.utils.threads import worker_environment

        n = min(workers, len(jobs))
        with worker_environment(n):  # the workers are spawned here, with this environment
            pool = mp.get_context("spawn").Pool(n, initializer=_init_worker)
        with pool:
            yield from pool.imap_unordered(fn, jobs)

    return run


def serial(fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[Any]:
    """The executor that runs every job here, in order."""
    for job in jobs:
        yield fn(job)


def parallel_map(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int = 1, *,
                 progress: bool = False, desc: str | None = None, unit: str = "job",
                 total: int | None = None, initial: int = 0,
                 executor: Executor | None = None) -> Iterator[Any]:
    """Yield ``fn(job)`` for every job, as each finishes.

    Args:
        fn: a module-level function (it is pickled for the workers).
        jobs: its arguments, one per call.
        workers: processes; 1 (or a single job) runs here, in order.
        progress: show a tqdm bar (with an ETA) that advances with each result.
        desc, unit, total, initial: the bar's label, unit, length (default: the jobs) and
            starting count (jobs finished earlier, for a resumed run).
        executor: run the jobs with this instead (see the module docstring).
    """
    from tqdm import tqdm

    jobs = list(jobs)
    if executor is None:
        executor = serial if workers <= 1 or len(jobs) <= 1 else process_pool(workers)
    with tqdm(total=len(jobs) + initial if total is None else total, initial=initial,
              desc=desc, unit=unit, disable=not progress) as bar:
        if not jobs:
            return
        for result in executor(fn, jobs):
            bar.update(1)
            yield result
