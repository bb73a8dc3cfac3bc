"""Nearest-neighbour matching in descriptor space, and the colour gate's settings."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from rio3d.errors import UsageError
from rio3d.pose.verify import check_color_rule, colors_agree
from rio3d.utils.threads import fixed_block_matmul


def squared_norms(x: np.ndarray) -> np.ndarray:
    """Each row's squared L2 norm, in float32, as :func:`pairwise_sq_distances` sums it."""
    x = np.asarray(x, dtype=np.float32)
    return (x * x).sum(1)


def mean_view(views: list[np.ndarray]) -> np.ndarray:
    """The features of several views of the same keypoints ``[(N, D), ...]`` pooled into
    one set: their mean, scaled to unit length per row (at least 1e-12 before), in the first
    view's dtype. The sum runs over the views in order, so the result does not depend on
    the threads."""
    stack = np.stack([np.asarray(v, np.float32) for v in views])
    m = stack.sum(axis=0) / np.float32(len(views))
    m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), np.float32(1e-12))
    return m.astype(np.asarray(views[0]).dtype, copy=False)


def pooled_views(views: list[np.ndarray], pool: Literal["sets", "mean"]
                 ) -> list[np.ndarray]:
    """Views of the same keypoints as they are matched: each on its own (``pool="sets"``),
    or, for ``"mean"`` and more than one, as the one set :func:`mean_view` makes."""
    return [mean_view(views)] if pool == "mean" and len(views) > 1 else list(views)


def pairwise_sq_distances(a: np.ndarray, b: np.ndarray, b_sq: np.ndarray | None = None
                          ) -> np.ndarray:
    """Squared L2 distances ``(len(a), len(b))`` (float32, via one matrix product, whose
    bits do not depend on the number of threads: :func:`fixed_block_matmul`). ``b_sq``:
    :func:`squared_norms` of ``b``, where the caller has it (several sets of features
    matched to the same targets)."""
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    d = squared_norms(a)[:, None] + (squared_norms(b) if b_sq is None else b_sq)[None]
    ab = fixed_block_matmul(a, b.T)
    ab *= 2  # exact: the same values as |a|^2 + |b|^2 - 2 a.b, with fewer temporaries
    d -= ab
    return np.maximum(d, 0.0, out=d)


HUB_NEIGHBOURS = 10
"""How many of the source features nearest a target feature its hub score averages
(:func:`hub_scores`; CSLS's neighbourhood, Conneau et al. 2018)."""


def hub_scores(source: np.ndarray, target: np.ndarray, target_sq: np.ndarray | None = None,
               neighbours: int = HUB_NEIGHBOURS, chunk: int = 1024) -> torch.Tensor:
    """Per target feature, the mean squared distance to its ``neighbours`` nearest source
    features ``(M,)``: small for a hub, a target feature near many of the source's (a flat
    wall's, or whatever the descriptor maps near everything), which nearest-neighbour
    matching gives to many source features at once."""
    target_sq = squared_norms(target) if target_sq is None else target_sq
    best = None
    for s in range(0, len(source), chunk):
        d = torch.from_numpy(pairwise_sq_distances(source[s:s + chunk], target, target_sq))
        best = _smallest_per_column(d, neighbours, best)
    return best.mean(0)


def _smallest_per_column(d: torch.Tensor, neighbours: int, best: torch.Tensor | None = None
                         ) -> torch.Tensor:
    """The ``neighbours`` smallest values of each column of ``d`` (with ``best``, of both
    stacked): :func:`hub_scores`'s running top-k over the chunks of sources."""
    part = d if best is None else torch.cat([best, d])
    return torch.topk(part, min(neighbours, len(part)), dim=0, largest=False).values


