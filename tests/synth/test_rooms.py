"""Room programmes: one function per room type in a registry."""

import numpy as np
import pytest

from rio3d.synth.layout import LayoutConfig, build_scene
from rio3d.synth.rooms import ROOM_TYPES, ROOM_WEIGHTS, ROOMS, furnish


def test_registry_covers_every_room_type():
    assert set(ROOMS) == set(ROOM_TYPES) == set(ROOM_WEIGHTS)
    assert abs(sum(ROOM_WEIGHTS.values()) - 1.0) < 1e-9


@pytest.mark.parametrize("room_type", ROOM_TYPES)
def test_each_programme_furnishes_its_room(room_type):
    state, _, got = build_scene(np.random.default_rng(3), 7, LayoutConfig(), room_type)
    assert got == room_type
    movable = [i for i in state.instances.values() if not i.structure]
    assert len(movable) >= 3
    # the room's main furniture, which stands against a wall, is there in most rooms
    key = {"bedroom": "bed", "living": "sofa", "office": "desk", "bathroom": "toilet",
           "dining": "refrigerator"}[room_type]
    found = 0
    for seed in range(4):
        st, _, _ = build_scene(np.random.default_rng(seed), seed, LayoutConfig(), room_type)
        found += any(i.model.label == key for i in st.instances.values())
    assert found >= 2, key


def test_wall_gap_keeps_furniture_off_the_walls():
    """Generator version 1's rooms (the ``simple`` preset): clearance kept from the walls
    too, so the wall furniture of a bedroom never fits."""
    for seed in range(3):
        st, _, _ = build_scene(np.random.default_rng(seed), seed, LayoutConfig(wall_gap=True),
                               "bedroom")
        labels = {i.model.label for i in st.instances.values()}
        assert not labels & {"bed", "wardrobe", "nightstand", "desk"}


def test_unknown_room_type_is_refused():
    _, f, _ = build_scene(np.random.default_rng(0), 1, LayoutConfig(), "bedroom")
    with pytest.raises(ValueError, match="unknown room type 'garage'"):
        furnish(f, "garage")


def test_clutter_adds_its_families_only_when_asked():
    from rio3d.synth.rooms import CLUTTER_FLOOR, CLUTTER_SURFACE

    extra = {f for f, _ in CLUTTER_SURFACE + CLUTTER_FLOOR}
    with_c, without = set(), set()
    for seed in range(4):
        for clutter, seen in ((True, with_c), (False, without)):
            st, _, _ = build_scene(np.random.default_rng(seed), seed,
                                   LayoutConfig(clutter=clutter), "office")
            seen |= {i.model.family for i in st.instances.values()}
    assert with_c & extra and not without & extra
