"""Ground truth as a careful annotator would give it: fitted to the scans, with stated noise.

The simulation knows each object's exact pose, but the scans do not show it exactly: the
simulated camera drift bends the fused meshes by a centimetre or more. A real annotation
(3RScan aligned each changed object by Procrustes on corresponding keypoints clicked on the
reference and the rescan) is a best fit to the reconstructions, not the true motion. So the
generator defines

- each rescan's transform (rescan to reference) as the best rigid fit of the rescan's static
  geometry (every annotated instance that did not change, structure included) onto the same
  instances of the reference scan;
- each moved object's transform (reference to rescan) as the best rigid fit of the object's
  labelled reference vertices onto its labelled rescan vertices;

each found by point-to-plane ICP (:func:`rio3d.geometry.icp.icp_refine`, deterministic)
started at the exact simulation pose. Then an explicit annotation noise is added, modelled
on how 3RScan's poses were made: :attr:`AnnotationConfig.clicks` keypoints spread over the
fitted points (farthest-point order) are "clicked" on both scans with isotropic Gaussian
error :attr:`AnnotationConfig.click_noise_m`, and the annotated pose is Kabsch on the clicks.
The default (6 clicks, 5 mm) is a modelling choice, not a measured figure: a careful click
on a fused mesh of 2.5 cm voxels lands within a few millimetres of the intended point.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rio3d.geometry.icp import icp_refine, vertex_normals
from rio3d.geometry.procrustes import kabsch
from rio3d.geometry.transforms import apply_transform


@dataclass
class AnnotationConfig:
    """How the generator's ground truth is annotated.

    Attributes:
        best_fit: fit each rescan's and each moved object's transform to the fused scans
            (False keeps the exact simulation poses, as generator version 1 did).
        fit_distance: ICP correspondence distance (metres).
        fit_iterations: ICP iterations at most.
        fit_points: at most this many source points enter a fit (evenly spaced in the
            vertex order).
        clicks: keypoints "clicked" per annotated pose (at least 3 for noise to apply).
        click_noise_m: standard deviation of each click's error along each axis (metres);
            0 for a noise-free best fit.
        min_points: a fit needs this many points on each side; otherwise the exact pose is
            kept.
        max_object_shift: a moved object's fit that moves its centre further than this from
            the simulation pose is degenerate (one scan sees too little of the object, a
            face or two, and ICP slides along it), so the simulation pose is kept
            (generator version 5; the scans' drift moves a fit by a centimetre or two, a
            degenerate fit by decimetres). Turns are not bounded: a symmetric object may
            spin about its axis in a sound fit. None: no bound (the ``simple`` and ``tiny``
            presets, whose larger drift can move a sound fit further).
    """

    best_fit: bool = True
    fit_distance: float = 0.05
    fit_iterations: int = 40
    fit_points: int = 30000
    clicks: int = 6
    click_noise_m: float = 0.005
    min_points: int = 30
    max_object_shift: float | None = 0.04


@dataclass
class FusedScan:
    """A fused scan as the annotator sees it: its mesh in its own coordinates and the
    instance of each vertex (0 for none)."""

    vertices: np.ndarray
    faces: np.ndarray
    instance: np.ndarray

    @cached_property
    def normals(self) -> np.ndarray:
        """Unit vertex normals (computed once)."""
        return vertex_normals(self.vertices, self.faces)

    def select(self, instances: np.ndarray | list[int]) -> np.ndarray:
        """A mask of the vertices of the given instances."""
        return np.isin(self.instance, np.asarray(list(instances), dtype=np.int64))


def _evenly(points: np.ndarray, n: int) -> np.ndarray:
    if len(points) <= n:
        return points
    return points[np.linspace(0, len(points) - 1, n).astype(np.int64)]


def best_fit(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray,
             init: np.ndarray, cfg: AnnotationConfig) -> np.ndarray:
    """The rigid transform that best puts ``source`` onto the surface of ``target``
    (point-to-plane ICP from ``init``); ``init`` where either side is too small."""
    if len(source) < cfg.min_points or len(target) < cfg.min_points:
        return np.asarray(init, dtype=np.float64).copy()
    T, _ = icp_refine(_evenly(np.asarray(source, np.float64), cfg.fit_points), target,
                      target_normals, init, cfg.fit_distance, cfg.fit_iterations)
    return T


def fit_is_plausible(source: np.ndarray, fitted: np.ndarray, init: np.ndarray,
                     max_shift: float) -> bool:
    """Whether a fit stays near its starting pose: it moves the centre of ``source`` by at
    most ``max_shift``."""
    c = np.asarray(source, np.float64).mean(axis=0, keepdims=True)
    return float(np.linalg.norm(apply_transform(fitted, c) - apply_transform(init, c))) \
        <= max_shift


def spread_points(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` well-spread points of ``points``: farthest-point order from a random start."""
    P = np.asarray(points, dtype=np.float64)
    idx = [int(rng.integers(len(P)))]
    d = np.linalg.norm(P - P[idx[0]], axis=1)
    for _ in range(1, min(k, len(P))):
        idx.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(P - P[idx[-1]], axis=1))
    return P[idx]


def click_noise(points: np.ndarray, T: np.ndarray, rng: np.random.Generator,
                cfg: AnnotationConfig) -> np.ndarray:
    """The pose an annotator would get from noisy clicks: Kabsch from ``cfg.clicks`` spread
    ``points`` (source coordinates) to where ``T`` puts them, each click off by Gaussian
    noise of ``cfg.click_noise_m`` per axis on either side."""
    if cfg.click_noise_m <= 0 or cfg.clicks < 3 or len(points) < cfg.clicks:
        return np.asarray(T, dtype=np.float64).copy()
    P = spread_points(points, cfg.clicks, rng)
    Q = apply_transform(T, P)
    s = cfg.click_noise_m
    return kabsch(P + rng.normal(0.0, s, P.shape), Q + rng.normal(0.0, s, Q.shape))


def annotate_rescan(reference: FusedScan, rescan: FusedScan, scan_transform: np.ndarray,
                    moved: dict[int, np.ndarray], static: list[int],
                    rng: np.random.Generator, cfg: AnnotationConfig
                    ) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """The annotated transforms of one rescan.

    Args:
        reference, rescan: the fused scans, each in its own coordinates.
        scan_transform: the exact rescan-to-reference transform.
        moved: the exact reference-to-rescan transform of each moved instance.
        static: the instances annotated in both scans that did not change.
        rng: the annotation noise's generator.

    Returns:
        ``(rescan-to-reference transform, {instance: reference-to-rescan transform})``.
    """
    if not cfg.best_fit:
        return np.asarray(scan_transform, np.float64), dict(moved)
    src = rescan.vertices[rescan.select(static)]
    tmask = reference.select(static)
    M = best_fit(src, reference.vertices[tmask], reference.normals[tmask], scan_transform,
                 cfg)
    if len(src) >= cfg.min_points:
        M = click_noise(src, M, rng, cfg)
    out = {}
    for inst in sorted(moved):
        src = reference.vertices[reference.instance == inst]
        tmask = rescan.instance == inst
        T = best_fit(src, rescan.vertices[tmask], rescan.normals[tmask], moved[inst], cfg)
        if cfg.max_object_shift is not None and len(src) and \
                not fit_is_plausible(src, T, moved[inst], cfg.max_object_shift):
            T = np.asarray(moved[inst], np.float64).copy()
        if len(src) >= cfg.min_points and tmask.sum() >= cfg.min_points:
            T = click_noise(src, T, rng, cfg)
        out[inst] = T
    return M, out
