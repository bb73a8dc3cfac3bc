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


def test_unknown_room_type_is_refused():
    _, f, _ = build_scene(np.random.default_rng(0), 1, LayoutConfig(), "bedroom")
    with pytest.raises(ValueError, match="unknown room type 'garage'"):
        furnish(f, "garage")
