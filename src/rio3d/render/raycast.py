"""Rendering meshes and point clouds to images on the CPU with Open3D's ray caster.

The ceiling is cut away (everything above ``clip_height`` over the floor), so that a view
from above shows the room's furniture, as in the qualitative figures of the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
from PIL import Image

from rio3d.utils.io import atomic_open


@dataclass
class Camera:
    """A pinhole (``perspective``) or orthographic (``top``) camera looking at a box."""

    view: str = "top"
    width: int = 800
    height: int = 600

    def eye(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Where a perspective camera stands: above a corner of the box, looking in."""
        centre, ext = (lo + hi) / 2, hi - lo
        radius = float(np.linalg.norm(ext[:2])) * 0.75 + 0.5
        eye = centre + np.array([-0.55, -0.8, 0.0]) / np.linalg.norm([-0.55, -0.8]) * radius
        eye[2] = hi[2] + radius * 0.6
        return eye

    def rays(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(H*W, 6)`` rays covering the box ``lo``..``hi`` (z up)."""
        W, H = self.width, self.height
        centre = (lo + hi) / 2
        ext = hi - lo
        if self.view == "top":
            scale = max(ext[0] / W, ext[1] / H) * 1.05
            u = (np.arange(W) + 0.5 - W / 2) * scale
            v = (np.arange(H) + 0.5 - H / 2) * scale
            X, Y = np.meshgrid(centre[0] + u, centre[1] - v)
            origins = np.stack([X, Y, np.full_like(X, hi[2] + 1.0)], -1).reshape(-1, 3)
            dirs = np.broadcast_to([0.0, 0.0, -1.0], origins.shape)
            return np.concatenate([origins, dirs], axis=1)
        if self.view != "perspective":
            raise ValueError(f"unknown view {self.view!r} (expected top or perspective)")
        eye = self.eye(lo, hi)
        target = centre.copy()
        target[2] = lo[2]
        f = target - eye
        f /= np.linalg.norm(f)
        r = np.cross(f, [0, 0, 1.0])
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        fov = np.radians(55)
        fx = (W / 2) / np.tan(fov / 2)
        px, py = np.meshgrid(np.arange(W) + 0.5 - W / 2, np.arange(H) + 0.5 - H / 2)
        d = f[None, None] * fx + r[None, None] * px[..., None] - u[None, None] * py[..., None]
        d = d.reshape(-1, 3)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.concatenate([np.broadcast_to(eye, d.shape), d], axis=1)


def _clip(vertices: np.ndarray, faces: np.ndarray, z_max: float) -> np.ndarray:
    if len(faces) == 0:
        return faces
    keep = vertices[faces][:, :, 2].min(axis=1) < z_max
    return faces[keep]


def _points_as_mesh(points: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Tiny flat squares for a point cloud, facing up (seen from above and the side)."""
    n = len(points)
    h = size / 2
    offs = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]])
    v = (points[:, None, :] + offs[None]).reshape(-1, 3)
    base = 4 * np.arange(n)[:, None]
    f = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return v, f


