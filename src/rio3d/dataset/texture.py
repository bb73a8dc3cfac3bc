"""Vertex colours of a textured mesh (3RScan's ``mesh.refined.v2.obj`` with its
``mesh.refined.mtl`` and ``mesh.refined_0.png``).

Real 3RScan meshes carry their colour in a texture atlas, not per vertex. Each vertex takes
the mean of the texture at the corners of the faces that use it (the nearest texel; OBJ's
``v`` runs up from the image's bottom row). Vertices that no textured face uses are grey.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rio3d.dataset.obj import Mesh
from rio3d.errors import DatasetError

GREY = 128


def material_texture(mtl_path: str | Path, material: str | None = None) -> Path | None:
    """The diffuse texture (``map_Kd``) of ``material`` in a material library (the first
    material's when ``material`` is None or not found); None when the library is missing or
    names no texture."""
    path = Path(mtl_path)
    try:
        lines = path.read_text(errors="replace").splitlines()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror}") from None
    maps: dict[str | None, str] = {}
    current = None
    for ln in lines:
        ln = ln.strip()
        if ln.startswith("newmtl "):
            current = ln[7:].strip()
        elif ln.startswith("map_Kd ") and current not in maps:
            maps[current] = ln.split()[-1]  # the file name comes last, after any options
    name = maps.get(material) or next(iter(maps.values()), None)
    return None if name is None else path.parent / name


def texture_vertex_colors(mesh: Mesh, image: np.ndarray) -> np.ndarray:
    """``(N, 3)`` uint8 vertex colours sampled from ``image`` (``(H, W, 3)`` or ``(H, W)``)
    at the mesh's face-corner texture coordinates (see the module docstring).

    Raises:
        ValueError: the mesh has no per-face texture coordinates.
    """
    if mesh.uvs is None or mesh.face_uvs is None:
        raise ValueError("the mesh has no face texture coordinates")
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    img = img[..., :3]
    h, w = img.shape[:2]
    uv = np.asarray(mesh.uvs, np.float64)[np.asarray(mesh.face_uvs).reshape(-1)]
    col = np.clip(np.floor(np.mod(uv[:, 0], 1.0) * w), 0, w - 1).astype(np.int64)
    row = np.clip(np.floor((1.0 - np.mod(uv[:, 1], 1.0)) * h), 0, h - 1).astype(np.int64)
    texels = img[row, col].astype(np.float64)
    corners = np.asarray(mesh.faces).reshape(-1)
    n = len(mesh.vertices)
    sums = np.zeros((n, 3))
    np.add.at(sums, corners, texels)
    counts = np.bincount(corners, minlength=n)[:, None]
    out = np.full((n, 3), float(GREY))
    used = counts[:, 0] > 0
    out[used] = sums[used] / counts[used]
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def mesh_vertex_colors(mesh: Mesh, folder: str | Path, mtl_name: str | None = None
                       ) -> np.ndarray | None:
    """A mesh's vertex colours: its own (``v x y z r g b``), else sampled from its texture
    (the ``mtllib`` beside it, or ``mtl_name`` in ``folder``), else None (no colour known).

    Raises:
        DatasetError: the texture exists but cannot be read as an image.
    """
    if mesh.colors is not None:
        return np.asarray(mesh.colors, np.uint8)
    if mesh.uvs is None or mesh.face_uvs is None:
        return None
    lib = mesh.material_library or mtl_name
    if lib is None:
        return None
    tex = material_texture(Path(folder) / lib, mesh.material)
    if tex is None or not tex.is_file():
        return None
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(tex) as im:
            image = np.asarray(im.convert("RGB"))
    except (UnidentifiedImageError, OSError) as exc:
        raise DatasetError(tex, f"cannot read the texture: {exc}") from None
    return texture_vertex_colors(mesh, image)
