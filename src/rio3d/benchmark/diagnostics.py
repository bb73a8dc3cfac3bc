"""Why an object was lost: per-instance diagnostics of a re-localization run.

The benchmark runner knows the ground truth; the methods never see it. After a method has
estimated an object's pose, the runner records what the pipeline saw (keypoints, matches,
RANSAC inliers, the pose before refinement) and measures, with the ground truth:

- ``visible_share``: the share of the object's labelled reference vertices that, moved by
  the ground-truth pose, lie within :data:`VISIBLE_DISTANCE` of a vertex of the rescan;
- ``true_matches``: the matches whose rescan keypoint lies within the RANSAC threshold of
  where a valid ground-truth pose puts the object keypoint. The valid poses are the
  instance's own and its interchangeable twins', each combined with the turns of the
  object's symmetry about the vertical through its centre (C2: 2, C4: 4, C-infinity:
  :data:`CINF_TURNS` turns). The count is that of the single valid pose that explains the
  most matches, so that the matches counted agree with one another;
- the *oracle pose*: Kabsch on those true matches alone (at least 3).

From these, and the evaluator's verdict on the final, the coarse and the oracle pose, each
instance gets exactly one cause, the first that applies in :data:`CAUSES`:

``correct``
    correct at 20 cm / 20 deg.
``not_visible``
    ``visible_share`` below :data:`MIN_VISIBLE_SHARE`: little of the object is in the rescan.
``no_true_matches``
    fewer than :data:`MIN_TRUE_MATCHES` true matches: the descriptors did not find it.
``refinement``
    the pose before refinement was correct at 20 cm / 20 deg and refinement moved it out.
``wrong_hypothesis``
    enough true matches, the chosen pose is wrong, but the oracle pose would be correct:
    RANSAC or the re-ranking picked the wrong hypothesis.
``other``
    anything else (for example true matches that are too few or too clustered to fix the
    pose).

Beside the cause, ``scored_right_20`` says whether any of the refined poses the verifier
chose among (RANSAC's best hypotheses, each at its quarter turns, refined by ICP) was correct
at 20 cm / 20 deg: of a lost object, whether the right pose was there to be chosen (a better
verifier would find it) or not (better hypotheses or matches are needed). The benchmark
counts these losses beside the causes (:func:`scored_right_count`).

``chosen_score`` and ``truth_score`` are the verifier's own geometric score (the pose
stage's :func:`~rio3d.pose.scoring.verifier_scores`: the share of the object's points on
the rescan's surface, less the share in space it saw empty) of the chosen pose and of the
best valid ground-truth pose (as annotated, or refined by the pose stage's ICP, whichever
scores higher). Of a lost object, ``truth_scored_higher`` says which the score prefers
(:func:`truth_scored_higher`): the truth (the search or the choice missed a pose the score
would have taken: better hypotheses or a better choice can find it) or the wrong pose (the
scans, as the score reads them, favour the wrong pose: a near-symmetric object seen from
its other side, a look-alike; only new evidence can find it). The benchmark counts the
first kind beside the causes (:func:`truth_higher_count`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.procrustes import kabsch
from rio3d.geometry.symmetry import Symmetry
from rio3d.geometry.transforms import apply_transform, turn_about

CAUSES = ("correct", "not_visible", "no_true_matches", "refinement", "wrong_hypothesis",
          "other")
"""Failure causes, in their order of precedence."""
VISIBLE_DISTANCE = 0.03
"""A moved reference vertex is visible when a rescan vertex lies this close (metres)."""
MIN_VISIBLE_SHARE = 0.2
"""Below this visible share an object counts as not visible."""
MIN_TRUE_MATCHES = 3
"""Fewer true matches than this cannot fix a pose."""
CINF_TURNS = 72
"""Turns (5 degrees apart) tried for a C-infinity object; at 0.3 m from the axis a turn
between two of them is at most 1.3 cm from the nearer."""


def symmetry_turns(symmetry: Symmetry | int) -> np.ndarray:
    """The angles (radians) of the turns about the vertical that leave an object unchanged."""
    sym = Symmetry.parse(int(symmetry))
    n = CINF_TURNS if sym is Symmetry.CINF else sym.order
    return 2 * np.pi * np.arange(n) / n


def ground_truth_hypotheses(poses: Sequence[np.ndarray], symmetry: Symmetry | int,
                            centre: np.ndarray) -> np.ndarray:
    """Every valid ground-truth pose combined with every symmetry turn, ``(H, 4, 4)``.

    Args:
        poses: the valid reference-to-rescan poses (the instance's own and its twins').
        symmetry: the instance's symmetry code.
        centre: a point of the symmetry axis, in reference coordinates.
    """
    turns = [turn_about(centre, a) for a in symmetry_turns(symmetry)]
    out = [np.asarray(G, dtype=np.float64) @ S for G in poses for S in turns]
    return np.stack(out) if out else np.zeros((0, 4, 4))


def visible_share(object_points: np.ndarray, ground_truth: np.ndarray,
                  rescan_tree: NearestTree, distance: float = VISIBLE_DISTANCE) -> float:
    """The share of ``object_points`` (reference coordinates) that, moved by
    ``ground_truth``, lie within ``distance`` of a point of ``rescan_tree``."""
    pts = np.asarray(object_points, dtype=np.float64)
    if len(pts) == 0:
        return 0.0
    d, _ = rescan_tree.query(apply_transform(ground_truth, pts), distance_upper_bound=distance)
    return float(np.mean(np.isfinite(d)))


def true_matches(source: np.ndarray, target: np.ndarray, hypotheses: np.ndarray,
                 threshold: float) -> np.ndarray:
    """Which matches ``source[i] -> target[i]`` are true under the valid pose that explains
    the most of them (the first among equals); a boolean mask over the matches."""
    P = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    Q = np.asarray(target, dtype=np.float64).reshape(-1, 3)
    if len(P) == 0 or len(hypotheses) == 0:
        return np.zeros(len(P), bool)
    moved = apply_transform(hypotheses, P[None])  # (H, n, 3)
    ok = ((moved - Q[None]) ** 2).sum(-1) <= threshold ** 2
    return ok[int(np.argmax(ok.sum(1)))]


def oracle_pose(source: np.ndarray, target: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    """Kabsch on the true matches alone; None for fewer than :data:`MIN_TRUE_MATCHES`."""
    m = np.asarray(mask, bool)
    if m.sum() < MIN_TRUE_MATCHES:
        return None
    return kabsch(np.asarray(source, np.float64)[m], np.asarray(target, np.float64)[m])


def classify(correct_20: bool, visible: float | None, true_count: int | None,
             coarse_correct_20: bool | None, oracle_correct_20: bool | None) -> str:
    """The cause of one instance's outcome (see the module docstring for the rules).

    Args:
        correct_20: the final pose is correct at 20 cm / 20 deg.
        visible: ``visible_share`` (None where unknown: counts as visible).
        true_count: the number of true matches (None where unknown: counts as enough).
        coarse_correct_20: the pose before refinement is correct (None: no refinement ran, or
            not recorded).
        oracle_correct_20: the oracle pose is correct (None: no oracle pose).
    """
    if correct_20:
        return "correct"
    if visible is not None and visible < MIN_VISIBLE_SHARE:
        return "not_visible"
    if true_count is not None and true_count < MIN_TRUE_MATCHES:
        return "no_true_matches"
    if coarse_correct_20:
        return "refinement"
    if oracle_correct_20:
        return "wrong_hypothesis"
    return "other"


def cause_counts(causes: Sequence[str]) -> dict[str, int]:
    """How many instances have each cause (every cause listed, in order)."""
    return {c: sum(1 for x in causes if x == c) for c in CAUSES}


SCORED_RIGHT = "lost_with_right_pose_scored"
"""The key, beside the causes' counts, of :func:`scored_right_count`."""