def render_layers(layers: list[tuple[np.ndarray, np.ndarray, np.ndarray]], camera: Camera,
                  clip_height: float | None = 2.0, floor_z: float | None = None,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None,
                  background: tuple[int, int, int] = (255, 255, 255),
                  return_depth: bool = False) -> np.ndarray:
    """Render meshes (or point clouds: faces of shape (0, 3)) with per-vertex colours.

    Args:
        layers: ``(vertices, faces, colours uint8 (N, 3))`` each; later layers are drawn
            into the same scene (use them for objects overlaid on a scan).
        camera: the view.
        clip_height: cut away what lies more than this above the floor (the ceiling).
        floor_z: the floor height (default: a low percentile of the first layer's z).
        bounds: the box to frame (default: the first layer's, clipped).

        return_depth: also return the ray distance of each pixel (inf where nothing).

    Returns:
        ``(H, W, 3)`` uint8 image (and ``(H, W)`` float32 depths with ``return_depth``).
    """
    if not layers:
        raise ValueError("nothing to render")
    v0 = np.asarray(layers[0][0], dtype=np.float64)
    if floor_z is None:
        floor_z = float(np.percentile(v0[:, 2], 2)) if len(v0) else 0.0
    z_max = np.inf if clip_height is None else floor_z + clip_height
    prepared = []
    for v, f, c in layers:
        v = np.asarray(v, dtype=np.float64)
        f = np.asarray(f, dtype=np.int64).reshape(-1, 3)
        c = np.asarray(c, dtype=np.uint8)
        if len(f) == 0:  # point cloud
            keep = v[:, 2] < z_max
            v, c = v[keep], c[keep]
            v, f = _points_as_mesh(v, 0.03)
            c = np.repeat(c, 4, axis=0)
        f = _clip(v, f, z_max)
        if len(f):
            prepared.append((v, f, c))
    if not prepared:
        img = np.full((camera.height, camera.width, 3), background, np.uint8)
        inf = np.full((camera.height, camera.width), np.inf, np.float32)
        return (img, inf) if return_depth else img
    if bounds is None:
        pts = prepared[0][0][np.unique(prepared[0][1])]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    else:
        lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    scene = o3d.t.geometry.RaycastingScene()
    colors, geoms = [], []
    for v, f, c in prepared:
        if camera.view == "perspective":  # cull faces turned away (walls seen from outside)
            n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
            toward = np.einsum("ij,ij->i", n, camera.eye(lo, hi) - v[f[:, 0]]) > 0
            small = np.linalg.norm(n, axis=1) < 1e-12
            f = f[toward | small]
            if len(f) == 0:
                continue
        gid = scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)),
                                  o3d.core.Tensor(f.astype(np.uint32)))
        geoms.append(gid)
        colors.append((v, f, c))
    rays = camera.rays(lo, hi)
    ans = scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
    hit = np.isfinite(ans["t_hit"].numpy())
    gid = ans["geometry_ids"].numpy().astype(np.int64)
    prim = ans["primitive_ids"].numpy().astype(np.int64)
    uv = ans["primitive_uvs"].numpy()
    nrm = ans["primitive_normals"].numpy()
    img = np.tile(np.asarray(background, np.float64), (len(rays), 1))
    light = np.array([0.3, -0.4, 0.85])
    light /= np.linalg.norm(light)
    for k, g in enumerate(geoms):
        sel = hit & (gid == g)
        if not sel.any():
            continue
        _, f, c = colors[k]
        tri = f[prim[sel]]
        w1, w2 = uv[sel, 0], uv[sel, 1]
        col = (c[tri[:, 0]] * (1 - w1 - w2)[:, None] + c[tri[:, 1]] * w1[:, None]
               + c[tri[:, 2]] * w2[:, None])
        n = nrm[sel]
        shade = 0.55 + 0.45 * np.abs(n @ light)
        img[sel] = col * shade[:, None]
    out = np.clip(img, 0, 255).astype(np.uint8).reshape(camera.height, camera.width, 3)
    if return_depth:
        depth = ans["t_hit"].numpy().astype(np.float32).reshape(camera.height, camera.width)
        return out, depth
    return out


def render_scan(scan, camera: Camera | None = None, color_by: str = "instance",
                clip_height: float = 2.0) -> np.ndarray:
    """Render a :class:`~rio3d.dataset.Scan`: its mesh coloured by instance (walls, floor and
    ceiling in greys) or by the mesh's own colours (``color_by="rgb"``)."""
    camera = camera or Camera()
    if color_by == "instance":
        from rio3d.render.palette import display_colors

        lab = scan.labels
        v, f, c = lab.vertices, lab.faces, display_colors(lab.object_id, lab.rio27)
    elif color_by == "rgb":
        m = scan.mesh
        v, f = m.vertices, m.faces
        c = m.colors if m.colors is not None else np.full((len(v), 3), 170, np.uint8)
    else:
        raise ValueError(f"color_by must be 'instance' or 'rgb', not {color_by!r}")
    return render_layers([(v, f, c)], camera, clip_height=clip_height)


def save_png(path: str | Path, image: np.ndarray) -> None:
    """Write an RGB image as PNG, atomically."""
    with atomic_open(path, "wb") as f:
        Image.fromarray(np.asarray(image, np.uint8)).save(f, format="PNG")


def side_by_side(images: list[np.ndarray], titles: list[str] | None = None,
                 gap: int = 10) -> np.ndarray:
    """Images next to each other on white, with optional titles above."""
    from PIL import ImageDraw

    h = max(im.shape[0] for im in images)
    top = 24 if titles else 0
    W = sum(im.shape[1] for im in images) + gap * (len(images) - 1)
    canvas = Image.new("RGB", (W, h + top), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    x = 0
    for i, im in enumerate(images):
        canvas.paste(Image.fromarray(im), (x, top))
        if titles:
            draw.text((x + 6, 5), titles[i], fill=(0, 0, 0))
        x += im.shape[1] + gap
    return np.asarray(canvas)
