"""Every model family: labels from the table, sane geometry, symmetry labels that hold."""

import numpy as np
import pytest

from rio3d.dataset.labels import label_table
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.symmetry import Symmetry
from rio3d.synth.furniture import FAMILIES, make_model
from rio3d.synth.primitives import sample_surface

SEEDS = (1, 2, 3)


def surface(model, n=6000, seed=0):
    v, f, _ = model.geometry()
    pts, _ = sample_surface(v, f, n, np.random.default_rng(seed))
    return pts


def surface_distance(model, pts):
    """How far the farthest points (99.5th percentile) lie from the model's surface."""
    import open3d as o3d

    v, f, _ = model.geometry()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)),
                        o3d.core.Tensor(f.astype(np.uint32)))
    d = scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
    return float(np.percentile(d, 99.5))


def test_at_least_twenty_families_cover_every_rio7_class():
    table = label_table()
    classes = {table.rio7(make_model(f, 1).label) for f in FAMILIES}
    assert len(FAMILIES) >= 20
    assert {"seating", "table / cabinet", "bed / sofa", "appliances", "cushions", "items",
            "structure"} <= classes


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_labels_and_geometry(family):
    table = label_table()
    for seed in SEEDS:
        m = make_model(family, seed)
        assert m.label in table, m.label
        lo, hi = m.bounds()
        assert lo[2] > -0.2 and hi[2] < 2.5
        v, f, parts = m.geometry()
        assert f.max() < len(v) and len(parts) == len(f)
        for p in m.parts:
            assert len(p.color) == 3


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_symmetry_label_matches_geometry(family):
    """Turn each model by its symmetry about the up axis: the surface must map onto itself
    (within millimetres); models labelled without symmetry must not."""
    for seed in SEEDS:
        m = make_model(family, seed)
        pts = surface(m)

        def dist(deg, m=m, pts=pts):
            return surface_distance(m, pts @ rotation_z(np.radians(deg)).T)

        if m.symmetry is Symmetry.NONE:
            if m.nonrigid:  # curtains and blankets never get a rigid pose, nor a symmetry
                continue
            for deg in (90, 180):
                assert dist(deg) > 0.01, (family, seed, deg, dist(deg))
            continue
        angles = {Symmetry.C2: [180], Symmetry.C4: [90, 180, 270],
                  Symmetry.CINF: [37, 90, 151]}[m.symmetry]
        for deg in angles:
            assert dist(deg) < 0.004, (family, seed, deg, dist(deg))
        if m.symmetry is Symmetry.C2:  # and not more than C2
            assert dist(90) > 0.01


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_symmetric_models_are_centred_on_their_axis(family):
    """The generator writes each instance's annotated box from its model's bounds; for a
    symmetric model the box's centre must lie on the symmetry axis (local x = y = 0), since
    the evaluator measures translation errors there."""
    for seed in SEEDS:
        m = make_model(family, seed)
        if m.symmetry is Symmetry.NONE:
            continue
        lo, hi = m.bounds()
        assert np.abs((lo + hi)[:2] / 2).max() < 0.004, (family, seed, (lo + hi) / 2)
