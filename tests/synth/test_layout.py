"""Plausible placement: on the floor without interpenetration, items on their supports,
identical sets, and changes that keep objects physically placed."""

import numpy as np
import pytest

from rio3d.geometry.transforms import invert_transform
from rio3d.synth.changes import SceneChanger
from rio3d.synth.layout import LayoutConfig, build_scene
from rio3d.synth.scene import Occupancy, footprint

FIXED = ("door", "doorframe", "window", "curtain")


def floor_objects(state):
    """What stands on the floor (not pictures and radiators, which hang on the walls)."""
    return [i for i in state.instances.values()
            if not i.structure and i.parent is None and i.model.family not in FIXED
            and i.model.placement != "wall_hung"]


def min_z(inst):
    return float(inst.world_vertices()[:, 2].min())


def assert_no_overlap(state, tol_cells=3):
    occ = Occupancy(state.room, resolution=0.02)
    counts = np.zeros(occ.shape, int)
    for inst in floor_objects(state):
        win, m = occ.mask(footprint(inst.model, inst.pose))
        counts[win] += m
        assert occ.inside[win][m].mean() > 0.95, inst.model.family  # inside the room
    assert (counts > 1).sum() <= tol_cells


@pytest.fixture(scope="module", params=["bedroom", "living", "dining", "office", "bathroom"])
def scene(request):
    rng = np.random.default_rng(7)
    state, _, _ = build_scene(rng, 7, LayoutConfig(), room_type=request.param)
    return state


def test_layout_is_physical(scene):
    assert len(floor_objects(scene)) >= 3
    for inst in floor_objects(scene):
        assert abs(min_z(inst)) < 1e-6, inst.model.family  # standing on the floor
    assert_no_overlap(scene)
    for inst in scene.instances.values():
        if inst.parent is None or inst.model.family == "blanket":
            continue
        parent = scene.instances[inst.parent]
        heights = [(parent.pose @ np.r_[0, 0, s.z, 1])[2] for s in parent.model.supports]
        assert min(abs(min_z(inst) - h) for h in heights) < 1e-6, inst.model.family


def test_identical_sets_share_one_model(scene):
    groups = {}
    for inst in scene.instances.values():
        if inst.twin_group is not None:
            groups.setdefault(inst.twin_group, []).append(inst)
    for members in groups.values():
        assert len({m.model.seed for m in members}) == 1
        assert len({m.model.family for m in members}) == 1


def test_changes_keep_objects_placed(scene):
    rng = np.random.default_rng(3)
    moved_total = 0
    for k in range(6):
        state, ch = SceneChanger(scene, rng, 100 + k).draw()
        moved_total += len(ch.moved)
        assert_no_overlap(state)
        for i in ch.moved:
            inst = state.instances[i]
            if inst.parent is None and inst.model.family != "door":
                assert abs(min_z(inst)) < 1e-6, inst.model.family
        for i in ch.removed:
            assert i not in state.instances
        for i in ch.added:
            assert i not in scene.instances
        # riders keep their pose relative to the furniture that carries them
        for inst in state.instances.values():
            if inst.parent is not None and inst.id in scene.instances and inst.parent in \
                    scene.instances and scene.instances[inst.id].parent == inst.parent:
                rel_now = invert_transform(state.instances[inst.parent].pose) @ inst.pose
                rel_ref = invert_transform(scene.instances[inst.parent].pose) @ \
                    scene.instances[inst.id].pose
                if (inst.id not in ch.moved or inst.parent in ch.moved) and \
                        not np.allclose(rel_now, rel_ref, atol=1e-6):
                    assert inst.id in ch.moved
    assert moved_total > 0


def test_motion_statistics_follow_the_real_ones():
    from rio3d.geometry.rotations import rotation_angle_deg, tilt_angle_deg

    angles, tilts, counts = [], [], []
    for s in range(12):
        rng = np.random.default_rng(s)
        state, _, _ = build_scene(rng, s, LayoutConfig(), room_type="living")
        for k in range(3):
            new, ch = SceneChanger(state, rng, s * 10 + k).draw()
            counts.append(len(ch.moved))
            for i in ch.moved:
                M = new.instances[i].pose @ invert_transform(state.instances[i].pose)
                angles.append(rotation_angle_deg(M[:3, :3]))
                tilts.append(tilt_angle_deg(M[:3, :3]))
    angles, tilts = np.array(angles), np.array(tilts)
    assert 4 <= np.median(angles) <= 30  # real: 12.4
    assert 0.1 <= np.mean(angles < 5) <= 0.45  # real: a quarter
    assert np.mean(angles > 100) >= 0.03  # real: one in ten
    assert np.median(tilts) < 8 and np.mean(tilts < 15) > 0.8
    assert 2 <= np.median(counts) <= 5  # real: 3
