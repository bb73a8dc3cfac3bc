"""Typed configuration of the synthetic dataset generator, with its presets."""

from __future__ import annotations

from dataclasses import dataclass, field

from rio3d.errors import UsageError
from rio3d.synth.annotate import AnnotationConfig
from rio3d.synth.layout import LayoutConfig
from rio3d.synth.scanner import VERSION4_DRIFT, SensorConfig
from rio3d.utils.config import config_to_dict

PRESETS = ("tiny", "default", "simple")


@dataclass
class SynthConfig:
    """Everything that decides what ``rio3d synth`` writes (the same config and seed give
    byte-identical output).

    Attributes:
        scenes: number of scenes.
        seed: master seed; each scene draws from ``(seed, scene index)``.
        preset: the name of the preset this config came from.
        rescans: rescans per scene; None draws them from the real distribution.
        max_rescans: cap on drawn rescan counts (they reach 11 in 3RScan).
        frames: depth frames rendered per scan.
        sequence: write the RGB-D sequence (``sequence/``) of every scan.
        voxel_size, truncation: the TSDF fusion that makes each scan's mesh (metres).
        split: shares of train, validation and test scenes.
        layout: room sizes and furnishing.
        sensor: depth noise and pose drift.
        annotation: how the ground truth is fitted to the fused scans, and its annotation
            noise (see :mod:`rio3d.synth.annotate`).
        min_vertices: an instance needs this many labelled vertices to be annotated in a scan.
        min_weight: mesh only voxels fused from more than this many frames.
        large_furniture_weight: multiplies the chance that a table, cabinet, bed, sofa or
            appliance is among the moved objects (1 in generator version 1 and the
            ``simple`` preset). In the paper's real test set they are 107 of the 374 changed
            instances (29%: 75 table / cabinet, 23 bed / sofa, 9 appliances, counted from
            Table 4's recalls).
        move_destinations: moves across the room end where people put things: against a
            wall, beside furniture, small objects onto furniture (generator version 5;
            :class:`~rio3d.synth.changes.SceneChanger`); off in the ``simple`` and ``tiny``
            presets, where such a move ends anywhere.
    """

    scenes: int = 10
    seed: int = 0
    preset: str = "default"
    rescans: int | None = None
    max_rescans: int = 4
    frames: int = 220
    sequence: bool = True
    voxel_size: float = 0.025
    truncation: float = 0.075
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    annotation: AnnotationConfig = field(default_factory=AnnotationConfig)
    min_vertices: int = 40
    min_weight: float = 1.0
    large_furniture_weight: float = 4.0
    move_destinations: bool = True

    @staticmethod
    def preset_config(name: str, **overrides) -> SynthConfig:
        """A named preset.

        ``tiny``: a small room in seconds, for tests. ``default``: realistic rooms.
        ``simple``: the default rooms of generator version 1 (furniture kept off the walls,
        see :attr:`LayoutConfig.wall_gap`), for results comparable with earlier runs; its
        ground truth is fitted to the scans like every preset's.

        Raises:
            ValueError: an unknown name.
        """
        if name == "tiny":
            cfg = SynthConfig(preset="tiny", frames=80, move_destinations=False,
                              sensor=SensorConfig(**VERSION4_DRIFT),
                              annotation=AnnotationConfig(max_object_shift=None),
                              voxel_size=0.04, truncation=0.12,
                              max_rescans=2, min_vertices=15, min_weight=0.0,
                              layout=LayoutConfig(side=(2.6, 3.4), l_shape=0.0,
                                                  furniture_scale=0.3, items=(2, 4),
                                                  room_types=("bedroom", "living"),
                                                  windows=(1, 1), detail=False))
        elif name == "default":
            cfg = SynthConfig()
        elif name == "simple":
            cfg = SynthConfig(preset="simple", large_furniture_weight=1.0,
                              move_destinations=False, sensor=SensorConfig(**VERSION4_DRIFT),
                              annotation=AnnotationConfig(max_object_shift=None),
                              layout=LayoutConfig(items=(6, 14), wall_gap=True, clutter=False,
                                                  detail=False))
        else:
            raise UsageError(f"unknown preset {name!r} (expected one of {', '.join(PRESETS)})")
        for k, v in overrides.items():
            if v is not None:
                setattr(cfg, k, v)
        return cfg

    def to_dict(self) -> dict:
        """Plain JSON data of the settings (:func:`rio3d.utils.config.config_to_dict`)."""
        return config_to_dict(self)
