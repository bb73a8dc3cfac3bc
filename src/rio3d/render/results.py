"""Qualitative pictures of re-localization: the rescan with each source object drawn at its
predicted pose, one colour per instance, next to the ground truth."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from rio3d.dataset.colors import instance_color
from rio3d.geometry.transforms import apply_transform
from rio3d.render.raycast import Camera, render_layers


def instance_mesh(labels, instance: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of one instance of a labels PLY (faces with all vertices on it)."""
    sel = labels.object_id == instance
    v_idx = np.flatnonzero(sel)
    remap = np.full(len(sel), -1, np.int64)
    remap[v_idx] = np.arange(len(v_idx))
    f = labels.faces
    f = f[np.all(sel[f], axis=1)] if len(f) else f
    return labels.vertices[v_idx].astype(np.float64), remap[f] if len(f) else f


def rescan_render(rescan_labels, camera: Camera
                  ) -> tuple[np.ndarray, np.ndarray, float, tuple[np.ndarray, np.ndarray]]:
    """The rescan alone in grey, as :func:`overlay_image` draws objects over it: ``(image,
    depths, floor height, framed box)``."""
    base = (rescan_labels.vertices, rescan_labels.faces,
            np.full((len(rescan_labels.vertices), 3), 205, np.uint8))
    bounds = (rescan_labels.vertices.min(axis=0), rescan_labels.vertices.max(axis=0))
    floor = float(np.percentile(rescan_labels.vertices[:, 2], 2))
    img, depth = render_layers([base], camera, floor_z=floor, bounds=bounds,
                               return_depth=True)
    return img, depth, floor, bounds


def overlay_image(rescan_labels, objects: list[tuple[np.ndarray, np.ndarray, tuple]],
                  camera: Camera, base: tuple | None = None) -> np.ndarray:
    """The rescan in grey with objects (vertices, faces, colour) drawn over it: an object
    pixel wins where the object is no more than 15 cm behind the rescan's surface (so that an
    object drawn where the rescan has it is seen, not hidden by its own reconstruction).
    ``base``: the rescan's :func:`rescan_render` with this camera, when already made."""
    img, depth, floor, bounds = base if base is not None else \
        rescan_render(rescan_labels, camera)
    if objects:
        layers = [(v, f, np.tile(np.asarray(c, np.uint8), (len(v), 1))) for v, f, c in objects]
        oimg, odepth = render_layers(layers, camera, floor_z=floor, bounds=bounds,
                                     return_depth=True)
        win = np.isfinite(odepth) & (odepth < depth + 0.15)
        img = img.copy()
        img[win] = oimg[win]
    return img


class PairRenderer:
    """What the pictures of one (reference, rescan) pair share, made once for all of them
    (one picture per method): the rescan's own render, each instance's mesh, and the
    overlay of each set of poses (the ground truth's is the same for every method)."""

    def __init__(self, reference_labels, rescan_labels, size: tuple[int, int] = (560, 420)
                 ) -> None:
        self.reference_labels = reference_labels
        self.rescan_labels = rescan_labels
        self.size = size
        self.camera = Camera("top", *size)
        self._base: tuple | None = None
        self._meshes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._overlays: dict[tuple, np.ndarray] = {}

    def mesh(self, instance: int) -> tuple[np.ndarray, np.ndarray]:
        """The instance's vertices and faces in the reference (:func:`instance_mesh`)."""
        if instance not in self._meshes:
            self._meshes[instance] = instance_mesh(self.reference_labels, instance)
        return self._meshes[instance]

    def overlay(self, poses: dict[int, np.ndarray]) -> np.ndarray:
        """The rescan with each instance drawn at its pose (instance id -> reference-to-rescan
        transform) in its instance colour (:func:`overlay_image`)."""
        items = sorted((int(i), np.asarray(T, np.float64)) for i, T in poses.items())
        key = tuple((i, T.tobytes()) for i, T in items)
        if key not in self._overlays:
            if self._base is None:
                self._base = rescan_render(self.rescan_labels, self.camera)
            objects = [(apply_transform(T, self.mesh(i)[0]), self.mesh(i)[1],
                        instance_color(i)) for i, T in items if len(self.mesh(i)[0])]
            self._overlays[key] = overlay_image(self.rescan_labels, objects, self.camera,
                                                self._base)
        return self._overlays[key]


def relocalization_picture(reference_labels, rescan_labels, predicted: dict[int, np.ndarray],
                           truth: dict[int, np.ndarray], captions: dict[int, str] | None = None,
                           size: tuple[int, int] = (560, 420), title: str = "",
                           correct: dict[int, bool] | None = None,
                           renderer: PairRenderer | None = None) -> np.ndarray:
    """Prediction (left) and ground truth (right) side by side, each object in its instance
    colour in both, so that the two can be compared object by object.

    Args:
        predicted, truth: instance id -> reference-to-rescan transform.
        captions: instance id -> text for the legend (e.g. label and whether it is correct).
        correct: instance id -> whether its prediction is right: the legend marks it green
            (right) or red (wrong) before its colour.
        renderer: the pair's :class:`PairRenderer` (of these labels and ``size``), to share
            its renders between the pictures of several methods; default: a new one.
    """
    renderer = renderer or PairRenderer(reference_labels, rescan_labels, size)
    if renderer.size != tuple(size):
        raise ValueError(f"the renderer draws {renderer.size}, not {tuple(size)}")
    meshes = {i: renderer.mesh(i) for i in set(predicted) | set(truth)}
    left = renderer.overlay(predicted)
    right = renderer.overlay(truth)
    legend_h = 18 * (1 + len(meshes)) + 10
    W = 2 * size[0] + 10
    canvas = Image.new("RGB", (W, size[1] + 24 + legend_h), (255, 255, 255))
    canvas.paste(Image.fromarray(left), (0, 24))
    canvas.paste(Image.fromarray(right), (size[0] + 10, 24))
    d = ImageDraw.Draw(canvas)
    d.text((6, 5), f"prediction {title}", fill=(0, 0, 0))
    d.text((size[0] + 16, 5), "ground truth", fill=(0, 0, 0))
    y = size[1] + 30
    x = 6
    if correct:
        x = 24
        for k, i in enumerate(sorted(meshes)):
            if i in correct:
                mark = (40, 180, 60) if correct[i] else (220, 50, 40)
                d.rectangle([6, y + 18 * k + 2, 18, y + 18 * k + 14], fill=mark)
    for i in sorted(meshes):
        d.rectangle([x, y + 2, x + 12, y + 14], fill=instance_color(i))
        d.text((x + 18, y + 2), (captions or {}).get(i, f"instance {i}"), fill=(0, 0, 0))
        y += 18
    return np.asarray(canvas)
