"""The one config serialiser: round trips of every stored config."""

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from rio3d.models.mining import PairConfig
from rio3d.models.networks import NetConfig
from rio3d.models.train import TrainConfig
from rio3d.synth.config import SynthConfig
from rio3d.utils.config import config_from_dict, config_to_dict


@pytest.mark.parametrize("cfg", [
    SynthConfig.preset_config("tiny"), SynthConfig.preset_config("default"), PairConfig(),
    NetConfig(), TrainConfig(root=Path("/data/x"), init=Path("a.pt")),
])
def test_round_trip(cfg):
    import json

    d = config_to_dict(cfg)
    assert json.loads(json.dumps(d)) == d  # plain JSON data
    back = config_from_dict(type(cfg), d)
    assert back == cfg
    assert config_to_dict(back) == d


@dataclass
class Inner:
    pair: tuple[float, int] = (0.5, 3)


@dataclass
class Outer:
    path: Path | None = None
    inner: Inner = field(default_factory=Inner)
    many: tuple[tuple[float, int], ...] = ((1.0, 2),)
    names: list[str] = field(default_factory=list)


def test_nested_types_are_restored():
    o = Outer(Path("p"), Inner((2.0, 4)), ((0.3, 30), (0.6, 32)), ["a"])
    d = config_to_dict(o)
    assert d == {"path": "p", "inner": {"pair": [2.0, 4]}, "many": [[0.3, 30], [0.6, 32]],
                 "names": ["a"]}
    back = config_from_dict(Outer, d)
    assert back == o and isinstance(back.path, Path) and isinstance(back.many[0], tuple)
    assert config_from_dict(Outer, {"path": None}).path is None


def test_unknown_field_is_named():
    with pytest.raises(TypeError, match="no field colour"):
        config_from_dict(Inner, {"colour": 1})
