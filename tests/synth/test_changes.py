"""Which objects a rescan moves: large furniture is chosen more often when asked."""

import numpy as np

from rio3d.dataset.labels import label_table
from rio3d.synth.changes import LARGE_CLASSES, SceneChanger
from rio3d.synth.config import SynthConfig
from rio3d.synth.layout import LayoutConfig, build_scene


def large_share(weight: float, scenes: int = 12) -> float:
    tab = label_table()
    big = total = 0
    for s in range(scenes):
        rng = np.random.default_rng(s + 50)
        st, _, _ = build_scene(rng, s, LayoutConfig())
        _, ch = SceneChanger(st, rng, s, large_weight=weight).draw()
        total += len(ch.moved)
        big += sum(tab.rio7(st.instances[i].model.label) in LARGE_CLASSES for i in ch.moved)
    return big / max(total, 1)


def test_large_furniture_weight_raises_its_share():
    assert large_share(8.0) > large_share(1.0)


def test_presets_keep_version_one_rooms_apart():
    simple, default = SynthConfig.preset_config("simple"), SynthConfig.preset_config("default")
    assert simple.layout.wall_gap and not simple.layout.clutter
    assert simple.large_furniture_weight == 1.0 and simple.layout.items == (6, 14)
    assert not default.layout.wall_gap and default.layout.clutter
    assert default.large_furniture_weight > 1.0