def match_features(source: np.ndarray, target: np.ndarray, k: int = 1, mutual: bool = False,
                   chunk: int = 1024, target_sq: np.ndarray | None = None, hub: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each source feature's ``k`` nearest target features.

    Args:
        source, target: ``(N, D)`` and ``(M, D)`` features.
        k: neighbours per source feature.
        mutual: keep only pairs where the source feature is also the target's nearest.
        chunk: source rows per distance matrix.
        target_sq: :func:`squared_norms` of ``target`` (computed here where None, once
            for all the chunks).
        hub: > 0 ranks the targets by their squared distance less ``hub`` times their
            :func:`hub_scores` against ``source`` (the hub penalty of cross-domain
            similarity local scaling, CSLS, in squared distances: ``0.5`` is CSLS itself
            for unit features), so that a target near many source features gives way to
            one near few; the distances returned are still the plain ones. 0: the nearest.

    Returns:
        ``(source index, target index, distance)`` arrays of the matches, sorted by source
        index then by rank.
    """
    return neighbour_sets(source, target, k, mutual, chunk, target_sq, (hub,))[0]


def neighbour_sets(source: np.ndarray, target: np.ndarray, k: int = 1, mutual: bool = False,
                   chunk: int = 1024, target_sq: np.ndarray | None = None,
                   hubs: Sequence[float] = (0.0,)
                   ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`match_features` once for each of ``hubs``, from the same distances (computed
    once, where the source fits one chunk): one ``(source index, target index, distance)``
    per hub weight, in order."""
    n, m = len(source), len(target)
    if n == 0 or m == 0:
        e = np.zeros(0, np.int64)
        return [(e, e, np.zeros(0, np.float32)) for _ in hubs]
    k = min(k, m)
    found: list[tuple[list, list, list]] = [([], [], []) for _ in hubs]
    best_src_of_tgt = np.full(m, -1, np.int64)
    best_d_of_tgt = np.full(m, np.inf, np.float32)
    target_sq = squared_norms(target) if target_sq is None else target_sq
    penalised = any(h > 0 for h in hubs)
    scores = hub_scores(source, target, target_sq, chunk=chunk) \
        if penalised and n > chunk else None
    for s in range(0, n, chunk):
        d = torch.from_numpy(pairwise_sq_distances(source[s:s + chunk], target, target_sq))
        if penalised and scores is None:  # one chunk: the scores from its distances
            scores = _smallest_per_column(d, HUB_NEIGHBOURS).mean(0)
        for h, (src_idx, tgt_idx, dist) in zip(hubs, found, strict=True):
            # torch's top-k is an order of magnitude faster than numpy's argpartition here
            if h > 0:
                nn = torch.topk(d - (h * scores)[None], k, dim=1, largest=False,
                                sorted=True).indices
                dd = torch.gather(d, 1, nn)
            else:
                dd, nn = torch.topk(d, k, dim=1, largest=False, sorted=True)
            src_idx.append(np.repeat(np.arange(s, s + len(d)), k))
            tgt_idx.append(nn.numpy().ravel().astype(np.int64))
            dist.append(np.sqrt(dd.numpy().ravel()))
        if mutual:
            col_d, col_best = torch.min(d, dim=0)
            col_d, col_best = col_d.numpy(), col_best.numpy()
            better = col_d < best_d_of_tgt
            best_d_of_tgt[better] = col_d[better]
            best_src_of_tgt[better] = col_best[better] + s
    out = []
    for src_idx, tgt_idx, dist in found:
        si, ti, di = np.concatenate(src_idx), np.concatenate(tgt_idx), np.concatenate(dist)
        if mutual:
            keep = best_src_of_tgt[ti] == si
            si, ti, di = si[keep], ti[keep], di[keep]
        out.append((si, ti, di.astype(np.float32)))
    return out


def first_per_source(source_index: np.ndarray, target_index: np.ndarray, k: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The first ``k`` matches of each source index, in their order (matches sorted by
    source, then by distance, as :func:`match_features` returns them)."""
    si, ti = np.asarray(source_index, np.int64), np.asarray(target_index, np.int64)
    if len(si) == 0:
        return si, ti
    keep = _runs(si)[1] < k
    return si[keep], ti[keep]


def match_weights(distances: np.ndarray, source_index: np.ndarray, scale: np.ndarray,
                  floor: float = 0.01) -> np.ndarray:
    """How distinctive each match is: ``1 - d / scale[source]``, at least ``floor``.

    ``scale`` is, per source feature, the distance of a far neighbour in descriptor space
    (the pipeline takes the last of the neighbours it looked at). A match much nearer than
    that crowd is distinctive (weight near 1); one of a surface whose look-alikes fill the
    rescan, as a wall's or a flat side's does, lies about as far as the crowd (near 0).
    """
    d = np.asarray(distances, np.float64)
    sc = np.asarray(scale, np.float64)[np.asarray(source_index, np.int64)]
    w = 1.0 - np.divide(d, sc, out=np.ones_like(d), where=sc > 0)
    return np.maximum(w, floor)


def source_scale(source_index: np.ndarray, distances: np.ndarray, n: int) -> np.ndarray:
    """Per source index below ``n``: the largest distance of its matches (the last, for
    matches sorted by source then distance, as :func:`match_features` returns them); 0 for
    a source without any."""
    out = np.zeros(n, np.float64)
    np.maximum.at(out, np.asarray(source_index, np.int64), np.asarray(distances, np.float64))
    return out


def _runs(si: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For matches sorted by source index (``si`` not empty): each match's run of equal
    source indices (0, 1, ... in order) and its rank within that run."""
    starts = np.r_[0, np.flatnonzero(np.diff(si)) + 1]
    sizes = np.diff(np.r_[starts, len(si)])
    return np.repeat(np.arange(len(starts)), sizes), np.arange(len(si)) - np.repeat(starts, sizes)


def spread_per_source(source_index: np.ndarray, target_index: np.ndarray,
                      positions: np.ndarray, k: int, spread: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Of each source index's matches (sorted by source, then by distance, as
    :func:`match_features` returns them), the first ``k`` whose target lies at least
    ``spread`` from the target of every match kept before it, in their order: ``k`` places
    for each source point, rather than ``k`` neighbours of one place. A descriptor that
    varies smoothly over the surface gives the keypoints around its best place nearly its
    best distances, so its plain ``k`` nearest are often one place, several times.

    Args:
        source_index, target_index: the matches.
        positions: ``(M, 3)`` the target points (indexed by ``target_index``).
        k: matches kept per source index at most.
        spread: the least distance (metres) between two kept targets of one source; 0 keeps
            the first ``k`` (:func:`first_per_source`).
    """
    si, ti = np.asarray(source_index, np.int64), np.asarray(target_index, np.int64)
    chosen = spread_rows(si, ti, positions, k, spread)
    return si[chosen], ti[chosen]


def spread_rows(source_index: np.ndarray, target_index: np.ndarray, positions: np.ndarray,
                k: int, spread: float) -> np.ndarray:
    """Which matches :func:`spread_per_source` keeps (a boolean mask over them)."""
    si, ti = np.asarray(source_index, np.int64), np.asarray(target_index, np.int64)
    if len(si) == 0:
        return np.zeros(0, bool)
    if spread <= 0:
        return _runs(si)[1] < k
    group, rank = _runs(si)
    S, G = int(group[-1]) + 1, int(rank.max()) + 1
    pos = np.full((S, G, 3), 1e9)  # (padding: never present)
    pos[group, rank] = np.asarray(positions, np.float64)[ti]
    present = np.zeros((S, G), bool)
    present[group, rank] = True
    keep = np.zeros_like(present)
    count = np.zeros(S, np.int64)
    for j in range(G):
        ok = present[:, j] & (count < k)
        if j:
            near = np.linalg.norm(pos[:, :j] - pos[:, j:j + 1], axis=2) < spread
            ok &= ~(near & keep[:, :j]).any(axis=1)
        keep[:, j] = ok
        count += ok
    return keep[group, rank]


def gated_matches(features: np.ndarray, target_features: np.ndarray, k: int, kept: int,
                  positions: np.ndarray, rows: np.ndarray | None,
                  colors: tuple[np.ndarray, np.ndarray, float, float] | None,
                  spread: float = 0.0, mutual: bool = False, weigh: bool = False,
                  target_sq: np.ndarray | None = None, hub: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """One set of features' matches as the re-localizer takes them: ``(source index,
    target index, weights or None)``.

    Each source feature's ``k`` nearest target features (:func:`match_features`;
    ``target_features[i]`` is target ``rows[i]``, or ``i`` for None); with ``colors`` (the
    source's and every target's colour, and the largest angle and brightness ratio), only
    those whose colours agree (:func:`~rio3d.pose.verify.colors_agree`); with colours or
    ``spread``, the first ``kept`` of each source, ``spread`` apart at ``positions`` (the
    targets' points; :func:`spread_per_source`); with ``weigh``, each kept match's
    :func:`match_weights` against the farthest of its source's ``k`` neighbours.
    ``target_sq``: :func:`squared_norms` of ``target_features``, where the caller matches
    several sets to them. ``hub``: the neighbours ranked with the hub penalty
    (:func:`match_features`)."""
    return gated_match_sets(features, target_features, k, kept, positions, rows, colors,
                            spread, mutual, weigh, target_sq, (hub,))[0]


def gated_match_sets(features: np.ndarray, target_features: np.ndarray, k: int, kept: int,
                     positions: np.ndarray, rows: np.ndarray | None,
                     colors: tuple[np.ndarray, np.ndarray, float, float] | None,
                     spread: float = 0.0, mutual: bool = False, weigh: bool = False,
                     target_sq: np.ndarray | None = None, hubs: Sequence[float] = (0.0,)
                     ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """:func:`gated_matches` once for each of ``hubs``, from the same descriptor distances
    (:func:`neighbour_sets`): one ``(source index, target index, weights or None)`` per hub
    weight, in order."""
    out = []
    for si, ti, di in neighbour_sets(features, target_features, k, mutual,
                                     target_sq=target_sq, hubs=hubs):
        scale = source_scale(si, di, len(features)) if weigh else None
        if rows is not None:
            ti = rows[ti]
        if colors is not None:
            keep = colors_agree(colors[0][si], colors[1][ti], *colors[2:])
            si, ti, di = si[keep], ti[keep], di[keep]
        if colors is not None or spread > 0:
            keep = spread_rows(si, ti, positions, kept, spread)
            si, ti, di = si[keep], ti[keep], di[keep]
        out.append((si, ti, None if scale is None else match_weights(di, si, scale)))
    return out


@dataclass
class MatchColorConfig:
    """Colour-gated matching: each object keypoint keeps its ``k`` nearest rescan keypoints
    in descriptor space among the ``neighbours`` nearest whose colour agrees with its own
    (:func:`~rio3d.pose.verify.colors_agree`, each keypoint's colour the mean of the scan's
    vertices within ``radius``). Shape descriptors match a keypoint to any surface of the
    same shape; the colour removes the partners on other furniture before RANSAC sees
    them. Where either scan has no colours, matching is as without it.

    The colours compared are each scan's white-balanced ones
    (:meth:`~rio3d.volumes.scene.SceneGeometry.balanced_colors`). The defaults were chosen
    on the development sets (docs/benchmarks.md, "Colour-gated matching").

    Attributes:
        angle: the largest angle (degrees) between the two RGB vectors (5); None: off.
        ratio: the largest ratio of their brightnesses (either way).
        neighbours: how many descriptor neighbours are looked at for the ``k`` kept (at
            least ``k``; ``k`` itself only drops matches).
        radius: the neighbourhood whose mean colour is a keypoint's (metres).
    """

    angle: float | None = 5.0
    ratio: float = 2.0
    neighbours: int = 20
    radius: float = 0.03

    def validate(self) -> None:
        """Refuse values out of range (:class:`~rio3d.errors.UsageError`)."""
        check_color_rule("MatchColorConfig.angle", self.angle, "MatchColorConfig.ratio",
                         self.ratio)
        if self.neighbours < 1 or not self.radius >= 0:
            raise UsageError("MatchColorConfig.neighbours must be at least 1 and .radius not "
                             "negative")
