"""Generator version 5's details and destinations: pictures and radiators on the walls,
heaps of clothes that change shape, other model designs, and moved objects that end against
walls, beside furniture or on it."""

import numpy as np
import pytest

from rio3d.synth.changes import SceneChanger
from rio3d.synth.furnisher import world_box
from rio3d.synth.layout import LayoutConfig, build_scene
from rio3d.synth.rooms import MODEL_VARIANTS
from rio3d.synth.scene import footprint

SEEDS = range(8)


@pytest.fixture(scope="module")
def rooms():
    out = []
    for s in SEEDS:
        rng = np.random.default_rng(900 + s)
        st, _, _ = build_scene(rng, 900 + s, LayoutConfig())
        out.append((st, rng))
    return out


def _overlap(a, b, margin=0.0):
    return bool(np.all(a[0] < b[1] - margin) and np.all(a[1] > b[0] + margin))


def _distance_to_walls(room, xy):
    d = []
    for a, b in room.edges:
        t = np.clip(((xy - a) @ (b - a)) / np.dot(b - a, b - a), 0, 1)
        d.append(np.linalg.norm(xy - (a + t[:, None] * (b - a)), axis=1))
    return np.min(d, axis=0)


def test_pictures_hang_on_walls_clear_of_everything(rooms):
    n = 0
    for st, _ in rooms:
        for p in (i for i in st.instances.values() if i.model.family == "picture"):
            n += 1
            box = world_box(p.model, p.pose)
            assert box[0][2] >= 1.1 - 1e-9 and box[1][2] <= st.room.height - 0.1
            # flat against a wall: every vertex within its depth (<= 4 cm) of a wall
            v = p.world_vertices()
            assert _distance_to_walls(st.room, v[:, :2]).max() < 0.05
            for o in st.instances.values():
                if o.id != p.id and o.model.label not in ("wall", "floor", "ceiling"):
                    assert not _overlap(box, world_box(o.model, o.pose)), o.model.family
    assert n >= len(rooms)


def test_radiators_stand_below_windows(rooms):
    n = 0
    for st, _ in rooms:
        wins = [i for i in st.instances.values() if i.model.family == "window"]
        for r in (i for i in st.instances.values() if i.model.family == "radiator"):
            n += 1
            rb = world_box(r.model, r.pose)
            below = [w for w in wins if _overlap((rb[0][:2], rb[1][:2]),
                                                 (world_box(w.model, w.pose)[0][:2] - 0.2,
                                                  world_box(w.model, w.pose)[1][:2] + 0.2))]
            assert below, "a radiator that is not under a window"
            assert rb[1][2] < world_box(below[0].model, below[0].pose)[0][2]
            assert rb[0][2] >= 0.0
    assert n >= 1


def test_other_designs_appear_only_with_detail():
    new = {f for opts in MODEL_VARIANTS.values() for f in opts[1:]}
    new |= {"picture", "radiator", "clothes", "microwave", "kettle"}
    seen_on, seen_off = set(), set()
    for s in range(10):
        for detail, seen in ((True, seen_on), (False, seen_off)):
            st, _, _ = build_scene(np.random.default_rng(s), s, LayoutConfig(detail=detail))
            seen |= {i.model.family for i in st.instances.values()}
    assert not (seen_off & new)
    assert len(seen_on & new) >= 6, seen_on & new


def test_clothes_change_shape_between_scans(rooms):
    changed = 0
    for st, rng in rooms:
        for k in range(3):
            new, ch = SceneChanger(st, rng, 10 + k, large_weight=4.0, destinations=True).draw()
            for i in ch.nonrigid:
                if st.instances[i].model.family == "clothes":
                    a = st.instances[i].model.geometry()[0]
                    b = new.instances[i].model.geometry()[0]
                    assert a.shape != b.shape or not np.allclose(a, b)
                    changed += 1
    assert changed >= 1


def _ends(st, new, ids):
    """For moved objects on the floor: within 10 cm of a wall, or of another object's
    footprint; and how many moved from the floor onto furniture."""
    at_wall = beside = onto = n = 0
    for i in ids:
        a, b = st.instances[i], new.instances[i]
        if a.parent is not None or b.model.placement in ("door", "wall_hung"):
            continue
        if b.parent is not None:
            onto += 1
            continue
        n += 1
        fp = footprint(b.model, b.pose)
        at_wall += _distance_to_walls(new.room, fp).min() < 0.1
        others = [footprint(o.model, o.pose) for o in new.instances.values()
                  if o.id != i and o.parent is None and not o.structure
                  and o.model.placement not in ("door", "wall_hung")]
        beside += any(np.min(np.linalg.norm(fp[:, None] - o[None], axis=2)) < 0.3
                      for o in others)
    return at_wall, beside, onto, n


def test_destinations_put_moved_objects_where_people_put_things(rooms):
    totals = {False: np.zeros(4), True: np.zeros(4)}
    for st, _ in rooms:
        for dest in (False, True):
            rng = np.random.default_rng(5)
            for k in range(4):
                new, ch = SceneChanger(st, rng, 20 + k, large_weight=4.0,
                                       destinations=dest).draw()
                totals[dest] += _ends(st, new, ch.moved)
                # nothing moved into a picture
                pics = [p for p in new.instances.values() if p.model.placement == "wall_hung"]
                for i in ch.moved:
                    o = new.instances[i]
                    if o.parent is None:
                        for p in pics:
                            assert not _overlap(world_box(o.model, o.pose),
                                                world_box(p.model, p.pose))
    off, on = totals[False], totals[True]
    assert on[0] / on[3] > off[0] / off[3]  # more end against a wall
    assert on[2] > 0 and off[2] == 0  # small floor objects put on furniture


def test_presets_without_detail():
    from rio3d.synth.config import SynthConfig
    from rio3d.synth.scanner import VERSION4_DRIFT

    for name in ("simple", "tiny"):
        cfg = SynthConfig.preset_config(name)
        assert not cfg.layout.detail and not cfg.move_destinations
        assert cfg.sensor.pose_drift_m == VERSION4_DRIFT["pose_drift_m"]
        assert cfg.sensor.pose_drift_deg == VERSION4_DRIFT["pose_drift_deg"]
        assert cfg.annotation.max_object_shift is None
    cfg = SynthConfig.preset_config("default")
    assert cfg.annotation.max_object_shift == 0.04
    assert cfg.layout.detail and cfg.move_destinations
    assert cfg.sensor.pose_drift_deg < VERSION4_DRIFT["pose_drift_deg"]