def scored_right_count(records: Sequence[dict]) -> int:
    """How many lost instances (not correct at 20 cm 20 degrees) had a right pose among the
    refined poses the verifier chose among (``scored_right_20`` of ``instances.json``): the
    losses a better choice among the same hypotheses would have found."""
    return sum(1 for r in records if not r.get("correct_20") and r.get("scored_right_20"))


def truth_scored_higher(correct_20: bool, chosen_score: float | None,
                        truth_score: float | None) -> bool | None:
    """Of a lost object (not ``correct_20``), whether the verifier's score of the truth is
    above that of the chosen pose; None for an object found, or without both scores."""
    if correct_20 or chosen_score is None or truth_score is None:
        return None
    return bool(truth_score > chosen_score)


TRUTH_HIGHER = "lost_with_truth_scored_higher"
"""The key, beside the causes' counts, of :func:`truth_higher_count`."""


def truth_higher_count(records: Sequence[dict]) -> int:
    """How many lost instances the verifier's score would have ranked right: the truth
    scores above the chosen pose (``truth_scored_higher`` of ``instances.json``)."""
    return sum(1 for r in records if r.get("truth_scored_higher") is True)


def loss_counts(records: Sequence[dict]) -> dict[str, int]:
    """The counts of ``instances.json`` records that ``tables.md`` shows: each cause
    (:func:`cause_counts`), :data:`SCORED_RIGHT` (:func:`scored_right_count`) and
    :data:`TRUTH_HIGHER` (:func:`truth_higher_count`)."""
    counts = cause_counts([r["cause"] for r in records])
    counts[SCORED_RIGHT] = scored_right_count(records)
    counts[TRUTH_HIGHER] = truth_higher_count(records)
    return counts
