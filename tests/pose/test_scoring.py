"""The verifier's score of given poses (rio3d.pose.scoring): the scores the verifier itself
chose by, on the constructed pairs of tests/pose/test_relocalize.py."""

import numpy as np
import pytest

from rio3d.descriptors import make_descriptor
from rio3d.geometry.transforms import apply_transform, make_transform, turn_about
from rio3d.pose.ranker import FEATURES
from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
from rio3d.pose.scoring import verifier_scores
from rio3d.pose.verify import VerifyConfig
from tests.pose.test_relocalize import _box_and_its_half_turn, _chair_in_a_room


def test_verifier_scores_are_the_scores_the_verifier_chose_by():
    """``verifier_scores`` of the refined poses the verifier scored gives the surface and
    free-space terms it recorded for them (the diagnostics compare the truth with the chosen
    pose by it): the same object points, masks, colours and distance."""
    box, ref, res, _, matches, _ = _box_and_its_half_turn()
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space", refine_top=3, turns=4,
                                                record=True))
    pose = Relocalizer(make_descriptor("fpfh"), cfg).estimate_pose(ref, box, matches, res,
                                                                   instance=1)
    X = pose.scored_features
    recorded = X[:, FEATURES.index("surface")] - X[:, FEATURES.index("free")]
    np.testing.assert_allclose(verifier_scores(cfg, ref, box, res, pose.scored), recorded,
                               atol=1e-12)


def test_verifier_scores_rank_the_truth_above_a_wrong_pose_and_refine_on_request():
    obj, ref, res, T = _chair_in_a_room()
    cfg = RelocalizerConfig(verify=VerifyConfig("free-space"))
    wrong = turn_about(apply_transform(T, obj.mean(0, keepdims=True))[0], np.pi) @ T
    nudged = make_transform(translation=[0.04, -0.03, 0.0]) @ T  # 5 cm: off the surface
    s = verifier_scores(cfg, ref, obj, res, np.stack([T, wrong, nudged]))
    assert s[0] > 0.99 and s[1] < 0.5 and s[2] < 0.8
    # refined by the pose stage's ICP first, the nudged pose scores as the truth does
    again = verifier_scores(cfg, ref, obj, res, nudged[None], refine=True)
    assert again[0] == pytest.approx(s[0], abs=0.01)
    assert verifier_scores(cfg, ref, obj, res, np.zeros((0, 4, 4))).shape == (0,)
