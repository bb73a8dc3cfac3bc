"""A learned choice among the verifier's refined poses (``VerifyConfig.ranker``).

The verifier refines its best hypotheses by ICP, each at its quarter turns, and keeps the
refined pose with the best geometric score (:mod:`rio3d.pose.verify`). On the development
sets a right pose is among those it scores for about 82% of the moved objects, but it picks
one for only about 69%: a nearly symmetric object's half turn, or a neighbour of the same
shape, scores as well. Each score (the surface, the free space, the descriptors' vote and
the features' agreement, how far ICP moved the pose, how far the pose turns the object
against the room) tells part of it. The ranker weighs them together: a linear score over
:data:`FEATURES`, fitted as a conditional logit, each object's refined poses one choice,
with the ground truth's verdict (right at 20 cm and 20 degrees) as the label.

It is fitted on benchmark runs made with ``--verify-record`` (:func:`fit_ranker`,
``rio3d train-verifier``), which write each refined pose's features and verdict into
``instances.json``, and it never reads the ground truth when it chooses. One ranker serves
every descriptor: the pose stage stays shared.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from rio3d.errors import UsageError
from rio3d.geometry.rotations import rotation_angle_deg

FEATURES = (
    "surface", "free", "color", "fitness", "support", "features", "coarse_score", "inlier_share",
    "rank", "turn_cos", "room_turn", "room_shift", "icp_turn", "icp_shift", "consensus",
)
"""The ranker's inputs per refined pose, in order (:func:`pose_features`):

``surface``, ``free``
    the free-space score's two terms: the share of the object's points on the rescan's
    surface (normals agreeing) and the share in space the rescan saw empty;
``color``
    the share of the object's points on the surface whose colour also agrees with the
    rescan's there (:func:`~rio3d.pose.verify.colors_agree` within
    :data:`RANKER_COLOR_ANGLE` degrees and a brightness ratio of
    :data:`RANKER_COLOR_RATIO`; 0 where a scan has no colours);
``fitness``
    ICP's fitness (the share of points paired in its last step);
``support``
    the share of the object's keypoints with a putative match the pose agrees with
    (:func:`~rio3d.pose.verify.match_support`);
``features``
    the feature agreement (:func:`~rio3d.pose.verify.feature_agreement`; 0 without
    features);
``coarse_score``
    the score of the hypothesis before refinement;
``inlier_share``
    its RANSAC inliers over the object's putative matches;
``rank``
    its rank among the refined hypotheses (0 the best scored), over their number;
``turn_cos``
    the cosine of the quarter turn tried on it (1 unturned, -1 the half turn);
``room_turn``, ``room_shift``
    how far the pose turns (degrees / 180) and moves (metres, at most 5) the object's
    centre against the pair's alignment (the pose of an unmoved object; 0 without it);
``icp_turn``, ``icp_shift``
    how far ICP turned (degrees / 180) and moved (metres) the object's centre;
``consensus``
    the share of the other refined poses within 10 cm and 10 degrees of this one.
