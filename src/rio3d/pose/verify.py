"""Scoring pose hypotheses against the rescan's geometry: which of RANSAC's candidates wins.

RANSAC ranks its hypotheses by correspondence inliers, which a repeated pattern (the other
side of a symmetric-looking chair, a door turned round) can win. The re-localizer therefore
moves the whole object by each candidate and scores how it sits in the rescan:

``surface``
    the share of the object's points within the threshold of a rescan point (Open3D's
    registration fitness; the first wave's choice).
``free-space``
    the same share, counting only points whose normal agrees with the rescan's there, less
    ``free_weight`` times the share of points that land in space the rescan saw as empty: in
    front of a rescan surface (on the side its normal faces, the side the scanner looked
    from), further than the threshold and at most ``free_range`` from it. A pose that puts
    the object's surface where the rescan looked through free space is penalised, not just
    one that fails to reach a surface. Points far from every rescan surface, or beside one
    (past its edge), are unknown and count neither way.

With ``color_angle`` set, a point counts as on the surface only where its colour also agrees
with the rescan's there (:func:`colors_agree`: the angle between the two RGB vectors, which
shading scales but does not turn, and their brightness ratio); where either scan has no
colours, the check is skipped. This tells an object from the furniture it was wrongly put
on, whose shape often fits as well.

The rescan's normals face the free side (the fused mesh's faces do, and estimated normals of
a point cloud are turned towards the room's middle; see
:class:`~rio3d.volumes.scene.SceneGeometry`), so this needs neither the RGB-D sequence nor a
volume: the signed distance is taken to the nearest down-sampled rescan point's tangent plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from rio3d.errors import UsageError
from rio3d.geometry.icp import icp_refine
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import rotation_angle_deg, yaw_rad
from rio3d.geometry.transforms import apply_transform
from rio3d.utils.config import check_choice

SCORES = ("surface", "free-space")
KERNELS = ("hard", "soft")
FEATURE_VIEWS = ("unturned", "nearest")


@dataclass
class VerifyConfig:
    """How the re-localizer picks among RANSAC's hypotheses.

    Attributes:
        score: ``surface`` or ``free-space`` (see the module docstring).
        normal_cos: in ``free-space``, a point counts as on the surface only where its
            normal and the rescan's agree to this cosine.
        free_range: how far in front of a rescan surface space counts as seen empty (metres).
        free_weight: the penalty per share of points in seen free space.
        refine_top: refine this many of the best-scored hypotheses by ICP and score them
            again before choosing (0: choose, then refine the chosen one).
        each_set: with ``refine_top``, also refine the best-scored hypothesis of every set
            of matches RANSAC ran on (each turn of a learned descriptor's patches, each
            descriptor of a combination) that is not among the ``refine_top`` best, so that
            no set goes unrefined; with one set (FPFH, SHOT) nothing changes.
        distance: the distance within which a point is on the rescan's surface (metres);
            None takes the RANSAC threshold (the first wave's choice, 6 cm).
        turns: each hypothesis that is refined is also tried turned about the vertical
            through the object's centre by every multiple of ``360 / turns`` degrees (4:
            the quarter turns), each refined and scored again; 1 tries none. Descriptors
            of a box-like object often match its other faces, which RANSAC then fits a
            quarter or half turn wrong at the right place.
        color_angle: the largest angle (degrees) between an object point's RGB and the
            rescan's where it lands for the point to count as on the surface; None: colour
            is not looked at.
        color_ratio: the largest ratio of their brightnesses (either way).
        kernel: how much a point on the surface counts: ``hard`` (1 within the distance, the
            first waves' rule) or ``soft`` (``1 - (d / distance)**2`` at distance ``d``, so
            that a point 1 cm off counts less than one that touches: a pose that fits the
            object's small asymmetric parts, a pocket or a handle, wins over its half turn,
            which covers them only from a few centimetres away).
        support_weight: add this many times the share of the object's keypoints that have a
            putative match within the RANSAC threshold of where the refined pose puts them
            (the descriptors' own vote, which the quarter turns the verifier tries lack); 0
            (the default): geometry only.
        keep_coarse: the hypotheses before refinement compete in the choice too, with their
            scores before refinement; ICP sometimes slides a right hypothesis off.
        tie_margin: refined hypotheses that score within this of the best, and lie over 20
            degrees from it in rotation, are a tie, which goes to the one that turns the
            object least against the room (the rotation of the pose relative to the pair's
            alignment, the pose of an object that did not move; :mod:`rio3d.pose.changes`;
            :func:`least_turned`). Half the objects of real rescans turn by less than 12.4
            degrees and one in ten by more than 108 (3RScan's change figures), so of a pose
            and its half turn, which a nearly symmetric object fits alike, the smaller turn
            is the likelier. 0 (the default), or no alignment: the best score wins. It did
            not gain on the reporting sets (docs/benchmarks.md, "Near ties").
        stay: > 0 adds two hypotheses from the change masks' alignment: the pose of an
            object that did not move, and that pose refined by ICP within ``stay`` metres
            (an object nudged in place; :func:`stay_hypotheses`). They then compete like
            RANSAC's. 0 (the default): off. Needs the change masks.
        feature_weight: add this many times each refined pose's feature agreement
            (:func:`feature_agreement`: the share of the object's keypoints whose descriptor
            agrees with the rescan's where the pose puts them) to its score; 0: geometry
            only. Unlike ``support_weight`` it looks at every object keypoint, not only at
            its few matches.
        feature_share: in the feature agreement, a keypoint agrees where the rescan keypoint
            it lands on is among this share of the rescan's keypoints nearest to its
            feature.
        feature_radius: in the feature agreement, how far from the moved keypoint the
            rescan keypoint it lands on may lie (metres).
        feature_views: which of a learned descriptor's turned views
            (``--learned-turns``) the feature agreement reads for each pose: ``unturned``
            (the features of the patches as the reference's axes cut them, for every pose)
            or ``nearest`` (the view whose turn lies nearest the pose's own turn about the
            vertical: the features the object's patches have if it sits as the pose says;
            :class:`FeatureEvidence`). A rescan lies in a frame of its own, so a right pose
            may turn the object by any angle; the unturned features then describe it cut by
            other axes than the rescan's. One view (FPFH, SHOT): the same either way.
        ranker: ``off`` (the default: the best score wins, as above), ``shipped`` (the
            package's fitted ranker) or the path of a ranker file: a learned score over
            each refined pose's terms chooses among them instead (:mod:`rio3d.pose.ranker`;
            ``rio3d train-verifier``). The scores above still rank the hypotheses before
            refinement. It chooses only among poses refined by ICP, without
            ``keep_coarse``; elsewhere the best score wins. Where it chooses,
            ``tie_margin``, ``support_weight`` and ``feature_weight`` (which act on the
            score) do not change the choice.
        record: keep each refined pose's ranker inputs (:data:`rio3d.pose.ranker.FEATURES`)
            and the index chosen, for diagnostics and for fitting a ranker (the benchmark
            writes them into ``instances.json``); the poses are the same either way.
    """

    score: Literal["surface", "free-space"] = "surface"
    normal_cos: float = 0.5
    free_range: float = 0.5
    free_weight: float = 1.0
    refine_top: int = 0
    each_set: bool = False
    distance: float | None = 0.03
    turns: int = 1
    color_angle: float | None = None
    color_ratio: float = 2.0
    tie_margin: float = 0.0
    kernel: Literal["hard", "soft"] = "hard"
    support_weight: float = 0.0
    keep_coarse: bool = False
    stay: float = 0.0
    feature_weight: float = 0.0
    feature_share: float = 0.1
    feature_radius: float = 0.04
    feature_views: Literal["unturned", "nearest"] = "unturned"
    ranker: str = "off"
    record: bool = False

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown scores and values out of range (:class:`~rio3d.errors.UsageError`)."""
        check_choice("VerifyConfig", "score", self.score, SCORES)
        check_choice("VerifyConfig", "kernel", self.kernel, KERNELS)
        check_choice("VerifyConfig", "feature_views", self.feature_views, FEATURE_VIEWS)
        if not -1 <= self.normal_cos <= 1:
            raise UsageError("VerifyConfig.normal_cos must lie in [-1, 1]")
        if min(self.free_range, self.free_weight, self.refine_top, self.tie_margin,
               self.support_weight, self.stay, self.feature_weight) < 0:
            raise UsageError("VerifyConfig.free_range, .free_weight, .refine_top, "
                             ".tie_margin, .support_weight, .stay and .feature_weight must "
                             "not be negative")
        if self.turns < 1:
            raise UsageError("VerifyConfig.turns must be at least 1")
        if self.distance is not None and not self.distance > 0:
            raise UsageError("VerifyConfig.distance must be above 0 (or None)")
        if not 0 < self.feature_share <= 1:
            raise UsageError("VerifyConfig.feature_share must lie in (0, 1]")
        if not self.feature_radius > 0:
            raise UsageError("VerifyConfig.feature_radius must be above 0")
        if not isinstance(self.ranker, str) or not self.ranker:
            raise UsageError("VerifyConfig.ranker must be 'off', 'shipped' or a file's path")
        check_color_rule("VerifyConfig.color_angle", self.color_angle,
                         "VerifyConfig.color_ratio", self.color_ratio)


def check_color_rule(angle_name: str, angle: float | None, ratio_name: str, ratio: float
                     ) -> None:
    """Refuse a colour rule out of range (:func:`colors_agree`'s angle in (0, 180] degrees or
    None, ratio at least 1), naming the setting (:class:`~rio3d.errors.UsageError`)."""
    if angle is not None and not 0 < angle <= 180:
        raise UsageError(f"{angle_name} must lie in (0, 180] degrees (or None)")
    if not ratio >= 1:
        raise UsageError(f"{ratio_name} must be at least 1")


COLOR_FLOOR = 0.05
"""Added to every channel before colours are compared, so that the hue of a near-black
point (mostly sensor noise) weighs little."""


def colors_agree(a: np.ndarray, b: np.ndarray, max_angle_deg: float, max_ratio: float
                 ) -> np.ndarray:
    """Per row, whether two RGB colours (in [0, 1]) agree: the angle between the vectors
    (each channel raised by :data:`COLOR_FLOOR`) at most ``max_angle_deg``, and the ratio of
    their lengths at most ``max_ratio`` either way. Shading and exposure scale a colour, so
    the angle holds under them; the ratio bounds how far."""
    a = np.asarray(a, np.float64) + COLOR_FLOOR
    b = np.asarray(b, np.float64) + COLOR_FLOOR
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    cos = np.einsum("ij,ij->i", a, b) / (na * nb)
    return (cos >= np.cos(np.radians(max_angle_deg))) & \
        (np.abs(np.log(na / nb)) <= np.log(max_ratio))


def refined_first(order: np.ndarray, refine: int, sets: list[int] | None = None
                  ) -> list[int]:
    """The hypotheses to refine: the ``refine`` first of ``order`` (best first) and, with
    ``sets`` (the set of matches each hypothesis came from; ``VerifyConfig.each_set``), the
    best of every set not among them, in the order of their scores."""
    top = [int(i) for i in order[:refine]]
    if sets is not None:
        best_of: dict[int, int] = {}
        for i in order:
            best_of.setdefault(sets[int(i)], int(i))
        top += [i for i in best_of.values() if i not in top]
    return top


def least_turned(scores: np.ndarray, transforms: np.ndarray, still: np.ndarray | None,
                 margin: float, distinct_deg: float = 20.0) -> int:
    """The index of the chosen hypothesis: the best scored, unless another within ``margin``
    of its score turns the object less against ``still`` (the pose of an object that did not
    move) and differs from it in rotation by more than ``distinct_deg`` (a pose and its own
    refinement's neighbours are one pose, not a tie); then the least turned of those, the
    first among equals. ``margin`` 0, or no ``still``: the best score (its first)."""
    s = np.asarray(scores, np.float64)
    best = int(np.argmax(s))
    if margin <= 0 or still is None:
        return best
    R = np.asarray(transforms, np.float64).reshape(-1, 4, 4)[:, :3, :3]
    turn = np.atleast_1d(rotation_angle_deg(np.einsum("ji,njk->nik",
                                                      np.asarray(still)[:3, :3], R)))
    apart = np.atleast_1d(rotation_angle_deg(np.einsum("ji,njk->nik", R[best], R)))
    near = np.flatnonzero((s >= s[best] - margin) & (apart > distinct_deg) &
                          (turn < turn[best]))
    if len(near) == 0:
        return best
    return int(near[int(np.argmin(np.round(turn[near], 6)))])


def hypothesis_scores(transforms: np.ndarray, points: np.ndarray, normals: np.ndarray | None,
                      target_points: np.ndarray, target_normals: np.ndarray | None,
                      threshold: float, cfg: VerifyConfig | None = None,
                      tree: NearestTree | None = None, allowed: np.ndarray | None = None,
                      colors: np.ndarray | None = None,
                      target_colors: np.ndarray | None = None) -> np.ndarray:
    """The score of each hypothesis (higher is better): :func:`hypothesis_terms`' share on
    the surface less ``cfg.free_weight`` times its share in seen free space (the arguments
    are the same)."""
    cfg = cfg or VerifyConfig()
    on, free = hypothesis_terms(transforms, points, normals, target_points, target_normals,
                                threshold, cfg, tree, allowed, colors, target_colors)
    return on - cfg.free_weight * free


def hypothesis_terms(transforms: np.ndarray, points: np.ndarray, normals: np.ndarray | None,
                     target_points: np.ndarray, target_normals: np.ndarray | None,
                     threshold: float, cfg: VerifyConfig | None = None,
                     tree: NearestTree | None = None, allowed: np.ndarray | None = None,
                     colors: np.ndarray | None = None,
                     target_colors: np.ndarray | None = None,
                     also_color: tuple[float, float] | None = None
                     ) -> tuple[np.ndarray, ...]:
    """The two terms of each hypothesis' score: the share of the object's points on the
    rescan's surface (by ``cfg.kernel``; for ``free-space`` only where the normals agree)
    and, for ``free-space``, the share in space the rescan saw empty (zeros for
    ``surface``). With ``also_color = (angle, ratio)``, a third: the share on the surface
    by the same rule but with the colour rule :func:`colors_agree` ``(angle, ratio)`` in
    place of ``cfg.color_angle``'s (zeros where either scan has no colours), from the same
    nearest-neighbour queries.

    Args:
        transforms: ``(H, 4, 4)`` object-to-rescan poses.
        points, normals: the object's points ``(N, 3)`` and unit normals (normals may be None
            for ``surface``).
        target_points, target_normals: the rescan's points and unit normals (normals may be
            None for ``surface``).
        threshold: the distance within which a point is on the rescan's surface (metres).
        tree: a KD-tree of ``target_points`` (built when not given).
        allowed: per target point, whether the object may lie there (the change masks of
            :mod:`rio3d.pose.changes`: not surface of another, unmoved instance); an object
            point counts as on the surface only at an allowed point. None: everywhere.
        colors, target_colors: RGB in [0, 1] of the object's and the rescan's points; with
            ``cfg.color_angle`` set and both given, a point counts as on the surface only
            where the colours agree (:func:`colors_agree`).
    """
    cfg = cfg or VerifyConfig()
    Ts = np.asarray(transforms, dtype=np.float64).reshape(-1, 4, 4)
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n_out = 2 if also_color is None else 3
    if len(P) == 0:
        return tuple(np.zeros(len(Ts)) for _ in range(n_out))
    tree = tree or NearestTree(target_points)
    have_colors = colors is not None and target_colors is not None
    use_color = cfg.color_angle is not None and have_colors
    if have_colors:
        C = np.asarray(colors, np.float64).reshape(-1, 3)
        QC = np.asarray(target_colors, np.float64).reshape(-1, 3)

    def same_color(j: np.ndarray) -> np.ndarray | bool:
        return colors_agree(C, QC[j], cfg.color_angle, cfg.color_ratio) if use_color else True

    tinted: list[float] | None = None if also_color is None else []  # the third term

    def tint(d: np.ndarray, on: np.ndarray, j: np.ndarray) -> float:
        """The share on the surface by the colour rule of ``also_color``."""
        return float(np.mean(weight(d, on & colors_agree(C, QC[j], *also_color)))) \
            if have_colors else 0.0

    def result(*terms: list[float] | None) -> tuple[np.ndarray, ...]:
        return tuple(np.array(t, np.float64).reshape(len(Ts)) for t in terms if t is not None)

    def weight(d: np.ndarray, on: np.ndarray) -> np.ndarray:
        """Each point's count: ``on`` as 1 or 0, or the soft kernel of its distance."""
        if cfg.kernel == "hard":
            return on
        return np.where(on, 1.0 - np.square(np.minimum(d, threshold) / threshold), 0.0)

    if cfg.score == "surface":
        out = []
        for T in Ts:
            d, j = tree.query(apply_transform(T, P), distance_upper_bound=threshold)
            near = d < threshold
            jj = np.where(near, j, 0)
            if allowed is not None:
                near &= np.asarray(allowed)[jj]
            out.append(float(np.mean(weight(d, near & same_color(jj)))))
            if tinted is not None:
                tinted.append(tint(d, near, jj))
        return result(out, [0.0] * len(out), tinted)
    if normals is None or target_normals is None:
        raise UsageError("the free-space score needs the normals of the object and the rescan")
    Q = np.asarray(target_points, dtype=np.float64)
    QN = np.asarray(target_normals, dtype=np.float64)
    N = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    reach = max(cfg.free_range, threshold)
    out, empty = [], []
    for T in Ts:
        moved = apply_transform(T, P)
        d, j = tree.query(moved, distance_upper_bound=reach)
        found = np.isfinite(d)
        jj = np.where(found, j, 0)
        near = found & (d < threshold)
        if allowed is not None:
            near &= np.asarray(allowed)[jj]
        agree = np.einsum("ij,ij->i", N @ T[:3, :3].T, QN[jj]) >= cfg.normal_cos
        signed = np.einsum("ij,ij->i", moved - Q[jj], QN[jj])
        # in front of the surface (mostly along its normal, not past its edge)
        free = found & ~near & (signed > threshold) & (signed >= np.sqrt(0.5) * d)
        on = near & agree & same_color(jj)
        out.append(float(np.mean(weight(d, on))))
        empty.append(float(np.mean(free)))
        if tinted is not None:
            tinted.append(tint(d, near & agree, jj))
    return result(out, empty, tinted)


def stay_hypotheses(points: np.ndarray, alignment: np.ndarray, target_points: np.ndarray,
                    target_normals: np.ndarray, distance: float, source: np.ndarray,
                    target: np.ndarray, threshold: float, tree: NearestTree | None = None,
                    pivot: str = "centroid") -> list[tuple[np.ndarray, np.ndarray]]:
    """Two hypotheses that need no matches: ``alignment`` (the reference-to-rescan pose of
    an object that did not move, :mod:`rio3d.pose.changes`) and the same pose refined by
    point-to-plane ICP of the object's ``points`` within ``distance`` (15 iterations, about
    ``pivot``), where an object nudged by a few centimetres lies. Real objects often move
    little (3RScan's change figures: a quarter of the moved objects turn by under 5
    degrees), and RANSAC needs matches that such an object, next to what it was moved
    against, may not get. Each comes as ``(transform, mask of the putative matches
    source[i] -> target[i] within threshold of where it puts them)``, as RANSAC's do."""
    still = np.asarray(alignment, np.float64)
    nudged, _ = icp_refine(points, target_points, target_normals, still, distance, 15,
                           tree=tree, pivot=pivot)
    return [(T, agreeing_matches(T, source, target, threshold)) for T in (still, nudged)]


def agreeing_matches(transform: np.ndarray, source: np.ndarray, target: np.ndarray,
                     threshold: float) -> np.ndarray:
    """Per putative match ``source[i] -> target[i]``, whether ``transform`` puts the source
    point within ``threshold`` of its target (strictly, as RANSAC counts its inliers)."""
    src = np.asarray(source, np.float64).reshape(-1, 3)
    tgt = np.asarray(target, np.float64).reshape(-1, 3)
    return np.linalg.norm(apply_transform(transform, src) - tgt, axis=1) < threshold


def match_support(transforms: np.ndarray, source: np.ndarray, target: np.ndarray,
                  threshold: float) -> np.ndarray:
    """Per pose, the share of the distinct object keypoints among ``source`` that have at
    least one putative match ``source[i] -> target[i]`` within ``threshold`` of where the
    pose puts them: how much of the descriptors' evidence a pose agrees with. A keypoint
    matched in several views or to several rescan keypoints counts once."""
    Ts = np.asarray(transforms, np.float64).reshape(-1, 4, 4)
    src = np.asarray(source, np.float64).reshape(-1, 3)
    tgt = np.asarray(target, np.float64).reshape(-1, 3)
    if len(src) == 0:
        return np.zeros(len(Ts))
    _, which = np.unique(src, axis=0, return_inverse=True)
    which = which.ravel()
    n = int(which.max()) + 1
    out = np.empty(len(Ts))
    for h, T in enumerate(Ts):
        close = agreeing_matches(T, src, tgt, threshold)
        out[h] = np.count_nonzero(np.bincount(which[close], minlength=n)) / n
    return out


FEATURE_SAMPLE = 2048
"""At most this many rescan keypoints, evenly spaced in their order, give each object
keypoint's feature-distance quantile in :func:`feature_agreement`."""


def feature_quantiles(features: np.ndarray, target_features: np.ndarray, share: float = 0.1
                      ) -> np.ndarray:
    """Per object keypoint, the squared feature distance below which a rescan keypoint is
    among the ``share`` nearest to it in feature space (:func:`feature_agreement`'s rule),
    taken over at most :data:`FEATURE_SAMPLE` rescan keypoints, evenly spaced. It does not
    depend on the pose, so it is computed once per object."""
    F = np.asarray(features, np.float64).reshape(len(features), -1)
    G = np.asarray(target_features)
    sample = G[np.unique(np.linspace(0, len(G) - 1, min(len(G), FEATURE_SAMPLE))
                         .astype(np.int64))].astype(np.float64).reshape(-1, F.shape[1])
    k = max(1, int(np.ceil(share * len(sample))))
    # squared distances by one matrix product (a learned feature has 512 values)
    squared = np.einsum("ij,ij->i", F, F)[:, None] + np.einsum("ij,ij->i", sample, sample) \
        - 2.0 * (F @ sample.T)
    return np.partition(squared, k - 1, axis=1)[:, k - 1]


def feature_agreement(transforms: np.ndarray, keypoints: np.ndarray, features: np.ndarray,
                      target_keypoints: np.ndarray, target_features: np.ndarray,
                      share: float = 0.1, radius: float = 0.04,
                      tree: NearestTree | None = None,
                      quantiles: np.ndarray | None = None) -> np.ndarray:
    """Per pose, the share of the object's keypoints whose descriptor agrees with the
    rescan's where the pose puts them.

    Each object keypoint is moved by the pose; the nearest rescan keypoint within ``radius``
    of it is where it lands. It agrees where the Euclidean distance between the two features
    is at most the ``share`` quantile of its distances to the rescan's features (taken over
    at most :data:`FEATURE_SAMPLE` rescan keypoints, evenly spaced: :func:`feature_quantiles`),
    so that the rule means the same for every descriptor whatever the scale of its features.
    A keypoint that lands on no rescan keypoint does not agree. A pose and its half turn,
    which the geometry of a nearly symmetric object scores alike, differ here wherever the
    descriptors see more than a few centimetres.

    Args:
        transforms: ``(H, 4, 4)`` object-to-rescan poses.
        keypoints, features: the object's keypoints ``(N, 3)`` and their features ``(N, D)``.
        target_keypoints, target_features: the rescan keypoints the object may land on
            ``(M, 3)`` and their features ``(M, D)`` (the same descriptor's).
        share: the quantile, in (0, 1].
        radius: metres.
        tree: a KD-tree of ``target_keypoints`` (built when not given).
        quantiles: :func:`feature_quantiles` of these features and ``share``, when already
            computed.
    """
    Ts = np.asarray(transforms, np.float64).reshape(-1, 4, 4)
    P = np.asarray(keypoints, np.float64).reshape(-1, 3)
    Q = np.asarray(target_keypoints, np.float64).reshape(-1, 3)
    if len(P) == 0 or len(Q) == 0:
        return np.zeros(len(Ts))
    F = np.asarray(features, np.float64).reshape(len(P), -1)
    G = np.asarray(target_features).reshape(len(Q), -1)  # rows cast to float64 as needed
    if quantiles is None:
        quantiles = feature_quantiles(F, G, share)
    tree = tree or NearestTree(Q)
    out = np.empty(len(Ts))
    for h, T in enumerate(Ts):
        d, j = tree.query(apply_transform(T, P), distance_upper_bound=radius)
        found = np.isfinite(d)
        diff = F - G[np.where(found, j, 0)].astype(np.float64)
        out[h] = float(np.mean(found & (np.einsum("ij,ij->i", diff, diff) <= quantiles)))
    return out


@dataclass
class FeatureEvidence:
    """What the verifier's feature agreement (``VerifyConfig.feature_weight``) reads of one
    object: its keypoints and their (unturned) features, and the rescan keypoints it may be
    matched to with theirs, one array per descriptor. The rescan keypoints' tree and each
    descriptor's quantiles are made once, for all poses scored.

    ``views`` (``VerifyConfig.feature_views = "nearest"``): per descriptor, every view of
    the object's features, view ``i`` that of the object turned about the vertical by
    ``offsets[d] + 2 pi i / len(views[d])`` radians (a learned descriptor's
    ``compute_turned``); each pose then reads the view nearest its own turn
    (:func:`nearest_view`). Empty: the unturned ``features`` for every pose."""

    keypoints: np.ndarray
    features: tuple[np.ndarray, ...]
    target_keypoints: np.ndarray
    target_features: tuple[np.ndarray, ...]
    views: tuple[tuple[np.ndarray, ...], ...] = ()
    offsets: tuple[float, ...] = ()
    _tree: NearestTree | None = field(default=None, init=False, repr=False)
    _quantiles: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.views and (len(self.views) != len(self.features)
                           or len(self.offsets) != len(self.views)):
            raise ValueError("FeatureEvidence: one tuple of views and one offset per "
                             "descriptor")

    def agreement(self, transforms: np.ndarray, share: float, radius: float) -> np.ndarray:
        """Per pose, :func:`~rio3d.pose.verify.feature_agreement`, averaged over the
        descriptors of a combination (with ``views``, each pose by its nearest view)."""
        Ts = np.asarray(transforms, np.float64).reshape(-1, 4, 4)
        if len(self.target_keypoints) == 0 or len(self.keypoints) == 0 or not self.features:
            return np.zeros(len(Ts))
        if self._tree is None:
            self._tree = NearestTree(self.target_keypoints)
        out = []
        for d, g in enumerate(self.target_features):
            views = self.views[d] if self.views else (self.features[d],)
            which = nearest_view(Ts, len(views), self.offsets[d] if self.views else 0.0)
            row = np.zeros(len(Ts))
            for v in np.unique(which):
                if (d, int(v), share) not in self._quantiles:
                    self._quantiles[d, int(v), share] = feature_quantiles(views[v], g, share)
                at = which == v
                row[at] = feature_agreement(Ts[at], self.keypoints, views[v],
                                            self.target_keypoints, g, share, radius,
                                            self._tree, self._quantiles[d, int(v), share])
            out.append(row)
        return np.mean(out, axis=0)


def nearest_view(transforms: np.ndarray, views: int, offset: float = 0.0) -> np.ndarray:
    """Per pose ``(H, 4, 4)``, the index of the view (of ``views``, view ``i`` the object
    turned by ``offset + 2 pi i / views`` radians about the vertical) nearest the pose's own
    turn about the vertical (:func:`~rio3d.geometry.rotations.yaw_rad`); a pose exactly
    half-way between two views takes the later. One view: all 0."""
    Ts = np.asarray(transforms, np.float64).reshape(-1, 4, 4)
    if views <= 1:
        return np.zeros(len(Ts), np.int64)
    yaw = np.array([yaw_rad(T[:3, :3]) for T in Ts]) - offset
    return np.floor(np.mod(yaw / (2 * np.pi / views) + 0.5, views)).astype(np.int64) % views
