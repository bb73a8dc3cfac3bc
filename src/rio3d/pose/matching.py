"""Nearest-neighbour matching in descriptor space."""

from __future__ import annotations

import numpy as np


def pairwise_sq_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared L2 distances ``(len(a), len(b))`` (float32, via one matrix product)."""
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    d = (a * a).sum(1)[:, None] + (b * b).sum(1)[None] - 2 * a @ b.T
    return np.maximum(d, 0.0)


def match_features(source: np.ndarray, target: np.ndarray, k: int = 1, mutual: bool = False,
                   chunk: int = 1024) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each source feature's ``k`` nearest target features.

    Args:
        source, target: ``(N, D)`` and ``(M, D)`` features.
        k: neighbours per source feature.
        mutual: keep only pairs where the source feature is also the target's nearest.

    Returns:
        ``(source index, target index, distance)`` arrays of the matches, sorted by source
        index then by distance.
    """
    n, m = len(source), len(target)
    if n == 0 or m == 0:
        e = np.zeros(0, np.int64)
        return e, e, np.zeros(0, np.float32)
    k = min(k, m)
    src_idx, tgt_idx, dist = [], [], []
    best_src_of_tgt = np.full(m, -1, np.int64)
    best_d_of_tgt = np.full(m, np.inf, np.float32)
    for s in range(0, n, chunk):
        d = pairwise_sq_distances(source[s:s + chunk], target)
        nn = np.argpartition(d, k - 1, axis=1)[:, :k] if k < m else np.tile(np.arange(m),
                                                                            (len(d), 1))
        dd = np.take_along_axis(d, nn, axis=1)
        order = np.argsort(dd, axis=1, kind="stable")
        nn = np.take_along_axis(nn, order, axis=1)
        dd = np.take_along_axis(dd, order, axis=1)
        src_idx.append(np.repeat(np.arange(s, s + len(d)), k))
        tgt_idx.append(nn.ravel())
        dist.append(np.sqrt(dd.ravel()))
        if mutual:
            col_best = d.argmin(axis=0)
            col_d = d[col_best, np.arange(m)]
            better = col_d < best_d_of_tgt
            best_d_of_tgt[better] = col_d[better]
            best_src_of_tgt[better] = col_best[better] + s
    si, ti, di = np.concatenate(src_idx), np.concatenate(tgt_idx), np.concatenate(dist)
    if mutual:
        keep = best_src_of_tgt[ti] == si
        si, ti, di = si[keep], ti[keep], di[keep]
    return si, ti, di.astype(np.float32)
