"""Point-to-plane ICP, and the vertex normals of a triangle mesh it fits against.

The re-localizer refines each coarse object pose with it; the generator fits its ground truth
with it (the best rigid fit of the fused geometry, as a careful annotation would be).

Written here (numpy and a KD-tree) rather than taken from Open3D because Open3D's parallel
reductions make the result differ in the last digits from run to run; this one is
deterministic, so a benchmark gives byte-identical predictions for a seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from rio3d.errors import UsageError
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import axis_angle_matrix
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.utils.config import check_choice
from rio3d.utils.threads import tree_query

_DAMP = 1e-2
"""With ``pivot="centroid"``, each step's normal matrix gains this share of the mean of its
diagonal on the diagonal (Levenberg-Marquardt damping): a step along a nearly free motion
stays small, and a fit's end point is unchanged (a step vanishes where the residuals'
gradient does)."""


def icp_refine(source_points: np.ndarray, target_points: np.ndarray,
               target_normals: np.ndarray, init: np.ndarray, max_distance: float = 0.05,
               iterations: int = 30, tree: NearestTree | None = None,
               tolerance: float = 1e-6, pivot: Literal["origin", "centroid"] = "origin",
               hold: float = 0.0) -> tuple[np.ndarray, float]:
    """Point-to-plane ICP from ``init``.

    Each iteration pairs every moved source point with its nearest target point within
    ``max_distance`` and solves the linearised point-to-plane least squares for a small
    rotation and translation. It stops after ``iterations``, once a step moves less than
    ``tolerance``, or when fewer than 6 points are paired.

    ``pivot`` is the point the small rotation is taken about: ``origin`` (the frame's
    origin, the textbook form) or ``centroid`` (the paired source points' centroid). The
    two agree to first order. They part where the fit leaves a rotation nearly free (a
    vase, a bowl: any turn about its own axis fits as well). Taken about an origin metres
    away, such a turn comes with the translation that undoes it to first order only, so a
    step of a few tenths of a radian about the free axis throws the object tens of
    centimetres off, and the next iterations carry it away (on the development sets, vases
    ended metres from their start). About the centroid the free turn leaves the object
    where it is, and the step is damped (:data:`_DAMP`) so that noise along the free turn
    does not spin it either. ICP of objects in the re-localizer takes ``pivot`` from
    ``RelocalizerConfig.icp_pivot``; the scans' alignment and the generator's fits keep the
    origin.

    ``hold`` (with ``pivot="centroid"`` only; 0 is off) holds the pose to ``init`` along the
    motions the fit leaves free, in place of the step damping: each step minimises the
    point-to-plane residuals plus ``hold`` times the number of paired points times the
    squared motion from ``init`` (the turn, weighted by the paired points' mean squared
    distance from their centroid, and the centroid's shift). Along a motion the fit
    constrains, its pull dominates: the pose stops short of the fit's own end by a few times
    ``hold`` of its motion from ``init`` (about 1% at 0.003, for points spread evenly about
    their centroid). Along a free one (a vase's turn about its axis) the pose stays where
    ``init`` put it, where damping only slows its drift.

    Returns:
        ``(transform, fitness)``: fitness is the share of source points with a target point
        within ``max_distance`` at the end.
    """
    return icp_refine_many(source_points, target_points, target_normals, [init],
                           max_distance, iterations, tree, tolerance, pivot, hold)[0]


def icp_refine_many(source_points: np.ndarray, target_points: np.ndarray,
                    target_normals: np.ndarray, inits: Sequence[np.ndarray],
                    max_distance: float = 0.05, iterations: int = 30,
                    tree: NearestTree | None = None, tolerance: float = 1e-6,
                    pivot: Literal["origin", "centroid"] = "origin", hold: float = 0.0,
                    merge: float = 0.0) -> list[tuple[np.ndarray, float]]:
    """:func:`icp_refine` of the same points from each of several starting poses, with the
    same results: the poses still iterating share one nearest-neighbour query per
    iteration, which costs less than one query each.

    ``merge`` (metres; 0 is off): after each iteration, a pose that puts every source
    point within ``merge`` of where an earlier pose still iterating puts it stops, and ends
    where that one ends (with its fitness). Starts in one basin of the fit reach its end
    point together, so from there on they only repeat each other's work; the merged ones'
    results then differ from their own end points by about ``merge`` or less. Not with
    ``hold``, whose pull depends on each pose's own start.
    """
    check_icp_settings("icp_refine", pivot, hold)
    if merge < 0 or (merge > 0 and hold > 0):
        raise UsageError(f"icp_refine.merge must be >= 0, and 0 with a hold (got {merge})")
    P = np.asarray(source_points, dtype=np.float64)
    Q = np.asarray(target_points, dtype=np.float64)
    N = np.asarray(target_normals, dtype=np.float64)
    tree = tree or NearestTree(Q)
    Ts = [np.asarray(T, dtype=np.float64).copy() for T in inits]
    starts = [T.copy() for T in Ts]
    n = len(P)
    if n == 0 or not Ts:
        return [(T, 0.0) for T in Ts]
    active = list(range(len(Ts)))
    follows: dict[int, int] = {}  # a merged pose -> the pose it ends with
    if merge > 0:  # the source points' centroid and radius, for the merge's bound
        centre = P.mean(axis=0)
        reach = float(np.sqrt(((P - centre) ** 2).sum(axis=1).max()))
    for _ in range(iterations):
        if not active:
            break
        moved = [apply_transform(Ts[h], P) for h in active]
        d, j = tree_query(tree, np.concatenate(moved), distance_upper_bound=max_distance)
        going = []
        for slot, h in enumerate(active):
            ok = np.isfinite(d[slot * n:(slot + 1) * n])
            if ok.sum() < 6:
                continue
            jj = j[slot * n:(slot + 1) * n][ok]
            p, q, nn = moved[slot][ok], Q[jj], N[jj]
            r = np.einsum("ij,ij->i", p - q, nn)
            c = p.mean(axis=0) if pivot == "centroid" else np.zeros(3)
            arm = p - c
            J = _jacobian(arm, nn)
            A, b = J.T @ J, J.T @ r
            if hold > 0:
                S = hold * len(p) * np.r_[np.full(3, (arm ** 2).sum(axis=1).mean()), np.ones(3)]
                A = A + np.diag(S) + 1e-9 * np.eye(6)
                b = b + S * _motion_from(starts[h], Ts[h], P[ok].mean(axis=0))
            else:
                A = A + (1e-9 if pivot == "origin" else _DAMP * np.trace(A) / 6) * np.eye(6)
            x = -np.linalg.solve(A, b)
            w, t = x[:3], x[3:]
            ang = float(np.linalg.norm(w))
            R = axis_angle_matrix(w, ang) if ang > 0 else np.eye(3)
            dT = make_transform(R, t + c - R @ c)  # the turn about c, then the shift
            Ts[h] = dT @ Ts[h]
            if not (ang < tolerance and np.linalg.norm(t) < tolerance):
                going.append(h)
        active = _unmerged(going, Ts, centre, reach, merge, follows) if merge > 0 else going
    root = list(range(len(Ts)))
    for h in sorted(follows):  # a pose follows an earlier one, which may follow another
        root[h] = root[follows[h]]
        Ts[h] = Ts[root[h]].copy()
    lead = [h for h in range(len(Ts)) if root[h] == h]
    d, _ = tree_query(tree, np.concatenate([apply_transform(Ts[h], P) for h in lead]),
                      distance_upper_bound=max_distance)
    found = np.isfinite(d).reshape(len(lead), n).mean(axis=1)
    fitness = dict(zip(lead, found.tolist(), strict=True))
    return [(T, float(fitness[root[h]])) for h, T in enumerate(Ts)]


def _jacobian(arm: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """The point-to-plane rows ``[arm x n, n]`` (``(M, 6)``), each cross product term
    computed as ``np.cross`` does (so the same values), without its per-call overhead."""
    J = np.empty((len(arm), 6))
    a0, a1, a2 = arm[:, 0], arm[:, 1], arm[:, 2]
    n0, n1, n2 = normals[:, 0], normals[:, 1], normals[:, 2]
    J[:, 0] = a1 * n2 - a2 * n1
    J[:, 1] = a2 * n0 - a0 * n2
    J[:, 2] = a0 * n1 - a1 * n0
    J[:, 3:] = normals
    return J


def _unmerged(going: list[int], Ts: list[np.ndarray], c: np.ndarray, reach: float,
              merge: float, follows: dict[int, int]) -> list[int]:
    """The poses of ``going`` that still iterate: each that moves no source point by more
    than ``merge`` from an earlier one of them is recorded in ``follows`` (and so stops).
    The bound on the points' displacement is the shift of their centroid ``c`` plus the
    relative turn's angle times ``reach``, their largest distance from it."""
    if len(going) < 2:
        return going
    kept: list[int] = []
    for h in going:
        for g in kept:
            shift = np.linalg.norm((Ts[h][:3, :3] - Ts[g][:3, :3]) @ c + Ts[h][:3, 3]
                                   - Ts[g][:3, 3])
            cos = (np.trace(Ts[h][:3, :3] @ Ts[g][:3, :3].T) - 1) / 2
            if shift + reach * np.arccos(np.clip(cos, -1.0, 1.0)) <= merge:
                follows[h] = g
                break
        else:
            kept.append(h)
    return kept


def check_icp_settings(owner: str, pivot: str, hold: float, names: tuple[str, str] =
                       ("pivot", "hold")) -> None:
    """Refuse an unknown pivot, a hold below 0, and a hold without the centroid pivot
    (:class:`~rio3d.errors.UsageError`, naming ``owner`` and the settings' ``names``)."""
    check_choice(owner, names[0], pivot, ("origin", "centroid"))
    if hold < 0 or (hold > 0 and pivot != "centroid"):
        raise UsageError(f"{owner}.{names[1]} must be >= 0, and needs {names[0]} 'centroid' "
                         f"(got {hold}, {pivot!r})")


def _motion_from(start: np.ndarray, T: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The motion from pose ``start`` to pose ``T`` as ICP's step vector: the rotation
    vector of the turn, and the shift of ``point`` (source coordinates)."""
    turn = Rotation.from_matrix(T[:3, :3] @ start[:3, :3].T).as_rotvec()
    return np.r_[turn, T[:3, :3] @ point + T[:3, 3] - (start[:3, :3] @ point + start[:3, 3])]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit per-vertex normals of a triangle mesh: the area-weighted sum of the normals of the
    faces around each vertex (zero for a vertex in no face)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = corner_sums(f, fn, len(v))
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def corner_sums(faces: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Per vertex, the sum of ``values`` (one row per face) over the faces it is a corner of:
    ``(n, values.shape[1])``. The additions run in the order of adding each face's value to
    its first corners, then its second, then its third, so the sums are those of that loop
    of ``np.add.at`` to the last bit."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    idx = f.T.reshape(-1)  # every first corner, then every second, then every third
    w = np.asarray(values, dtype=np.float64)
    return np.stack([np.bincount(idx, np.tile(w[:, c], 3), minlength=n)
                     for c in range(w.shape[1])], axis=1)
