"""The training patch set: anchor, positive and negative TSDF patches of every patch kind, as
8-bit arrays (cached one file per scene, :func:`rio3d.models.build.build_patch_set`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def kind_name(size: float, resolution: int) -> str:
    """The name of a patch kind in a :class:`PatchSet` (``0.6m32``)."""
    return f"{size:g}m{resolution}"


@dataclass
class PatchSet:
    """Patches of keypoint pairs, per patch kind: ``anchor[kind]`` and ``positive[kind]``
    ``(N, R, R, R)`` uint8 (TSDF quantised to [-1, 1] by 127.5), and a pool of
    ``negatives[kind]``, with the scene of every anchor and negative; and, where mined,
    one near negative per pair, ``near[kind]`` ``(N, R, R, R)`` (a patch of the positive's
    own scan 0.1 to 0.5 m from it).

    Where the patches were sampled (None in sets made without it): ``anchor_pos`` in the
    anchor's scan, ``positive_pos`` and ``near_pos`` in the positive's scan (``(N, 3)``
    metres), ``positive_turn`` ``(N,)`` the turn about the vertical (radians) that carries
    each anchor's surroundings onto its positive's patch and its near negative's (a
    dynamic pair's ground-truth turn; a static pair's sampling turn, negated), ``pair_scan``
    the positive's scan as a number within the set; and the room
    pool of the dynamic stage, ``room[kind]`` ``(M, R, R, R)`` patches of the rescans at
    ``room_pos`` ``(M, 3)`` in their scan ``room_scan`` ``(M,)`` (empty where none)."""

    anchor: dict[str, np.ndarray]
    positive: dict[str, np.ndarray]
    anchor_scene: np.ndarray
    negatives: dict[str, np.ndarray]
    negative_scene: np.ndarray
    kind: np.ndarray
    """0 static, 1 dynamic, per pair."""
    near: dict[str, np.ndarray] = field(default_factory=dict)
    """Per pair, its near negative (empty where none were mined)."""
    anchor_pos: np.ndarray | None = None
    positive_pos: np.ndarray | None = None
    near_pos: np.ndarray | None = None
    positive_turn: np.ndarray | None = None
    pair_scan: np.ndarray | None = None
    room: dict[str, np.ndarray] = field(default_factory=dict)
    room_pos: np.ndarray | None = None
    room_scan: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.anchor_scene)


def quantize(p) -> np.ndarray:
    return np.clip(np.rint((np.asarray(p) + 1.0) * 127.5), 0, 255).astype(np.uint8)


def dequantize(q: np.ndarray) -> np.ndarray:
    return q.astype(np.float32) / 127.5 - 1.0
