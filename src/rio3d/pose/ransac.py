"""RANSAC for a rigid transform from putative correspondences, then Kabsch on the inliers.

Hypotheses are drawn and scored in vectorised batches from a seeded generator, so the same
seed gives the same pose whatever the number of threads. ``dof=4`` fits a rotation about the
vertical axis only (plus translation) from two-point samples: scans are gravity aligned and
most objects turn about the vertical.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rio3d.errors import UsageError
from rio3d.geometry.procrustes import kabsch, yaw_kabsch
from rio3d.geometry.transforms import apply_transform
from rio3d.utils.config import check_choice


@dataclass
class RansacConfig:
    """RANSAC settings.

    Attributes:
        threshold: inlier distance in metres.
        iterations: maximum number of hypotheses.
        batch: hypotheses scored at once.
        confidence: stop once this probability of having drawn an all-inlier sample is
            reached (given the best inlier ratio so far).
        min_iterations: draw at least this many hypotheses whatever the confidence says
            (0: none). The confidence is that of the best hypothesis so far: where false
            matches on look-alike surfaces make a wrong pose with many inliers, it is reached
            after the first batch, long before a sample of the object's few true matches
            is likely to have been drawn.
        local_refits: in each batch, the hypotheses with the most inliers (this many) are fitted
            again to their inliers before they are ranked, repeatedly while that gains inliers
            (local optimisation, Chum et al. 2003); 0: ranked as drawn. A sample of two true
            matches, a few centimetres off each, fits a pose a few degrees off, which keeps
            fewer inliers than the true pose has, and can rank below wrong poses that would
            otherwise never beat it.
        min_inliers: fewer inliers than this is a failure.
        dof: 6 (any rotation) or 4 (rotation about +z only).
        refine_iterations: re-estimations on the inlier set.
        edge_ratio: a sample is scored only if the distances between its points agree in the
            source and the target to this ratio (a rigid motion keeps them); most random
            samples fail this cheap test, which is what makes many hypotheses affordable.
        candidates: how many of the best distinct hypotheses to return (each refined on its
            inliers), for a caller that ranks them by another score (the re-localizer checks
            how well each puts the whole object onto the rescan's surface).
        distinct_radius: > 0 keeps the candidates at distinct places: a hypothesis that
            puts the object's centre within this distance (metres) of where a better one
            puts it is dropped, whatever its rotation (a caller that tries each candidate
            at its quarter turns covers those); 0: only the same pose is dropped (within
            ``threshold`` and 15 degrees).
        seed: random seed.
    """

    threshold: float = 0.06
    iterations: int = 100000
    batch: int = 5000
    confidence: float = 0.999
    min_iterations: int = 0
    local_refits: int = 0
    min_inliers: int = 3
    dof: int = 6
    refine_iterations: int = 3
    edge_ratio: float = 0.9
    candidates: int = 1
    distinct_radius: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes and counts out of range (:class:`~rio3d.errors.UsageError`)."""
        check_choice("RansacConfig", "dof", self.dof, (4, 6))
        if self.threshold <= 0 or self.iterations < 1 or self.batch < 1 or self.candidates < 1:
            raise UsageError("RansacConfig.threshold, .iterations, .batch and .candidates must "
                             "be above 0")
        if self.min_iterations < 0 or self.local_refits < 0 or not self.distinct_radius >= 0:
            raise UsageError("RansacConfig.min_iterations, .local_refits and "
                             ".distinct_radius must not be negative")


@dataclass
class RansacResult:
    """The estimated pose and its support."""

    transform: np.ndarray
    inliers: np.ndarray
    """Boolean mask over the correspondences."""
    iterations: int
    candidates: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    """The best distinct hypotheses, best first: ``(transform, inlier mask)``; the first is
    ``(transform, inliers)``."""

    @property
    def num_inliers(self) -> int:
        return int(self.inliers.sum())

    @property
    def success(self) -> bool:
        return self.num_inliers > 0


def _fit(P: np.ndarray, Q: np.ndarray, dof: int, w: np.ndarray | None = None) -> np.ndarray:
    return kabsch(P, Q, w) if dof == 6 else yaw_kabsch(P, Q, w)


def ransac_rigid(source: np.ndarray, target: np.ndarray, cfg: RansacConfig | None = None,
                 weights: np.ndarray | None = None, sample: np.ndarray | None = None,
                 score_weights: np.ndarray | None = None) -> RansacResult:
    """Estimate the rigid transform mapping ``source[i]`` onto ``target[i]`` for the inliers.

    Args:
        source, target: ``(N, 3)`` putative correspondences.
        weights: optional sampling preference per correspondence (e.g. match quality), one
            per row of ``sample`` where given (each at least 0, not all 0; a sample's
            points are distinct rows).
        sample: the rows that minimal samples are drawn from (default: all); the inliers,
            and the refits on them, are still counted over all ``N`` rows. The stopping
            confidence reads the best hypothesis's inlier ratio among these rows.
        score_weights: optional weight of each correspondence ``(N,)`` in a hypothesis's
            score: hypotheses are ranked by the sum of their inliers' weights rather than
            by their number (the stopping confidence still reads the best one's inlier
            ratio).
    """
    cfg = cfg or RansacConfig()
    P = np.asarray(source, dtype=np.float64)
    Q = np.asarray(target, dtype=np.float64)
    n = len(P)
    k = 3 if cfg.dof == 6 else 2
    rows = None if sample is None else np.asarray(sample, np.int64).reshape(-1)
    m = n if rows is None else len(rows)
    if m < k:
        return RansacResult(np.eye(4), np.zeros(n, bool), 0)
    rng = np.random.default_rng(cfg.seed)
    cdf = None
    if weights is not None:
        w = np.asarray(weights, np.float64).reshape(-1)
        if len(w) != m or not np.all(np.isfinite(w)) or w.min() < 0 or w.sum() <= 0:
            raise UsageError(f"ransac_rigid: weights must be {m} finite values >= 0, not "
                             "all 0")
        cdf = np.cumsum(w) / w.sum()
    sw = None if score_weights is None else np.asarray(score_weights, np.float64).reshape(-1)
    if sw is not None and len(sw) != n:
        raise UsageError(f"ransac_rigid: score_weights must hold {n} values, not {len(sw)}")
    thr2 = cfg.threshold ** 2
    keep = max(1, cfg.candidates)
    # (score: the inlier count, or its inliers' summed weights; transform), best first
    best: list[tuple[float, np.ndarray]] = []
    done, needed = 0, cfg.iterations
    while done < min(cfg.iterations, max(needed, cfg.min_iterations)):
        b = min(cfg.batch, cfg.iterations - done)
        idx = _sample_distinct(rng, m, k, b) if cdf is None else \
            _sample_weighted(rng, cdf, k, b)
        if rows is not None:
            idx = rows[idx]
        done += b
        idx = idx[_edges_agree(P[idx], Q[idx], cfg.edge_ratio)]
        if len(idx) == 0:
            continue
        Ts = _fit(P[idx], Q[idx], cfg.dof)
        inl = inlier_masks(Ts, P, Q, thr2)
        counts = inl.sum(1) if sw is None else inl @ sw
        if cfg.local_refits:
            Ts, counts = _local_refits(P, Q, Ts, inl, counts, cfg, thr2, sw)
        order = _distinct_best(Ts, counts, keep, P.mean(axis=0), cfg.threshold,
                               cfg.distinct_radius)
        before = best[0][0] if best else -1
        best = _merge_candidates(best, [(counts[j].item(), Ts[j]) for j in order], keep,
                                 P.mean(axis=0), cfg.threshold, cfg.distinct_radius)
        if best[0][0] > before:
            ratio = best[0][0] / n if rows is None and sw is None else \
                _inlier_ratio(P if rows is None else P[rows], Q if rows is None else Q[rows],
                              best[0][1], thr2)
            if ratio > 0:
                denom = np.log(max(1 - ratio ** k, 1e-12))
                needed = int(np.ceil(np.log(1 - cfg.confidence) / denom)) if denom < 0 else 0
    if not best:
        return RansacResult(np.eye(4), np.zeros(n, bool), done)
    refined = [_refine(P, Q, T, cfg, thr2, k) for _, T in best]
    T, inl = refined[0]
    if inl.sum() < max(cfg.min_inliers, k):
        return RansacResult(T, np.zeros(n, bool), done)
    good = [(t, m) for t, m in refined if m.sum() >= max(cfg.min_inliers, k)]
    return RansacResult(T, inl, done, good)


HYPOTHESES_AT_ONCE = 32
"""Hypotheses whose moved points :func:`inlier_masks` holds at once."""


def inlier_masks(Ts: np.ndarray, P: np.ndarray, Q: np.ndarray, thr2: float) -> np.ndarray:
    """Which correspondences each transform ``Ts (B, 4, 4)`` carries within the threshold
    (squared distance below ``thr2``): ``(B, N)`` booleans.

    The moved points are computed :data:`HYPOTHESES_AT_ONCE` hypotheses at a time: a
    batch of a thousand hypotheses over a few thousand matches would otherwise make
    several arrays of a hundred MB at once, whose fresh pages cost more than the
    arithmetic, where a group's arrays of about a MB are reused by the allocator. Each
    value is computed as for the whole batch at once (the same operations on the same
    numbers), so the masks are the same."""
    P = np.asarray(P, np.float64)
    Q = np.asarray(Q, np.float64)
    out = np.empty((len(Ts), len(P)), bool)
    for s in range(0, len(Ts), HYPOTHESES_AT_ONCE):
        moved = apply_transform(Ts[s:s + HYPOTHESES_AT_ONCE], P[None])  # (b, n, 3)
        moved -= Q[None]
        moved *= moved
        # x + y, then + z: what numpy's sum over an axis of three gives, at a tenth of its
        # time (a reduction over a short last axis pays its setup per row)
        d2 = moved[..., 0] + moved[..., 1]
        d2 += moved[..., 2]
        np.less(d2, thr2, out=out[s:s + HYPOTHESES_AT_ONCE])
    return out


def _inlier_ratio(P: np.ndarray, Q: np.ndarray, T: np.ndarray, thr2: float) -> float:
    """The share of ``P -> Q`` that ``T`` carries within the threshold."""
    return float(np.mean(inlier_masks(T[None], P, Q, thr2)[0]))


def _refine(P: np.ndarray, Q: np.ndarray, T: np.ndarray, cfg: RansacConfig, thr2: float,
            k: int) -> tuple[np.ndarray, np.ndarray]:
    """Re-estimate a hypothesis on its inliers while that does not lose any."""
    inl = inlier_masks(T[None], P, Q, thr2)[0]
    for _ in range(cfg.refine_iterations):
        if inl.sum() < k:
            break
        T_new = _fit(P[inl], Q[inl], cfg.dof)
        inl_new = inlier_masks(T_new[None], P, Q, thr2)[0]
        if inl_new.sum() < inl.sum():
            break
        T, inl = T_new, inl_new
    return T, inl


def _local_refits(P: np.ndarray, Q: np.ndarray, Ts: np.ndarray, inl: np.ndarray,
                  counts: np.ndarray, cfg: RansacConfig, thr2: float,
                  sw: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A batch's hypotheses with its ``cfg.local_refits`` best (by inliers, or by the sum of
    their weights ``sw``) each fitted again to its inliers, up to ``cfg.refine_iterations``
    times while that gains; the others as they were."""
    top = np.argsort(-counts, kind="stable")[:cfg.local_refits]
    T, mask, c = Ts[top], inl[top], counts[top]
    k = 3 if cfg.dof == 6 else 2
    for _ in range(max(cfg.refine_iterations, 1)):
        ok = c >= k
        if not ok.any():
            break
        shape = (len(T), *P.shape)
        T_new = _fit(np.broadcast_to(P, shape), np.broadcast_to(Q, shape), cfg.dof,
                     mask.astype(np.float64))
        m_new = inlier_masks(T_new, P, Q, thr2)
        c_new = m_new.sum(1) if sw is None else m_new @ sw
        better = ok & (c_new > c)
        if not better.any():
            break
        T, mask, c = np.where(better[:, None, None], T_new, T), \
            np.where(better[:, None], m_new, mask), np.where(better, c_new, c)
    Ts, counts = Ts.copy(), counts.copy()
    Ts[top], counts[top] = T, c
    return Ts, counts


_SAME_ROTATION_COS = float(np.cos(np.radians(15)))


def _distinct_best(Ts: np.ndarray, counts: np.ndarray, keep: int, centre: np.ndarray,
                   tol: float, radius: float = 0.0) -> list[int]:
    """Indices of up to ``keep`` hypotheses of a batch, best first (the first among equal
    counts), none the same pose as a better one (see :func:`_merge_candidates`), nor, with
    ``radius`` > 0, putting ``centre`` within ``radius`` of where a better one puts it."""
    order = np.argsort(-counts, kind="stable")
    if keep == 1:
        return [int(order[0])]
    X = np.einsum("bij,j->bi", Ts[order, :3, :3], centre) + Ts[order, :3, 3]
    R = Ts[order, :3, :3].reshape(len(order), 9)
    alive = np.ones(len(order), bool)
    out: list[int] = []
    while len(out) < keep and alive.any():
        i = int(np.argmax(alive))
        out.append(int(order[i]))
        cos = (R @ R[i] - 1) / 2
        far = np.linalg.norm(X - X[i], axis=1)
        alive &= ~((far < tol) & (cos > _SAME_ROTATION_COS))
        if radius > 0:
            alive &= far >= radius
    return out


def _merge_candidates(best: list[tuple[int, np.ndarray]], new: list[tuple[int, np.ndarray]],
                      keep: int, centre: np.ndarray, tol: float, radius: float = 0.0
                      ) -> list[tuple[int, np.ndarray]]:
    """The ``keep`` best distinct hypotheses of both lists (earlier first among equal
    counts), by the same test as :func:`_distinct_best`."""
    items = best + new
    Ts = np.stack([T for _, T in items])
    counts = np.array([c for c, _ in items])
    return [items[i] for i in _distinct_best(Ts, counts, keep, centre, tol, radius)]


def _edges_agree(Ps: np.ndarray, Qs: np.ndarray, ratio: float) -> np.ndarray:
    """Which samples ``(B, k, 3)`` keep their pairwise distances from source to target."""
    ok = np.ones(len(Ps), bool)
    k = Ps.shape[1]
    for i in range(k):
        for j in range(i + 1, k):
            a = np.linalg.norm(Ps[:, i] - Ps[:, j], axis=1)
            b = np.linalg.norm(Qs[:, i] - Qs[:, j], axis=1)
            ok &= np.minimum(a, b) >= ratio * np.maximum(a, b)
    return ok


def _sample_weighted(rng: np.random.Generator, cdf: np.ndarray, k: int, b: int) -> np.ndarray:
    """``b`` samples of ``k`` distinct indices, each drawn with the probability that the
    increments of ``cdf`` (a cumulative distribution over the indices) give it; a sample
    with a repeated index is drawn again (at most 100 times, then kept: the edge test drops
    a sample whose points coincide)."""
    return _distinct_draws(lambda count: np.minimum(
        np.searchsorted(cdf, rng.random((count, k)), side="right"), len(cdf) - 1), b, 100)


def _sample_distinct(rng: np.random.Generator, n: int, k: int, b: int) -> np.ndarray:
    """``b`` samples of ``k`` distinct indices below ``n``."""
    return _distinct_draws(lambda count: rng.integers(0, n, size=(count, k)), b, 10)


def _distinct_draws(draw, b: int, tries: int) -> np.ndarray:
    """``draw(b)`` (``(b, k)`` indices), its samples with a repeated index drawn again by
    ``draw`` up to ``tries`` times."""
    idx = draw(b)
    k = idx.shape[1]
    for _ in range(tries):
        dup = np.zeros(b, bool)
        for i in range(k):
            for j in range(i + 1, k):
                dup |= idx[:, i] == idx[:, j]
        if not dup.any():
            break
        idx[dup] = draw(int(dup.sum()))
    return idx


def ransac_sets(sets: list[tuple[np.ndarray, np.ndarray]], cfg: RansacConfig, instance: int,
                candidates: int, pooled: bool = False,
                weights: list[np.ndarray] | None = None, weigh: str = "both"
                ) -> list[RansacResult]:
    """RANSAC on each set of putative matches ``(source, target)`` of one object, each with
    its own seed (from ``cfg.seed``, the ``instance`` and the set's place) and ``candidates``
    hypotheses kept.

    With ``pooled`` and several sets, each set's RANSAC still draws its samples from its own
    matches, but counts each hypothesis's inliers (and refits on them) over the matches of
    every set: a pose whose true matches are split between sets (each turn of a learned
    descriptor's patches finds some) then has all of them behind it, where each set's own
    count may fall below that of look-alike surfaces. The inlier masks are then over all the
    sets' matches, in order.

    ``weights``: one array per set, a weight per match (:func:`~rio3d.pose.matching.
    match_weights`), which ``weigh`` applies to RANSAC's samples (``sample``: drawn in
    proportion), its scores (``score``: the sum of the inliers' weights) or ``both``. Not
    with ``pooled``."""
    if weights is not None and (pooled or len(weights) != len(sets)):
        raise UsageError("ransac_sets: one weight array per set, and not with pooled inliers")
    pooled = pooled and len(sets) > 1
    if pooled:  # every set's matches, in order, and where each set's rows end
        P = np.concatenate([np.asarray(a, np.float64).reshape(-1, 3) for a, _ in sets])
        Q = np.concatenate([np.asarray(b, np.float64).reshape(-1, 3) for _, b in sets])
        ends = np.cumsum([len(a) for a, _ in sets])
    out = []
    for j, (a, b) in enumerate(sets):
        rc = RansacConfig(**{**cfg.__dict__, "seed": cfg.seed * 100003 + int(instance)
                             + 7919 * j, "candidates": candidates})
        if pooled:
            out.append(ransac_rigid(P, Q, rc, sample=np.arange(ends[j] - len(a), ends[j])))
        elif weights is not None:
            w = np.asarray(weights[j], np.float64)
            out.append(ransac_rigid(a, b, rc, w if weigh in ("sample", "both") and w.sum() > 0
                                    else None, score_weights=w if weigh in ("score", "both")
                                    else None))
        else:
            out.append(ransac_rigid(a, b, rc))
    return out
