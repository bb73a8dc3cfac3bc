"""How far ICP moves objects from their ground truth (rio3d.dataset.gt_fit)."""

import pytest

from rio3d.dataset.gt_fit import RescanFit, fit_summary, rescan_fit
from rio3d.dataset.root import Dataset


def test_generated_ground_truth_fits_its_scans(tiny_dataset):
    """ICP started at the generated ground truth hardly moves the moved objects."""
    ds = Dataset(tiny_dataset)
    fits = [rescan_fit(ds, r.scan_id) for _, r in ds.pairs()]
    s = fit_summary(fits)
    assert s["moved"]["n"] >= 2
    assert s["moved"]["median"] < 0.015


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_fit_summary_shapes(noise):
    f = [RescanFit("a", {1: 0.01, 2: 0.03}, {5: noise}), RescanFit("b", {}, {})]
    s = fit_summary(f)
    assert s["rescans"] == 2 and s["static_per_rescan"]["n"] == 1
    assert s["static_per_rescan"]["median"] == pytest.approx(0.02)
    assert s["moved"]["median"] == pytest.approx(noise)
