"""Figures of the real 3RScan scene changes, which the synthetic changes follow.

Measured on the official ``3RScan.json`` (478 scenes, 1004 rescans, 2933 rigid transforms);
quantiles are (probability, value) pairs. The counts per rescan are probability tables built
to reproduce the real percentiles.
"""

from __future__ import annotations

import numpy as np

OBJECT_ROTATION_DEG = ((0.0, 0.3), (0.10, 2.2), (0.25, 4.3), (0.50, 12.4), (0.75, 50.8),
                       (0.90, 108.5), (0.99, 179.0), (1.0, 180.0))
"""Rotation angle of an object's motion (reference frame)."""

OBJECT_TILT_DEG = ((0.0, 0.0), (0.50, 3.4), (0.90, 12.6), (0.95, 26.0), (0.99, 91.0),
                   (1.0, 180.0))
"""How far an object's up axis tilts in its motion."""

SCAN_ROTATION_DEG = ((0.0, 0.0), (0.10, 7.5), (0.50, 54.0), (0.90, 148.0), (1.0, 180.0))
"""Rotation of the rescan-to-reference transform (about the vertical)."""

SCAN_TILT_DEG = ((0.0, 0.0), (0.50, 0.7), (0.99, 6.0), (1.0, 8.0))
SCAN_TRANSLATION_M = ((0.0, 0.03), (0.10, 0.26), (0.50, 1.0), (0.90, 3.3), (1.0, 5.0))

RESCANS_PER_SCENE = {1: 194, 2: 160, 3: 68, 4: 31, 5: 8, 6: 7, 7: 7, 9: 1, 11: 2}
"""Number of scenes with that many rescans."""

RIGID_PER_RESCAN = {1: 0.15, 2: 0.20, 3: 0.20, 4: 0.15, 5: 0.12, 6: 0.09, 7: 0.04, 8: 0.02,
                    9: 0.01, 10: 0.01, 11: 0.005, 12: 0.003, 13: 0.002}
"""Moved objects per rescan: 10th percentile 1, median 3, 90th 6, max 13."""

REMOVED_PER_RESCAN = {0: 0.62, 1: 0.18, 2: 0.11, 3: 0.04, 4: 0.02, 5: 0.01, 6: 0.01,
                      8: 0.005, 15: 0.005}
"""Removed objects per rescan: median 0, 90th percentile 2, max 15."""

NONRIGID_PER_RESCAN = {0: 0.62, 1: 0.2, 2: 0.1, 3: 0.04, 4: 0.02, 5: 0.01, 7: 0.01}
"""Non-rigidly changed objects per rescan: median 0, 90th percentile 2, max 7."""

SYMMETRY_SHARES = {"none": 2234, "C2": 361, "C4": 139, "Cinf": 199}
"""Symmetry labels of the rigid entries."""

REAL_SUMMARY = {
    "rescans_per_scene": RESCANS_PER_SCENE,
    "rigid_per_rescan": {"p10": 1, "median": 3, "p90": 6, "max": 13},
    "removed_per_rescan": {"median": 0, "p90": 2, "max": 15},
    "nonrigid_per_rescan": {"median": 0, "p90": 2, "max": 7},
    "rotation_deg": {"p10": 2.2, "p25": 4.3, "median": 12.4, "p75": 50.8, "p90": 108.5,
                     "p99": 179.0},
    "tilt_deg": {"median": 3.4, "p90": 12.6, "p95": 26.0, "p99": 91.0},
    "scan_rotation_deg": {"p10": 7.5, "median": 54.0, "p90": 148.0},
    "scan_tilt_deg": {"median": 0.7, "p99": 6.0},
    "scan_translation_m": {"p10": 0.26, "median": 1.0, "p90": 3.3},
    "symmetry_share": {k: v / 2933 for k, v in SYMMETRY_SHARES.items()},
}
"""The real figures in the keys that :func:`rio3d.dataset.statistics.change_statistics`
computes for any dataset."""


def sample_quantiles(rng: np.random.Generator, q: tuple[tuple[float, float], ...],
                     lo: float = 0.0, hi: float = 1.0) -> float:
    """Draw from a distribution given by quantiles (inverse CDF, linear between them).

    ``lo`` and ``hi`` restrict the draw to that range of probabilities.
    """
    p = np.array([a for a, _ in q])
    v = np.array([b for _, b in q])
    return float(np.interp(rng.uniform(lo, hi), p, v))


def quantile_probability(q: tuple[tuple[float, float], ...], value: float) -> float:
    """The probability at which the quantile function reaches ``value``."""
    p = np.array([a for a, _ in q])
    v = np.array([b for _, b in q])
    return float(np.interp(value, v, p))


def sample_count(rng: np.random.Generator, table: dict[int, float]) -> int:
    """Draw from a probability (or frequency) table."""
    keys = np.array(list(table))
    w = np.array(list(table.values()), dtype=np.float64)
    return int(rng.choice(keys, p=w / w.sum()))
