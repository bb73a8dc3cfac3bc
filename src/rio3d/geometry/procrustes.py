"""Weighted Kabsch / Umeyama alignment of corresponding point sets."""

from __future__ import annotations

import numpy as np


def kabsch(
    source: np.ndarray,
    target: np.ndarray,
    weights: np.ndarray | None = None,
    *,
    allow_reflection: bool = False,
    estimate_scale: bool = False,
) -> np.ndarray:
    """Least-squares rigid (or similarity) transform mapping ``source`` onto ``target``.

    Minimises ``sum_i w_i |s R p_i + t - q_i|^2`` by the SVD of the weighted cross-covariance
    (Kabsch 1976, Umeyama 1991). Leading batch dimensions are supported: ``source`` and
    ``target`` are ``(..., N, 3)``, ``weights`` ``(..., N)``.

    Args:
        source: points ``p_i``.
        target: corresponding points ``q_i``.
        weights: non-negative weights (uniform when omitted). A batch whose weights sum to
            zero yields the identity.
        allow_reflection: when False (the default) the result is a proper rotation even when
            the best orthogonal fit is a reflection (degenerate or noisy input).
        estimate_scale: also estimate a uniform scale ``s`` (Umeyama).

    Returns:
        ``(..., 4, 4)`` transforms; the upper-left block is ``s R``.
    """
    P = np.asarray(source, dtype=np.float64)
    Q = np.asarray(target, dtype=np.float64)
    if P.shape != Q.shape or P.shape[-1] != 3:
        raise ValueError(f"source and target must be (..., N, 3) of one shape, got {P.shape} "
                         f"and {Q.shape}")
    if weights is None:
        w = np.ones(P.shape[:-1])
    else:
        w = np.broadcast_to(np.asarray(weights, dtype=np.float64), P.shape[:-1])
        if np.any(w < 0):
            raise ValueError("weights must be non-negative")
    wsum = w.sum(axis=-1, keepdims=True)
    safe = np.where(wsum > 0, wsum, 1.0)
    wn = w / safe
    mu_p = np.einsum("...n,...nd->...d", wn, P)
    mu_q = np.einsum("...n,...nd->...d", wn, Q)
    Pc = P - mu_p[..., None, :]
    Qc = Q - mu_q[..., None, :]
    H = np.einsum("...n,...ni,...nj->...ij", wn, Pc, Qc)  # cross-covariance
    U, S, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, -1, -2)
    d = np.sign(np.linalg.det(V @ np.swapaxes(U, -1, -2)))
    d = np.where(d == 0, 1.0, d)
    D = np.zeros(H.shape)
    D[..., 0, 0] = 1.0
    D[..., 1, 1] = 1.0
    D[..., 2, 2] = 1.0 if allow_reflection else d
    R = V @ D @ np.swapaxes(U, -1, -2)
    if estimate_scale:
        var_p = np.einsum("...n,...nd->...", wn, Pc * Pc)
        trace_sd = np.einsum("...i,...ii->...", S, D)
        s = np.where(var_p > 0, trace_sd / np.where(var_p > 0, var_p, 1.0), 1.0)
    else:
        s = np.ones(H.shape[:-2])
    sR = s[..., None, None] * R
    t = mu_q - np.einsum("...ij,...j->...i", sR, mu_p)
    T = np.zeros((*H.shape[:-2], 4, 4))
    T[..., :3, :3] = sR
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    empty = (wsum[..., 0] <= 0)
    if np.any(empty):
        T[empty] = np.eye(4)
    return T


def yaw_kabsch(P: np.ndarray, Q: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Least-squares rotation about +z and translation mapping ``P`` onto ``Q`` (weighted,
    batched ``(..., N, 3)``): the 4-DoF Kabsch of gravity-aligned scans."""
    if w is None:
        w = np.ones(P.shape[:-1])
    wn = w / np.maximum(w.sum(-1, keepdims=True), 1e-12)
    mp = np.einsum("...n,...nd->...d", wn, P)
    mq = np.einsum("...n,...nd->...d", wn, Q)
    a = P[..., :2] - mp[..., None, :2]
    b = Q[..., :2] - mq[..., None, :2]
    s = np.einsum("...n,...n->...", wn, a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])
    c = np.einsum("...n,...n->...", wn, a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1])
    th = np.arctan2(s, c)
    T = np.zeros((*th.shape, 4, 4))
    T[..., 0, 0] = np.cos(th)
    T[..., 0, 1] = -np.sin(th)
    T[..., 1, 0] = np.sin(th)
    T[..., 1, 1] = np.cos(th)
    T[..., 2, 2] = 1.0
    T[..., 3, 3] = 1.0
    T[..., :3, 3] = mq - np.einsum("...ij,...j->...i", T[..., :3, :3], mp)
    return T
