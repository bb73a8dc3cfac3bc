"""Nearest-neighbour queries of many points, by pykdtree.

The pipeline asks millions of nearest-neighbour questions of each scan pair: the volumes ask
every voxel of their band for the nearest surface sample, ICP and the verifier ask every
moved point for its nearest scan point, the change masks label every rescan point. pykdtree
builds its tree in about a quarter of the time of scipy's ``cKDTree`` and answers in about
half (a room's 1.875 cm band, 1.35 million voxels against 0.77 million samples, on one
core: 1.2 to 1.4 s against 3.1 s). Both search exactly, in float64, and give the same
distances; where two points lie exactly as near, either may be named.

A call is answered on the calling thread, as scipy's with ``workers=1``:
:func:`rio3d.utils.threads.tree_query` spreads a large query over the pipeline's threads in
parts, and the volumes query each slab on a thread of their own. pykdtree would otherwise
spread every call over OpenMP threads of its own, and on 2 cores those collide with the
pipeline's threads and with other processes: ICP's queries of a few hundred points took
three to four times as long as scipy's while another job ran. So its OpenMP runtime is
started with one thread (it reads ``OMP_NUM_THREADS`` once, when pykdtree is first
imported, which :func:`_kdtree` does). Every query point is answered alone, so the result
does not depend on the thread count. pykdtree has no radius search:
:meth:`NearestTree.query_ball_point` builds a scipy tree of the same points on first use.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from rio3d.utils.threads import kept_thread_variables

NEAREST_IMPLEMENTATION = "pykdtree"
"""What answers the pipeline's nearest-neighbour queries; part of the key of every file of
the feature store (:mod:`rio3d.descriptors.store`), since where two points lie exactly as
near another search may name the other."""

@functools.cache
def _kdtree():
    """pykdtree's ``KDTree`` class, imported (the first time) with its OpenMP runtime held
    to one thread (the module's docstring says why); ``OMP_NUM_THREADS`` is as it was
    after."""
    with kept_thread_variables():
        os.environ["OMP_NUM_THREADS"] = "1"
        from pykdtree.kdtree import KDTree
    return KDTree


class NearestTree:
    """A KD-tree of points ``(N, D)`` for k-nearest queries, answered as scipy's
    ``cKDTree.query`` answers them: distances, and indices, with ``inf`` and ``N`` where
    fewer than ``k`` points lie within the bound.

    Attributes:
        data: the points, ``(N, D)`` float64.
        n: their number.
    """

    def __init__(self, points: np.ndarray, leafsize: int = 16) -> None:
        p = np.asarray(points, dtype=np.float64)
        self.data = np.ascontiguousarray(p.reshape(len(p), -1) if p.ndim != 2 else p)
        self.n = len(self.data)
        if self.n == 0:
            raise ValueError("a KD-tree needs at least one point")
        self._tree = _kdtree()(self.data, leafsize=leafsize)
        self._ball = None

    def __len__(self) -> int:
        return self.n

    def query(self, points: np.ndarray, k: int = 1,
              distance_upper_bound: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points to each of ``points (M, D)`` within
        ``distance_upper_bound``: distances ``(M,)`` (``(M, k)`` for ``k > 1``) and int64
        indices, nearest first."""
        if k < 1:
            raise ValueError(f"k must be at least 1, not {k}")
        q = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(
            -1, self.data.shape[1]))
        if len(q) == 0:
            shape = (0,) if k == 1 else (0, k)
            return np.zeros(shape), np.zeros(shape, np.int64)
        bound = float(distance_upper_bound) if np.isfinite(distance_upper_bound) else None
        d, j = self._tree.query(q, k=k, distance_upper_bound=bound)
        j = j.astype(np.int64)
        missing = j >= self.n  # (beyond the bound, or fewer than k points)
        if missing.any():
            j[missing] = self.n
            d[missing] = np.inf
        return d, j

    def query_ball_point(self, points: np.ndarray, r: float, **kwargs):
        """scipy's ``cKDTree.query_ball_point`` of the same points (a scipy tree of them is
        built on the first call and kept)."""
        if self._ball is None:
            from scipy.spatial import cKDTree

            self._ball = cKDTree(self.data)
        return self._ball.query_ball_point(points, r, **kwargs)
