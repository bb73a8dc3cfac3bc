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


def overlay_image(rescan_labels, objects: list[tuple[np.ndarray, np.ndarray, tuple]],
                  camera: Camera) -> np.ndarray:
    """The rescan in grey with objects (vertices, faces, colour) drawn over it: an object
    pixel wins where the object is no more than 15 cm behind the rescan's surface (so that an
    object drawn where the rescan has it is seen, not hidden by its own reconstruction)."""
    base = (rescan_labels.vertices, rescan_labels.faces,
            np.full((len(rescan_labels.vertices), 3), 205, np.uint8))
    lo = rescan_labels.vertices.min(axis=0)
    hi = rescan_labels.vertices.max(axis=0)
    floor = float(np.percentile(rescan_labels.vertices[:, 2], 2))
    img, depth = render_layers([base], camera, floor_z=floor, bounds=(lo, hi),
                               return_depth=True)
    if objects:
        layers = [(v, f, np.tile(np.asarray(c, np.uint8), (len(v), 1))) for v, f, c in objects]
        oimg, odepth = render_layers(layers, camera, floor_z=floor, bounds=(lo, hi),
                                     return_depth=True)
        win = np.isfinite(odepth) & (odepth < depth + 0.15)
        img = img.copy()
        img[win] = oimg[win]
    return img


def relocalization_picture(reference_labels, rescan_labels, predicted: dict[int, np.ndarray],
                           truth: dict[int, np.ndarray], captions: dict[int, str] | None = None,
                           size: tuple[int, int] = (560, 420), title: str = "",
                           correct: dict[int, bool] | None = None) -> np.ndarray:
    """Prediction (left) and ground truth (right) side by side, each object in its instance
    colour in both, so that the two can be compared object by object.

    Args:
        predicted, truth: instance id -> reference-to-rescan transform.
        captions: instance id -> text for the legend (e.g. label and whether it is correct).
        correct: instance id -> whether its prediction is right: the legend marks it green
            (right) or red (wrong) before its colour.
    """
    cam = Camera("top", *size)
    meshes = {i: instance_mesh(reference_labels, i) for i in set(predicted) | set(truth)}

    def objs(poses):
        return [(apply_transform(T, meshes[i][0]), meshes[i][1], instance_color(i))
                for i, T in sorted(poses.items()) if len(meshes[i][0])]

    left = overlay_image(rescan_labels, objs(predicted), cam)
    right = overlay_image(rescan_labels, objs(truth), cam)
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
