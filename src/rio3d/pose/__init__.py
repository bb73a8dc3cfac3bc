"""Pose estimation: descriptor matching, RANSAC, refinement and per-object re-localization."""

from rio3d.pose.config import KeypointConfig, RelocalizerConfig
from rio3d.pose.matching import match_features
from rio3d.pose.pipeline import PairResult, relocalize_pair
from rio3d.pose.ransac import RansacConfig, RansacResult, ransac_rigid
from rio3d.pose.relocalize import ObjectPose, Relocalizer
from rio3d.pose.scoring import verifier_scores
from rio3d.utils.timing import Timer

__all__ = [
    "KeypointConfig",
    "ObjectPose",
    "PairResult",
    "RansacConfig",
    "RansacResult",
    "Relocalizer",
    "RelocalizerConfig",
    "Timer",
    "match_features",
    "ransac_rigid",
    "relocalize_pair",
    "verifier_scores",
]
