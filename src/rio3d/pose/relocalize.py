"""Re-localizing the objects of a segmented reference scan in a rescan (paper, section 4.4).

For a (reference, rescan) pair: Harris keypoints and descriptors of the whole rescan once;
then, for each object of the reference, keypoints on its labelled vertices, their
descriptors, k-nearest-neighbour matches into the rescan's (by default only among rescan
keypoints of the object keypoint's colour, :class:`MatchColorConfig`), RANSAC and Kabsch on
the inliers, the verifier's choice and ICP. The result is the object's reference-to-rescan
transform, the quantity the benchmark scores.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from rio3d.descriptors.base import Descriptor, has_turned_views
from rio3d.descriptors.store import FeatureStore, feature_key
from rio3d.errors import UsageError
from rio3d.geometry.icp import icp_refine_many
from rio3d.geometry.rotations import yaw_rad
from rio3d.geometry.transforms import apply_transform, turn_about
from rio3d.pose.changes import UNEXPLAINED, SceneChanges
from rio3d.pose.config import RelocalizerConfig
from rio3d.pose.matching import gated_match_sets, pooled_views, squared_norms
from rio3d.pose.ranker import (
    RANKER_COLOR_ANGLE,
    RANKER_COLOR_RATIO,
    load_ranker,
    pose_features,
)
from rio3d.pose.ransac import ransac_sets
from rio3d.pose.search import SearchConfig, search_field, search_hypotheses
from rio3d.pose.verify import (
    FeatureEvidence,
    hypothesis_terms,
    least_turned,
    match_support,
    refined_first,
    stay_hypotheses,
)
from rio3d.utils.timing import Timer
from rio3d.volumes.keypoints import (
    capped_rows,
    detect_keypoints,
    object_keypoints,
    uniform_keypoints,
)
from rio3d.volumes.scene import SceneGeometry


@dataclass
class ObjectPose:
    """The estimated pose of one object."""

    instance: int
    transform: np.ndarray
    inliers: int
    matches: int
    keypoints: int
    fitness: float = 0.0
    """ICP fitness (share of the object's points near the rescan), 0 without ICP."""
    coarse_transform: np.ndarray | None = field(default=None, repr=False)
    """The pose before refinement (the chosen RANSAC hypothesis); None where not recorded."""
    correspondences: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    """The putative matches RANSAC saw, ``(object keypoints, rescan keypoints)`` row for row."""
    scored: np.ndarray | None = field(default=None, repr=False)
    """The poses the verifier chose among, ``(K, 4, 4)``: refined by ICP (with
    ``VerifyConfig.keep_coarse``, also the hypotheses before it); None without any."""
    scored_features: np.ndarray | None = field(default=None, repr=False)
    """With ``VerifyConfig.record`` or a ranker, the ranker's inputs for each of ``scored``
    ``(K, len(rio3d.pose.ranker.FEATURES))``; None otherwise (and with the search)."""
    chosen: int | None = None
    """The index in ``scored`` of the pose chosen; None without hypotheses."""

    @property
    def score(self) -> float:
        """Confidence: the number of RANSAC inliers (plus the ICP fitness, in [0, 1])."""
        return float(self.inliers) + self.fitness


@dataclass
class TargetIndex:
    """The rescan's keypoints and their features, computed once per rescan, with the
    geometry they came from (what refinement and re-ranking fit against). A combination of
    descriptors has one feature array per descriptor, on the same keypoints."""

    keypoints: np.ndarray
    features: np.ndarray
    """The features of the (first) descriptor."""
    geometry: SceneGeometry
    more_features: tuple[np.ndarray, ...] = ()
    """The features of the other descriptors of a combination, in order."""
    changes: SceneChanges | None = None
    """What the reference explains of this rescan (:mod:`rio3d.pose.changes`), set by the
    caller that knows the reference; None: no masks."""
    described: np.ndarray | None = None
    """The sorted rows of ``keypoints`` whose features are held, in that order (the feature
    arrays have one row each); None: every keypoint's. Objects are matched only to these."""
    aligned: tuple[SceneGeometry, np.ndarray] | None = None
    """With ``cfg.learned_align="room"``, the reference turned by the pair's room turn less its
    nearest quarter turn, and that turn's rotation (:func:`rio3d.pose.pipeline.aligned_source`):
    the learned descriptors' turned views are described there. None: from the reference."""

    _colors: dict = field(default_factory=dict, repr=False)

    @property
    def all_features(self) -> tuple[np.ndarray, ...]:
        return (self.features, *self.more_features)

    def keypoint_colors(self, radius: float) -> np.ndarray | None:
        """The keypoints' mean colours within ``radius`` (computed once), or None where the
        rescan has no colours (:meth:`SceneGeometry.mean_colors`). Only the described
        keypoints, the only ones matched, get one (NaN elsewhere)."""
        if radius not in self._colors:
            rows = self.described
            found = self.geometry.mean_colors(self.keypoints if rows is None
                                              else self.keypoints[rows], radius)
            if found is not None and rows is not None:  # NaN where not described
                full = np.full((len(self.keypoints), 3), np.nan)
                full[rows] = found
                found = full
            self._colors[radius] = found
        return self._colors[radius]


class Relocalizer:
    """The pipeline for one descriptor, or for a combination of several.

    A combination describes the same keypoints with each descriptor, matches each on its
    own, runs RANSAC on each descriptor's matches, and lets the verification choose among
    all their hypotheses together (``combine="hypotheses"``), or runs one RANSAC on the
    union of the matches (``combine="matches"``).

    Example:
        >>> reloc = Relocalizer(make_descriptor("fpfh"))          # doctest: +SKIP
        >>> target = reloc.index_target(rescan_geometry)           # doctest: +SKIP
        >>> pose = reloc.localize(reference_geometry, points, target, instance=7)  # +SKIP
    """

    def __init__(self, descriptor: Descriptor | Sequence[Descriptor],
                 cfg: RelocalizerConfig | None = None, timer: Timer | None = None,
                 search: SearchConfig | None = None, store: FeatureStore | None = None
                 ) -> None:
        self.descriptors = list(descriptor) if isinstance(descriptor, (list, tuple)) \
            else [descriptor]
        if not self.descriptors and search is None:
            raise UsageError("a Relocalizer needs at least one descriptor or the search")
        self.descriptor = self.descriptors[0] if self.descriptors else None
        self.cfg = cfg or RelocalizerConfig()
        self.cfg.validate()
        self.timer = timer or Timer()
        self.search = search
        """The correspondence-free search (:mod:`rio3d.pose.search`), whose hypotheses join
        the descriptors' for the verification; None: descriptors only."""
        if search is not None:
            search.validate()
        self.store = store
        """The feature store between runs (:mod:`rio3d.descriptors.store`); None: computed."""
        self.ranker = load_ranker(self.cfg.verify.ranker)
        """The learned choice among the refined poses (:mod:`rio3d.pose.ranker`); None:
        the best score wins."""

    def target_keypoints(self, target: SceneGeometry, capped: bool = True) -> np.ndarray:
        """The keypoints of a whole rescan (none for the search alone, which describes
        nothing); uniform ones at most ``max_target`` unless not ``capped`` (the caller then
        caps the rows it describes, :meth:`index_target`)."""
        kc = self.cfg.keypoints
        if not self.descriptors:
            return np.zeros((0, 3))
        with self.timer("keypoints"):
            if kc.method == "uniform":
                return uniform_keypoints(target.vertices, kc.target_spacing,
                                         kc.max_target if capped else None)
            return detect_keypoints(target.keypoint_volume(), target.response(),
                                    self.cfg.geometry.harris, max_points=kc.max_target)

    def index_target(self, target: SceneGeometry, keypoints: np.ndarray | None = None,
                     rows: np.ndarray | None = None) -> TargetIndex:
        """Keypoints and features of a rescan.

        Args:
            target: the rescan's geometry.
            keypoints: its keypoints (default: :meth:`target_keypoints`).
            rows: describe only these rows of the keypoints (the ones the objects may be
                matched to, :meth:`~rio3d.pose.changes.SceneChanges.allowed_rows`), at most
                ``max_target`` of them (a seeded random choice beyond); objects are matched
                only to described keypoints. A descriptor that reads the volumes then
                builds them only around those rows (the same features). Default: every
                keypoint.
        """
        kp = self.target_keypoints(target) if keypoints is None else np.asarray(keypoints)
        if not self.descriptors:
            return TargetIndex(kp, np.zeros((len(kp), 0), np.float32), target)
        held = None
        if rows is not None:
            held = np.unique(np.asarray(rows, np.int64))
            held = held[capped_rows(len(held), self.cfg.keypoints.max_target)]
        pts = kp if held is None else kp[held]
        if held is not None and any(getattr(d, "reads_volumes", False)
                                    for d in self.descriptors):
            target.restrict_volumes(pts)  # the volumes only where these patches read them
        feats = [self._describe(d, target, pts) for d in self.descriptors]
        return TargetIndex(kp, feats[0], target, tuple(feats[1:]), described=held)

    @staticmethod
    def _target_rows(target: TargetIndex, instance: int) -> np.ndarray | None:
        """The rows of the target keypoints an object may be matched to: described, and (with
        the change masks) where ``instance`` may lie; None: all of them."""
        rows = None
        if target.changes is not None:
            rows = np.flatnonzero(target.changes.allowed_keypoints(instance))
        if target.described is not None:
            rows = target.described if rows is None else \
                np.intersect1d(rows, target.described, assume_unique=True)
        return rows

    @staticmethod
    def _target_features(target: TargetIndex, rows: np.ndarray | None
                         ) -> tuple[np.ndarray, ...]:
        """Each descriptor's features of the (described) target keypoints ``rows``."""
        if rows is None:
            return target.all_features
        pos = rows if target.described is None else np.searchsorted(target.described, rows)
        return tuple(f[pos] for f in target.all_features)

    def _describe(self, descriptor: Descriptor, scene: SceneGeometry, kp: np.ndarray
                  ) -> np.ndarray:
        """Features of ``kp``: computed (timed as ``descriptors``, counted as described), or
        reused (timed as ``feature_cache``, counted apart): from the scene's memory where
        this process described the same points of the same scan with the same descriptor
        before (an object of a reference in its next rescan), else from the feature store."""

        def compute() -> np.ndarray:
            return descriptor.compute(scene, kp)

        return self._fetch(descriptor, scene, kp, None, compute,
                           lambda: self.store.features(descriptor, scene, kp, compute),
                           len(kp))

    def _describe_turned(self, descriptor: Descriptor, scene: SceneGeometry, kp: np.ndarray,
                         quarter_turns: list[int]) -> list[np.ndarray]:
        """Features of ``kp`` with their patches turned by each of ``quarter_turns``, timed,
        counted and reused as :meth:`_describe`'s (each turn's keypoints count)."""

        def compute() -> list[np.ndarray]:
            return descriptor.compute_turned(scene, kp, quarter_turns)

        return self._fetch(descriptor, scene, kp, {"quarter_turns": [int(q) for q in
                                                                     quarter_turns]},
                           compute,
                           lambda: self.store.turned_features(descriptor, scene, kp,
                                                              quarter_turns, compute),
                           len(quarter_turns) * len(kp))

    def _fetch(self, descriptor: Descriptor, scene: SceneGeometry, kp: np.ndarray,
               variant: object, compute: Callable[[], object],
               from_store: Callable[[], tuple[object, bool]], count: int):
        """``compute()``'s features, or the same features kept in ``scene.cache`` (under the
        feature store's own key, :func:`~rio3d.descriptors.store.feature_key`), or
        ``from_store()``'s ``(features, was_read)`` with a store; timed and counted
        (``count`` keypoints)."""
        t = time.perf_counter()
        digest = feature_key(descriptor, scene, kp, variant)
        key = None if digest is None else ("features", digest)
        if key is not None and key in scene.cache:
            feats, read = scene.cache[key], True
        elif self.store is None:
            feats, read = compute(), False
        else:
            feats, read = from_store()
        if key is not None:
            scene.cache[key] = feats
        self.timer.add("feature_cache" if read else "descriptors", time.perf_counter() - t,
                       count)
        return feats

    def object_keypoints(self, source: SceneGeometry, object_points: np.ndarray) -> np.ndarray:
        """Keypoints of one object, from its labelled points."""
        kc = self.cfg.keypoints
        with self.timer("keypoints"):
            if kc.method == "uniform":
                return uniform_keypoints(object_points, kc.source_spacing, kc.max_source)
            return object_keypoints(source.keypoint_volume(), source.response(), object_points,
                                    self.cfg.geometry.harris)

    def localize(self, source: SceneGeometry, object_points: np.ndarray, target: TargetIndex,
                 instance: int = 0) -> ObjectPose:
        """The pose of one object of ``source`` (given by its points) in the indexed target."""
        kp, matches, evidence, weights = self.matches_and_evidence(source, object_points,
                                                                   target, instance)
        return self.estimate_pose(source, object_points, matches, target.geometry, instance,
                                  keypoints=len(kp), changes=target.changes,
                                  evidence=evidence, weights=weights or None)

    def correspondences(self, source: SceneGeometry, object_points: np.ndarray,
                        target: TargetIndex, instance: int = 0
                        ) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
        """The object's keypoints and, per set of matches (descriptor, view, hub penalty),
        ``(object points matched, rescan points matched)``: only rescan keypoints where
        ``instance`` may lie (the target's change masks) and of the object keypoint's
        colour (``cfg.match_color``, :class:`MatchColorConfig`)."""
        return self.matches_and_evidence(source, object_points, target, instance)[:2]

    def matches_and_evidence(self, source: SceneGeometry, object_points: np.ndarray,
                             target: TargetIndex, instance: int = 0
                             ) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]],
                                        FeatureEvidence | None, list[np.ndarray]]:
        """:meth:`correspondences`, the features the verifier's feature agreement reads
        (:class:`FeatureEvidence`; None unless ``cfg.verify.feature_weight`` is above 0),
        and with ``cfg.match_weights`` each set's weights (:func:`gated_matches`; else [])."""
        if not self.descriptors:
            return np.zeros((0, 3)), [], None, []
        kp = self.object_keypoints(source, object_points)
        rows = self._target_rows(target, instance)
        mc = self.cfg.match_color
        kc = tc = None
        if mc.angle is not None:
            with self.timer("matching"):  # the gate's colours are part of matching
                kc = source.mean_colors(kp, mc.radius)
                tc = target.keypoint_colors(mc.radius) if kc is not None else None
        gated = kc is not None and tc is not None
        spread = self.cfg.match_spread
        k = max(self.cfg.k, mc.neighbours) if gated or spread > 0 else self.cfg.k
        out: list[tuple[np.ndarray, np.ndarray]] = []
        weights: list[np.ndarray] = []
        target_features = self._target_features(target, rows)
        unturned: list[np.ndarray] = []
        every: list[tuple[tuple[np.ndarray, ...], float]] = []  # views, offset: "nearest"
        wants_evidence = self._wants_pose_features() or self.cfg.verify.feature_weight > 0
        hubs = (0.0, self.cfg.match_hubs) if self.cfg.match_hubs > 0 else (0.0,)
        for d, tf in zip(self.descriptors, target_features, strict=True):
            learned = has_turned_views(d)
            context = self.cfg.learned_context if learned else "scene"
            part = source.part(object_points) if context != "scene" else None
            views = []
            if part is None or context == "both":
                aligned = target.aligned if learned else None
                views = self._views(d, source, kp, aligned)
                # the verifier's evidence: the unturned features of the scan as it is
                first = views[0]
                if aligned is not None and wants_evidence:
                    first = self._describe(d, source, kp)
                unturned.append(first)
                every.append((tuple(views), 0.0 if aligned is None else yaw_rad(aligned[1])))
                views = pooled_views(views, self.cfg.learned_pool)
            if part is not None:
                of_part = self._views(d, part, kp, None)
                if context == "object":
                    unturned.append(of_part[0])
                    every.append((tuple(of_part), 0.0))
                views += pooled_views(of_part, self.cfg.learned_pool)
            with self.timer("matching"):
                tf_sq = squared_norms(tf)  # (once for every view)
            found = []  # per view, its plain set and (match_hubs) its hub-penalised one
            for feats in views:
                with self.timer("matching"):
                    found.append(gated_match_sets(
                        feats, tf, k, self.cfg.k, target.keypoints, rows,
                        (kc, tc, mc.angle, mc.ratio) if gated else None, spread,
                        self.cfg.mutual, self.cfg.match_weights != "off", tf_sq, hubs))
            for si, ti, w in (f[j] for j in range(len(hubs)) for f in found):  # plain first
                if w is not None:
                    weights.append(w)
                out.append((kp[si], target.keypoints[ti]))
        evidence = None
        if wants_evidence:
            near = tuple(zip(*every, strict=True)) \
                if self.cfg.verify.feature_views == "nearest" else ()
            evidence = FeatureEvidence(kp, tuple(unturned), target.keypoints if rows is None
                                       else target.keypoints[rows], target_features, *near)
        return kp, out, evidence, weights

    def _views(self, d: Descriptor, scene: SceneGeometry, kp: np.ndarray,
               aligned: tuple[SceneGeometry, np.ndarray] | None) -> list[np.ndarray]:
        """The features of each view of ``kp`` in ``scene``: the unturned first, then (a
        learned descriptor, ``cfg.learned_turns``) the turned ones; with ``aligned`` (the
        turned reference and its turn), every turn described there."""
        turns = self.cfg.learned_turns if has_turned_views(d) else 1
        if aligned is not None:
            return self._describe_turned(d, aligned[0], kp @ aligned[1].T,
                                         [4 * q // turns for q in range(turns)])
        views = [self._describe(d, scene, kp)]
        if turns > 1:
            views += self._describe_turned(d, scene, kp, [4 * q // turns for q in range(1, turns)])
        return views

    def _wants_pose_features(self) -> bool:
        """Whether the verifier computes the ranker's inputs (for the ranker, or kept)."""
        return self.ranker is not None or self.cfg.verify.record

    def estimate_pose(self, source: SceneGeometry, object_points: np.ndarray,
                      matches: Sequence[tuple[np.ndarray, np.ndarray]],
                      geometry: SceneGeometry, instance: int = 0,
                      keypoints: int = 0, changes: SceneChanges | None = None,
                      evidence: FeatureEvidence | None = None,
                      weights: list[np.ndarray] | None = None) -> ObjectPose:
        """The pose stage, shared by every descriptor: RANSAC on each set of matches
        ``src[i] -> tgt[i]`` (one set per descriptor, or per descriptor and turn with
        ``cfg.learned_turns``), the choice among the hypotheses (``cfg.verify``) and the
        refinement against the rescan ``geometry``; with ``changes``, the verifier counts
        only rescan surface where the object may lie; with ``evidence`` (and
        ``cfg.verify.feature_weight``), the refined poses' feature agreement adds to their
        scores; with ``weights`` (one array per set of matches, and ``cfg.match_weights``),
        RANSAC weighs each match by them."""
        cfg = self.cfg
        sets = [(np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64)
                 .reshape(-1, 3)) for a, b in matches]
        src = np.concatenate([a for a, _ in sets] + [np.zeros((0, 3))])
        tgt = np.concatenate([b for _, b in sets] + [np.zeros((0, 3))])
        weights = weights if weights and sets and cfg.match_weights != "off" else None
        if cfg.combine == "matches" and sets:
            sets = [(src, tgt)]
            weights = None if weights is None else [np.concatenate(weights)]
        with self.timer("ransac"):
            results = ransac_sets(sets, cfg.ransac, instance, cfg.candidates,
                                  cfg.pooled_inliers, weights, cfg.match_weights)
        first_T = results[0].transform if results else np.eye(4)
        pose = ObjectPose(instance, first_T, results[0].num_inliers if results else 0,
                          len(src), keypoints, 0.0, first_T.copy(), (src, tgt))
        found = [(j, c) for j, r in enumerate(results) if r.success for c in r.candidates]
        cands, sets = [c for _, c in found], [j for j, _ in found]  # and each one's match set
        obj = uniform_keypoints(object_points, cfg.geometry.cloud_voxel)
        if cfg.verify.stay > 0 and changes is not None:  # where it was, or nudged
            with self.timer("refine"):
                stay = stay_hypotheses(obj, changes.alignment, *geometry.cloud(),
                                       cfg.verify.stay, src, tgt, cfg.ransac.threshold,
                                       geometry.cloud_tree(), cfg.icp_pivot)
            cands, sets = cands + stay, sets + [-1] * len(stay)  # (a set of their own)
        obj_n = source.normals_at(obj) if cfg.verify.score == "free-space" else None
        allowed = None if changes is None else changes.allowed_cloud(int(instance))
        searched = []
        if self.search is not None:
            tree = geometry.cloud_tree()
            pts, nrm = geometry.cloud()
            with self.timer("search"):
                # with the change masks, only surface no reference instance explains
                field = search_field(geometry, self.search, None if changes is None else
                                     changes.cloud_labels == UNEXPLAINED)
                searched = [(T, np.zeros(0, bool)) for T in
                            search_hypotheses(obj, field, pts, nrm, self.search, tree)]
        obj_c = source.colors_at(obj) if cfg.verify.color_angle is not None or \
            self._wants_pose_features() else None
        still = None if changes is None else changes.alignment
        votes = (src, tgt) if cfg.verify.support_weight > 0 and len(src) else None
        chosen = self._choose(cands, obj, obj_n, geometry, allowed, obj_c, still, votes,
                              evidence, (src, tgt), sets)
        found = None
        if searched:
            found = self._choose(searched, obj, obj_n, geometry, allowed, obj_c, still, votes,
                                 evidence, (src, tgt))
            # the search's pose replaces the descriptors' only when clearly better
            if chosen is None or found[3] > chosen[3] + self.search.margin:
                chosen, found = found, chosen
        if chosen is None:
            return pose
        pose.scored = np.concatenate([c[4] for c in (chosen, found) if c is not None])
        pose.chosen = chosen[6]
        pose.scored_features = chosen[5] if found is None else None
        coarse, inliers, (pose.transform, pose.fitness) = chosen[:3]
        pose.coarse_transform = coarse.copy()
        pose.inliers = inliers
        return pose

    def _choose(self, cands: list[tuple[np.ndarray, np.ndarray]], obj: np.ndarray,
                obj_n: np.ndarray | None, geometry: SceneGeometry,
                allowed: np.ndarray | None = None, source_colors: np.ndarray | None = None,
                still: np.ndarray | None = None,
                votes: tuple[np.ndarray, np.ndarray] | None = None,
                evidence: FeatureEvidence | None = None,
                matches: tuple[np.ndarray, np.ndarray] | None = None,
                sets: list[int] | None = None) -> tuple | None:
        """The verifier's choice among hypotheses ``(transform, inlier mask)`` and its
        refinement: ``(coarse transform, inliers, (refined transform, ICP fitness), score
        of the refined pose, every refined pose it chose among (K, 4, 4), their ranker
        inputs (K, F) or None, the index chosen)``, or None without hypotheses.
        ``source_colors``: the colours of ``obj``'s points, for the verifier's colour check;
        ``still``: the pair's alignment, which near ties are broken against
        (``cfg.verify.tie_margin``); ``votes``: the putative matches ``(object points,
        rescan points)`` whose support adds to the refined poses' scores
        (``cfg.verify.support_weight``, :func:`~rio3d.pose.verify.match_support`);
        ``evidence``: the features whose agreement adds to them (``cfg.verify.
        feature_weight``, :class:`FeatureEvidence`); ``matches``: all the putative matches,
        which the ranker's ``support`` reads; ``sets``: each hypothesis's set of matches
        (``cfg.verify.each_set``). A ranker (``cfg.verify.ranker``) chooses among the
        refined poses; the returned score is still the verifier's."""
        if not cands:
            return None
        cfg = self.cfg
        tree = geometry.cloud_tree()
        pts, nrm = geometry.cloud()
        vc = cfg.verify
        thr = vc.distance or cfg.ransac.threshold

        colors = target_colors = None
        if vc.color_angle is not None:
            colors, target_colors = source_colors, geometry.cloud_colors()

        def score_terms(Ts: list[np.ndarray], also_color: bool = False
                        ) -> tuple[np.ndarray, ...]:
            """The score's two terms, and with ``also_color`` the ranker's colour term (the
            same queries; the colours then come even without ``vc.color_angle``)."""
            c, tc, rule = colors, target_colors, None
            if also_color:  # the gate still reads them only with vc.color_angle
                c, tc = source_colors, geometry.cloud_colors()
                rule = (RANKER_COLOR_ANGLE, RANKER_COLOR_RATIO)
            with self.timer("ransac"):
                return hypothesis_terms(np.stack(Ts), obj, obj_n, pts, nrm, thr, vc, tree,
                                        allowed, c, tc, rule)

        def scores(Ts: list[np.ndarray]) -> np.ndarray:
            on, free = score_terms(Ts)
            return on - vc.free_weight * free

        icp = cfg.refine == "icp"
        ranked = icp and self._wants_pose_features() and not vc.keep_coarse
        first = scores([T for T, _ in cands]) if len(cands) > 1 or self.search or ranked \
            else None
        # the hypotheses refined before the choice (by default only the best-scored one)
        many = icp and vc.refine_top > 0 and len(cands) > 1
        order = np.argsort(-first, kind="stable") if first is not None else np.zeros(1, int)
        top = refined_first(order, vc.refine_top if many else 1, sets if many and vc.each_set
                            else None)
        tried = [(i, cands[i][0]) for i in top]
        if icp and vc.turns > 1:  # each refined hypothesis also turned about the vertical
            centre = obj.mean(axis=0)[None]
            tried = [(i, turn_about(apply_transform(T, centre)[0],
                                    2 * np.pi * k / vc.turns) @ T)
                     for i, T in tried for k in range(vc.turns)]
        fits = [(T, 0.0) for _, T in tried]
        again = None if first is None else first[top]
        if icp:
            with self.timer("refine"):
                fits = icp_refine_many(obj, pts, nrm, [T for T, _ in fits], cfg.icp_distance,
                                       tree=tree, pivot=cfg.icp_pivot, hold=cfg.icp_hold)
            if len(fits) > 1 or self.search is not None or ranked:  # score them again
                on, free, *colored = score_terms([T for T, _ in fits], ranked)
                again = on - vc.free_weight * free
                if votes is not None:
                    with self.timer("ransac"):
                        again = again + vc.support_weight * match_support(
                            np.stack([T for T, _ in fits]), *votes, cfg.ransac.threshold)
                if evidence is not None and vc.feature_weight > 0:
                    with self.timer("ransac"):
                        again = again + vc.feature_weight * evidence.agreement(
                            np.stack([T for T, _ in fits]), vc.feature_share,
                            vc.feature_radius)
        features = None
        if ranked:
            features = self._pose_features(cands, top, tried, fits, obj, on, free,
                                           colored[0], first, still, matches, evidence)
        if vc.keep_coarse and icp and first is not None and again is not None:
            # the hypotheses as RANSAC fitted them, with their scores before refinement
            tried = tried + [(i, cands[i][0]) for i in top]
            fits = fits + [(cands[i][0], 0.0) for i in top]
            again = np.concatenate([again, first[top]])
        b = 0
        if self.ranker is not None and features is not None:
            b = self.ranker.choose(features)
        elif again is not None and len(fits) > 1:
            b = least_turned(again, np.stack([T for T, _ in fits]), still, vc.tie_margin)
        score = float(again[b]) if again is not None else 0.0
        i, coarse = tried[b]
        return (coarse, int(cands[i][1].sum()), fits[b], score, np.stack([T for T, _ in fits]),
                features, b)

    def _pose_features(self, cands: list[tuple[np.ndarray, np.ndarray]], top: list[int],
                       tried: list[tuple[int, np.ndarray]],
                       fits: list[tuple[np.ndarray, float]], obj: np.ndarray,
                       on: np.ndarray, free: np.ndarray, colored: np.ndarray,
                       first: np.ndarray,
                       still: np.ndarray | None,
                       matches: tuple[np.ndarray, np.ndarray] | None,
                       evidence: FeatureEvidence | None) -> np.ndarray:
        """The ranker's inputs (:func:`~rio3d.pose.ranker.pose_features`) for the refined
        poses ``fits`` of the hypotheses ``tried`` (indices into ``cands``, each at its
        turns)."""
        vc = self.cfg.verify
        refined = np.stack([T for T, _ in fits])
        with self.timer("ransac"):
            support = np.zeros(len(fits))
            if matches is not None and len(matches[0]):
                support = match_support(refined, *matches, self.cfg.ransac.threshold)
            agreement = np.zeros(len(fits))
            if evidence is not None:
                agreement = evidence.agreement(refined, vc.feature_share, vc.feature_radius)
        which = [i for i, _ in tried]
        turns = vc.turns  # tried holds each hypothesis at its turns, in order
        k = np.arange(len(tried)) % turns
        position = {i: r for r, i in enumerate(top)}
        return pose_features(
            refined, np.stack([T for _, T in tried]), obj.mean(axis=0), on, free, colored,
            np.array([f for _, f in fits]), support, agreement,
            np.array([first[i] for i in which]),
            np.array([cands[i][1].sum() / max(len(cands[i][1]), 1) for i in which]),
            np.array([position[i] / max(len(top), 1) for i in which]),
            np.cos(2 * np.pi * k / turns), still)