"""

DERIVED = ("verifier_choice", "most_agreement", "most_support")
"""Inputs the ranker derives from :data:`FEATURES` over one object's poses
(:func:`expand`): 1 for the pose the verifier's own score (``surface - free``) ranks first
(the first among equals, the verifier's choice), for those of the highest feature agreement
and for those of the highest match support; 0 elsewhere. A linear score cannot express
"the best of this object" from the columns themselves."""

INPUTS = FEATURES + DERIVED
"""Every input of the ranker, in order: :data:`FEATURES`, then :data:`DERIVED`."""

RANKER_COLOR_ANGLE = 10.0
RANKER_COLOR_RATIO = 2.0
SHIPPED = "shipped"
OFF = "off"
CONSENSUS_METRES = 0.10
CONSENSUS_DEGREES = 10.0
SHIFT_CAP = 5.0
RANKER_FORMAT = 1


def _turn_deg(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The rotation angle (degrees) between the rotations of ``A`` (N, 4, 4) and ``B``."""
    R = np.einsum("nji,njk->nik", A[:, :3, :3], B[:, :3, :3])
    return np.atleast_1d(rotation_angle_deg(R))


def pose_features(refined: np.ndarray, tried: np.ndarray, centre: np.ndarray,
                  surface: np.ndarray, free: np.ndarray, color: np.ndarray,
                  fitness: np.ndarray,
                  support: np.ndarray, agreement: np.ndarray, coarse_score: np.ndarray,
                  inlier_share: np.ndarray, rank: np.ndarray, turn_cos: np.ndarray,
                  still: np.ndarray | None) -> np.ndarray:
    """The ``(K, len(FEATURES))`` inputs of the ranker for ``K`` refined poses.

    Args:
        refined: ``(K, 4, 4)`` the poses after ICP.
        tried: ``(K, 4, 4)`` the same poses before ICP (the hypothesis, turned).
        centre: the object's centre ``(3,)`` in the reference.
        surface, free, color, fitness, support, agreement, coarse_score, inlier_share,
            rank, turn_cos: ``(K,)`` each, as :data:`FEATURES` describes them.
        still: the pair's alignment (4, 4), or None.
    """
    Ts = np.asarray(refined, np.float64).reshape(-1, 4, 4)
    T0 = np.asarray(tried, np.float64).reshape(-1, 4, 4)
    c = np.asarray(centre, np.float64).reshape(3)
    moved = Ts[:, :3, :3] @ c + Ts[:, :3, 3]
    before = T0[:, :3, :3] @ c + T0[:, :3, 3]
    K = len(Ts)
    if still is None:
        room_turn = room_shift = np.zeros(K)
    else:
        S = np.broadcast_to(np.asarray(still, np.float64), Ts.shape)
        room_turn = _turn_deg(S, Ts) / 180.0
        room_shift = np.minimum(np.linalg.norm(moved - (S[0, :3, :3] @ c + S[0, :3, 3]),
                                               axis=1), SHIFT_CAP)
    apart = np.linalg.norm(moved[:, None] - moved[None], axis=2)
    turns = np.stack([_turn_deg(np.broadcast_to(T, Ts.shape), Ts) for T in Ts]) if K else \
        np.zeros((0, 0))
    close = (apart <= CONSENSUS_METRES) & (turns <= CONSENSUS_DEGREES)
    consensus = (close.sum(axis=1) - 1) / max(K - 1, 1)
    cols = [surface, free, color, fitness, support, agreement, coarse_score, inlier_share, rank,
            turn_cos, room_turn, room_shift, _turn_deg(T0, Ts) / 180.0,
            np.linalg.norm(moved - before, axis=1), consensus]
    return np.stack([np.asarray(x, np.float64).reshape(K) for x in cols], axis=1)


def expand(X: np.ndarray) -> np.ndarray:
    """One object's poses' :data:`FEATURES` ``(K, F)`` with the :data:`DERIVED` columns
    appended: ``(K, len(INPUTS))``."""
    X = np.asarray(X, np.float64).reshape(-1, len(FEATURES))
    K = len(X)
    out = np.zeros((K, len(DERIVED)))
    if K:
        score = X[:, FEATURES.index("surface")] - X[:, FEATURES.index("free")]
        out[int(np.argmax(score)), 0] = 1.0
        for j, name in ((1, "features"), (2, "support")):
            col = X[:, FEATURES.index(name)]
            out[:, j] = col >= col.max()
    return np.concatenate([X, out], axis=1)


@dataclass
class Ranker:
    """A linear score over the standardised :data:`INPUTS` of one object's poses:
    ``((expand(X) - mean) / scale) @ weights``.

    ``about`` says what it was fitted on (data, command, counts); it does not change the
    scores."""

    weights: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    features: tuple[str, ...] = INPUTS
    about: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.weights = np.asarray(self.weights, np.float64).reshape(-1)
        self.mean = np.asarray(self.mean, np.float64).reshape(-1)
        self.scale = np.asarray(self.scale, np.float64).reshape(-1)
        self.features = tuple(self.features)
        n = len(self.features)
        if not (len(self.weights) == len(self.mean) == len(self.scale) == n):
            raise UsageError(f"a ranker needs one weight, mean and scale per feature ({n})")
        if not np.all(np.isfinite(self.weights)) or not np.all(self.scale > 0):
            raise UsageError("a ranker's weights must be finite and its scales above 0")

    def scores(self, X: np.ndarray) -> np.ndarray:
        """The score of each of one object's poses, from their :data:`FEATURES` ``(K, F)``
        (higher is better)."""
        return ((expand(X) - self.mean) / self.scale) @ self.weights

    def choose(self, X: np.ndarray) -> int:
        """The index of the best-scored row (the first among equals)."""
        return int(np.argmax(self.scores(X)))

    def to_json(self) -> dict:
        return {"format": RANKER_FORMAT, "features": list(self.features),
                "weights": self.weights.tolist(), "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "about": self.about}

    @classmethod
    def from_json(cls, data: object, where: str = "ranker") -> Ranker:
        """A ranker from :meth:`to_json`'s data; a clear :class:`UsageError` naming
        ``where`` for anything else (another format, other features)."""
        if not isinstance(data, dict) or data.get("format") != RANKER_FORMAT:
            raise UsageError(f"{where}: not a rio3d verifier ranker (format {RANKER_FORMAT})")
        if tuple(data.get("features", ())) != INPUTS:
            raise UsageError(f"{where}: its features {data.get('features')} are not this "
                             f"version's ({', '.join(INPUTS)})")
        try:
            return cls(data["weights"], data["mean"], data["scale"], INPUTS,
                       dict(data.get("about", {})))
        except (KeyError, TypeError, ValueError, UsageError) as e:
            raise UsageError(f"{where}: {e}") from None


def shipped_path() -> Path:
    """The ranker that comes with the package (``rio3d/data/verifier.json``)."""
    return Path(str(resources.files("rio3d") / "data" / "verifier.json"))


def ranker_path(name: str | None) -> Path | None:
    """The file of a ``VerifyConfig.ranker`` setting: None for ``off`` (or None),
    :func:`shipped_path` for ``shipped``, else the path itself."""
    if name is None or name == OFF:
        return None
    return shipped_path() if name == SHIPPED else Path(name)


def load_ranker(name: str | None) -> Ranker | None:
    """The ranker of a ``VerifyConfig.ranker`` setting (None for ``off``); a missing or bad
    file is one clear :class:`UsageError` naming it."""
    path = ranker_path(name)
    if path is None:
        return None
    try:
        data = json.loads(path.read_text())
    except OSError as e:
        raise UsageError(f"{path}: cannot read the verifier ranker ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise UsageError(f"{path}: not JSON ({e.msg}, line {e.lineno})") from None
    return Ranker.from_json(data, str(path))


def ranker_digest(name: str | None) -> str | None:
    """A digest of the ranker file's content (None for ``off``), for the benchmark's pair
    stamps: a changed file is a changed setting."""
    path = ranker_path(name)
    if path is None:
        return None
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    except OSError as e:
        raise UsageError(f"{path}: cannot read the verifier ranker ({e.strerror})") from None


def _groups_usable(groups: Sequence[tuple[np.ndarray, np.ndarray]]
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
    """The choices that teach something: at least one right and one wrong pose."""
    out = []
    for X, y in groups:
        y = np.asarray(y, bool).reshape(-1)
        if y.any() and not y.all():
            out.append((expand(X), y))
    return out


def fit_ranker(groups: Sequence[tuple[np.ndarray, np.ndarray]], l2: float = 0.03,
               about: dict | None = None) -> Ranker:
    """Fit a :class:`Ranker` as a conditional logit: per object, the softmax of the scores
    over its refined poses, and the log of the probability it gives the right ones,
    maximised over all objects, less ``l2 / 2`` times the squared weights (on standardised
    features). Objects whose poses are all right or all wrong teach nothing and are left
    out.

    Args:
        groups: per object, ``(X, y)``: its poses' :data:`FEATURES` ``(K, F)`` and whether
            each is right (the :data:`DERIVED` inputs are added here).
        l2: the weight of the penalty (> 0 keeps the fit finite where the data separate).
    """
    from scipy.optimize import minimize

    if l2 < 0:
        raise UsageError("the ranker's l2 must not be negative")
    usable = _groups_usable(groups)
    if not usable:
        raise UsageError("no object to fit the ranker on: none has both a right and a wrong "
                         "refined pose")
    allX = np.concatenate([X for X, _ in usable])
    mean = allX.mean(axis=0)
    scale = allX.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    Z = [((X - mean) / scale, y) for X, y in usable]
    n = len(Z)

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        total, grad = 0.0, np.zeros_like(w)
        for z, y in Z:
            s = z @ w
            m = s.max()
            p = np.exp(s - m)
            q = np.where(y, p, 0.0)
            total += np.log(p.sum()) - np.log(q.sum())
            grad += (p / p.sum() - q / q.sum()) @ z
        return total / n + 0.5 * l2 * float(w @ w), grad / n + l2 * w

    res = minimize(loss, np.zeros(allX.shape[1]), jac=True, method="L-BFGS-B")
    info = dict(about or {})
    info.update({"objects_fitted": n, "l2": l2, "converged": bool(res.success)})
    return Ranker(res.x, mean, scale, INPUTS, info)


def choice_counts(groups: Sequence[tuple[np.ndarray, np.ndarray, int]],
                  ranker: Ranker) -> dict[str, int]:
    """On recorded choices ``(X, y, chosen)`` (``chosen``: the index the run picked), how
    many objects each rule gets right: ``run`` (the recorded choice), ``ranker`` and
    ``oracle`` (any right pose), of ``objects``."""
    out = {"objects": 0, "run": 0, "ranker": 0, "oracle": 0}
    for X, y, chosen in groups:
        y = np.asarray(y, bool).reshape(-1)
        out["objects"] += 1
        if len(y) == 0:
            continue
        out["run"] += bool(0 <= chosen < len(y) and y[chosen])
        out["ranker"] += bool(y[ranker.choose(X)])
        out["oracle"] += bool(y.any())
    return out
