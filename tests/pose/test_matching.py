"""Nearest-neighbour matching in descriptor space: the hub penalty (``match_hubs``)."""

import numpy as np
import pytest

from rio3d.pose.matching import gated_matches, hub_scores, match_features


def hub_case():
    """Sources on their own axes, each with a partner a little along it (nearer its own
    source than any other), and one target that lies a little nearer every source than
    any partner does (a hub)."""
    rng = np.random.default_rng(0)
    n = 12
    source = np.eye(n, dtype=np.float32)
    partners = 0.04 * source + rng.normal(0, 1e-3, source.shape).astype(np.float32)
    hub = np.full((1, n), 1.0 / n, np.float32)  # (at 1 - 1/n from each source)
    target = np.concatenate([hub, partners])  # target 0 is the hub
    return source, target


def test_a_hub_takes_every_plain_match_and_gives_way_under_the_penalty():
    source, target = hub_case()
    d = ((source[:, None] - target[None]) ** 2).sum(-1)
    assert (d[:, 0] < d[:, 1:].min(axis=1)).all()  # the hub is everyone's nearest
    _, ti, _ = match_features(source, target, k=1)
    assert (ti == 0).all()
    si, ti, dh = match_features(source, target, k=1, hub=1.0)
    np.testing.assert_array_equal(ti, np.arange(1, len(source) + 1))  # each its partner
    np.testing.assert_allclose(dh, np.sqrt(d[si, ti]), rtol=1e-5)  # the plain distances
    # the hub's score is the smallest: it lies near all of them
    scores = hub_scores(source, target).numpy()
    assert scores.argmin() == 0 and scores.shape == (len(target),)


def test_hub_scores_do_not_depend_on_the_chunks():
    rng = np.random.default_rng(1)
    source = rng.normal(size=(50, 8)).astype(np.float32)
    target = rng.normal(size=(30, 8)).astype(np.float32)
    whole = hub_scores(source, target).numpy()
    for chunk in (1, 7, 50):
        np.testing.assert_allclose(hub_scores(source, target, chunk=chunk).numpy(), whole,
                                   rtol=1e-6)
    # fewer sources than the neighbourhood: the mean of all of them
    few = hub_scores(source[:3], target).numpy()
    d = ((source[:3, None] - target[None]) ** 2).sum(-1)
    np.testing.assert_allclose(few, d.mean(axis=0), rtol=1e-5)
    a = match_features(source, target, k=3, hub=0.5)
    b = match_features(source, target, k=3, hub=0.5, chunk=7)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-6)


@pytest.mark.parametrize("hub", [0.0, 1.0])
def test_gated_matches_pass_the_penalty_on(hub):
    source, target = hub_case()
    positions = np.arange(len(target) * 3, dtype=np.float64).reshape(-1, 3)
    _, ti, _ = gated_matches(source, target, 1, 1, positions, None, None, hub=hub)
    if hub:
        np.testing.assert_array_equal(ti, np.arange(1, len(source) + 1))
    else:
        assert (ti == 0).all()
