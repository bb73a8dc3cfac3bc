"""A simulated hand-held RGB-D scanner: trajectories, ray-cast frames and sensor noise.

The sensor imitates the Tango devices of 3RScan: 224 x 172 depth and 960 x 540 colour with
the intrinsics of the format notes (varying a little per scan), held sideways so that the
stored images are turned by 90 degrees, depth that gets noisier with distance and is missing
at grazing angles, on dark glossy surfaces and beyond a few metres, millimetre quantisation,
and camera poses with a small drift.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import gaussian_filter1d

from rio3d.geometry.rotations import axis_angle_matrix
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.synth.scene import Occupancy, SceneState

if TYPE_CHECKING:  # Open3D is imported where a scan is rendered, not with the settings
    import open3d as o3d

DEPTH_W, DEPTH_H = 224, 172
COLOR_W, COLOR_H = 960, 540
COLOR_K = np.array([[756.832, 0.0, 492.889], [0.0, 756.026, 270.419], [0.0, 0.0, 1.0]])


VERSION4_DRIFT = {"pose_drift_m": 0.0008, "pose_drift_deg": 0.03}
"""The pose drift of generator versions 1 to 4, kept by the ``simple`` and ``tiny`` presets
(version 5 halved it for the ``default`` preset, so that one rigid transform per rescan fits
the fused geometry; see ``docs/synthetic-data.md``)."""


@dataclass
class SensorConfig:
    """The sensor model and how the operator scans; every default, and where it comes from,
    is listed in ``docs/synthetic-data.md`` ("Scanning").

    Attributes:
        max_range: depth beyond this is never returned (metres).
        falloff: from here on, returns get increasingly sparse up to ``max_range``.
        noise_a, noise_b: axial noise sigma(z) = a + b (z - 0.4)^2 (metres).
        grazing_cos: below this cosine of incidence depth is dropped.
        dropout: share of random missing pixels.
        material_scale: multiplies each part's own dropout (dark glossy screens, glass).
        edge_jump, edge_dropout: where neighbouring depths differ by more than ``edge_jump``
            times the depth, this share of the pixels is lost (the sensor's filter of flying
            pixels).
        pose_drift_m, pose_drift_deg: standard deviation of the pose random walk per frame
            (metres / degrees).
        device_height: (min, max) height the device is held at (metres).
        waypoints: (min, max) waypoints of the loop the operator walks.
        skip_targets: share of the gaze targets (objects, wall points) the operator skips,
            so scans miss different parts of the room.
    """

    max_range: float = 4.5
    falloff: float = 3.2
    noise_a: float = 0.0012
    noise_b: float = 0.0019
    grazing_cos: float = 0.17
    dropout: float = 0.02
    material_scale: float = 1.0
    edge_jump: float = 0.1
    edge_dropout: float = 0.7
    pose_drift_m: float = 0.0004
    pose_drift_deg: float = 0.015
    device_height: tuple[float, float] = (1.2, 1.7)
    waypoints: tuple[int, int] = (3, 6)
    skip_targets: float = 0.2


@dataclass
class SceneMesh:
    """All triangles of a scene state in world coordinates, with per-triangle attributes."""

    vertices: np.ndarray
    faces: np.ndarray
    instance: np.ndarray
    color: np.ndarray
    dropout: np.ndarray

    @staticmethod
    def from_state(state: SceneState) -> SceneMesh:
        vs, fs, ins, cols, drops, off = [], [], [], [], [], 0
        for inst in sorted(state.instances.values(), key=lambda i: i.id):
            for p in inst.model.parts:
                vs.append(apply_transform(inst.pose, p.vertices))
                fs.append(p.faces + off)
                n = len(p.faces)
                ins.append(np.full(n, inst.id, np.int32))
                cols.append(np.tile(np.asarray(p.color, np.float32), (n, 1)))
                drops.append(np.full(n, p.depth_dropout, np.float32))
                off += len(p.vertices)
        return SceneMesh(np.concatenate(vs), np.concatenate(fs), np.concatenate(ins),
                         np.concatenate(cols), np.concatenate(drops))

    def raycaster(self) -> o3d.t.geometry.RaycastingScene:
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(self.vertices.astype(np.float32)),
                            o3d.core.Tensor(self.faces.astype(np.uint32)))
        return scene


def depth_intrinsics(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(depth K, colour K) of one scan: Tango-like, varying by about a percent."""
    Kc = COLOR_K.copy()
    Kc[0, 0] *= 1 + rng.normal(0, 0.006)
    Kc[1, 1] = Kc[0, 0] * COLOR_K[1, 1] / COLOR_K[0, 0]
    Kc[0, 2] += rng.normal(0, 2.0)
    Kc[1, 2] += rng.normal(0, 2.0)
    Kd = Kc.copy()
    Kd[0] *= DEPTH_W / COLOR_W
    Kd[1] *= DEPTH_H / COLOR_H
    return Kd, Kc


def look_pose(eye: np.ndarray, target: np.ndarray, roll_deg: float = 0.0) -> np.ndarray:
    """Camera-to-world pose (OpenCV axes) looking from ``eye`` at ``target``, held sideways.

    The device is held in portrait, so the stored image's x axis points down the world and
    its y axis to the left (the official viewer turns images 90 degrees clockwise).
    """
    f = target - eye
    f = f / np.linalg.norm(f)
    up = np.array([0.0, 0.0, 1.0])
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-6:
        r = np.array([1.0, 0.0, 0.0])
    r /= np.linalg.norm(r)
    down = np.cross(f, r)
    R_upright = np.stack([r, down, f], axis=1)
    R = R_upright @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])  # sideways: x = down
    if roll_deg:
        R = axis_angle_matrix(f, np.radians(roll_deg)) @ R
    return make_transform(R, eye)


def _grid_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
               ) -> list[tuple[int, int]]:
    """Breadth-first shortest path on an 8-connected grid of free cells."""
    from collections import deque

    prev = {start: start}
    q = deque([start])
    nx, ny = free.shape
    steps = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]
    while q:
        c = q.popleft()
        if c == goal:
            break
        for dx, dy in steps:
            n = (c[0] + dx, c[1] + dy)
            if 0 <= n[0] < nx and 0 <= n[1] < ny and free[n] and n not in prev:
                prev[n] = c
                q.append(n)
    if goal not in prev:
        return [start, goal]
    path = [goal]
    while path[-1] != start:
        path.append(prev[path[-1]])
    return path[::-1]


def trajectory(state: SceneState, rng: np.random.Generator, n_frames: int,
               cfg: SensorConfig | None = None) -> np.ndarray:
    """True camera-to-world poses of a hand-held scan through the room's free space.

    The operator walks a loop through 3 to 6 waypoints (``cfg.waypoints``) in the free
    floor, holding the device at 1.2 to 1.7 m (``cfg.device_height``), looking around at
    furniture and walls (pitched down), with hand shake.
    """
    cfg = cfg or SensorConfig()
    occ = Occupancy(state.room, resolution=0.1)
    for inst in state.instances.values():
        if inst.structure or inst.parent is not None:
            continue
        from rio3d.synth.scene import footprint

        occ.place(footprint(inst.model, inst.pose), inst.id)
    free = occ.free_cells(margin_cells=3)
    if free.sum() < 5:
        free = occ.free_cells(margin_cells=1)
    if free.sum() < 2:
        free = occ.inside.copy()
    cells = np.argwhere(free)
    centre = cells.mean(axis=0)
    k = int(rng.integers(cfg.waypoints[0], cfg.waypoints[1] + 1))
    picks = cells[rng.choice(len(cells), size=min(k, len(cells)), replace=False)]
    ang = np.arctan2(picks[:, 1] - centre[1], picks[:, 0] - centre[0])
    picks = picks[np.argsort(ang)]
    if rng.random() < 0.5:
        picks = picks[::-1]
    pts: list[tuple[int, int]] = []
    loop = [*map(tuple, picks), tuple(picks[0])]
    for a, b in zip(loop[:-1], loop[1:], strict=True):
        seg = _grid_path(free, a, b)
        pts.extend(seg if not pts else seg[1:])
    xy = occ.origin + (np.asarray(pts, float) + 0.5) * occ.res
    # resample by arc length, then smooth
    d = np.r_[0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    if d[-1] < 1e-6:
        xy = xy[:1] + rng.normal(0, 0.05, (2, 2))
        d = np.r_[0, np.linalg.norm(xy[1] - xy[0])]
    s = np.linspace(0, d[-1], n_frames)
    path = np.stack([np.interp(s, d, xy[:, 0]), np.interp(s, d, xy[:, 1])], axis=1)
    path = gaussian_filter1d(path, sigma=max(1.0, n_frames / 60), axis=0, mode="nearest")
    h_lo, h_hi = cfg.device_height
    height = rng.uniform(h_lo, h_hi) + 0.08 * np.sin(np.linspace(0, rng.uniform(2, 6) * np.pi,
                                                                 n_frames))
    height = np.clip(height, h_lo, h_hi)
    # gaze targets: object centres and points on the walls, visited in order of their
    # direction from the room centre, so that one lap sweeps the whole room; a random share
    # is skipped, so that every scan misses different parts
    targets = []
    for inst in state.instances.values():
        if inst.model.label in ("floor", "ceiling", "wall"):
            continue
        lo, hi = inst.model.bounds()
        targets.append(apply_transform(inst.pose, ((lo + hi) / 2)[None])[0])
    for a, b in state.room.edges:
        L = float(np.linalg.norm(b - a))
        for s_ in np.arange(0.5, L, 1.2):
            p = a + (b - a) * (s_ / L)
            targets.append(np.array([p[0], p[1], rng.uniform(0.3, 1.6)]))
    targets = np.asarray(targets)
    keep = rng.random(len(targets)) > cfg.skip_targets
    targets = targets[keep] if keep.sum() >= 2 else targets
    room_c = np.r_[state.room.polygon.mean(axis=0), 0.0]
    az = np.arctan2(targets[:, 1] - room_c[1], targets[:, 0] - room_c[0])
    order = np.argsort((az - rng.uniform(-np.pi, np.pi)) % (2 * np.pi))
    if rng.random() < 0.5:
        order = order[::-1]
    tgt = targets[order] + rng.normal(0, 0.1, (len(order), 3))
    tgt[:, 2] = np.clip(tgt[:, 2], 0.2, state.room.height - 0.3)
    n_t = len(tgt)
    key = np.linspace(0, n_frames - 1, n_t)
    look = np.stack([np.interp(np.arange(n_frames), key, tgt[:, j]) for j in range(3)], axis=1)
    look = gaussian_filter1d(look, sigma=max(1.0, n_frames / (4 * n_t)), axis=0,
                             mode="nearest")
    poses = []
    for i in range(n_frames):
        eye = np.array([path[i, 0], path[i, 1], height[i]])
        t = look[i]
        if np.linalg.norm(t[:2] - eye[:2]) < 0.6:  # never look straight down
            dxy = t[:2] - eye[:2]
            dxy = dxy / (np.linalg.norm(dxy) + 1e-9) * 0.6
            t = np.array([eye[0] + dxy[0], eye[1] + dxy[1], t[2]])
        poses.append(look_pose(eye, t, roll_deg=float(rng.normal(0, 2.0))))
    return np.stack(poses)


def drift(poses: np.ndarray, rng: np.random.Generator, cfg: SensorConfig) -> np.ndarray:
    """The poses a SLAM system would report: the true ones with a slow random-walk drift."""
    n = len(poses)
    dt = np.cumsum(rng.normal(0, cfg.pose_drift_m, (n, 3)), axis=0)
    dr = np.cumsum(rng.normal(0, cfg.pose_drift_deg, (n, 3)), axis=0)
    out = poses.copy()
    for i in range(n):
        ang = np.radians(np.linalg.norm(dr[i]))
        R = axis_angle_matrix(dr[i], ang) if ang > 0 else np.eye(3)
        out[i, :3, :3] = R @ poses[i, :3, :3]
        out[i, :3, 3] = poses[i, :3, 3] + dt[i]
    return out


@dataclass
class Frame:
    """One rendered frame (at depth resolution)."""

    depth: np.ndarray  # (H, W) float32 metres, 0 = invalid
    color: np.ndarray  # (H, W, 3) uint8
    instance: np.ndarray  # (H, W) int32 instance id of the hit, 0 = none


class Renderer:
    """Ray casts frames of a scene state with the sensor model."""

    LIGHT = np.array([0.35, 0.25, 0.9]) / np.linalg.norm([0.35, 0.25, 0.9])

    def __init__(self, mesh: SceneMesh, K: np.ndarray, cfg: SensorConfig) -> None:
        self.mesh = mesh
        self.scene = mesh.raycaster()
        self.K = K
        self.cfg = cfg
        u, v = np.meshgrid(np.arange(DEPTH_W) + 0.5, np.arange(DEPTH_H) + 0.5)
        rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
        self.dirs_cam = (rays / np.linalg.norm(rays, axis=-1, keepdims=True)).reshape(-1, 3)

    def render(self, pose: np.ndarray, rng: np.random.Generator, noisy: bool = True) -> Frame:
        R, t = pose[:3, :3], pose[:3, 3]
        d_world = self.dirs_cam @ R.T
        rays = np.concatenate([np.broadcast_to(t, d_world.shape), d_world], axis=1)
        import open3d as o3d

        ans = self.scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
        th = ans["t_hit"].numpy()
        prim = ans["primitive_ids"].numpy().astype(np.int64)
        normal = ans["primitive_normals"].numpy()
        hit = np.isfinite(th)
        prim_safe = np.where(hit, prim, 0)
        z = np.where(hit, th * self.dirs_cam[:, 2], 0.0)
        cosang = np.abs(np.einsum("ij,ij->i", normal, d_world))
        inst = np.where(hit, self.mesh.instance[prim_safe], 0)
        # colour: part colour with simple shading and texture noise
        base = self.mesh.color[prim_safe]
        lam = np.abs(normal @ self.LIGHT)
        shade = 0.45 + 0.35 * lam + 0.2 * cosang
        col = base * shade[:, None]
        if noisy:
            col = col + rng.normal(0, 3.0, col.shape)
        col = np.where(hit[:, None], col, 0)
        color = np.clip(col, 0, 255).astype(np.uint8).reshape(DEPTH_H, DEPTH_W, 3)
        if noisy:
            z = self._noise(z, hit, cosang, self.mesh.dropout[prim_safe], rng)
        depth = z.astype(np.float32).reshape(DEPTH_H, DEPTH_W)
        return Frame(depth, color, inst.reshape(DEPTH_H, DEPTH_W).astype(np.int32))

    def _noise(self, z: np.ndarray, hit: np.ndarray, cosang: np.ndarray, dropout: np.ndarray,
               rng: np.random.Generator) -> np.ndarray:
        c = self.cfg
        sigma = c.noise_a + c.noise_b * np.maximum(z - 0.4, 0) ** 2
        zn = z + rng.normal(0, 1, z.shape) * sigma
        keep = hit & (z > 0.2) & (z < c.max_range)
        far = np.clip((z - c.falloff) / (c.max_range - c.falloff), 0, 1)
        keep &= rng.random(z.shape) > far ** 1.5
        keep &= cosang > c.grazing_cos * (1 + 0.5 * rng.random(z.shape))
        keep &= rng.random(z.shape) > np.maximum(dropout * c.material_scale, c.dropout)
        # depth discontinuities (flying pixels are removed by the sensor)
        img = np.where(hit, z, 0).reshape(DEPTH_H, DEPTH_W)
        gx = np.abs(np.diff(img, axis=1, prepend=img[:, :1]))
        gy = np.abs(np.diff(img, axis=0, prepend=img[:1]))
        edge = ((gx > c.edge_jump * img) | (gy > c.edge_jump * img)).ravel()
        keep &= ~(edge & (rng.random(z.shape) < c.edge_dropout))
        return np.where(keep, np.round(zn * 1000) / 1000, 0.0)


def upsample_color(color: np.ndarray) -> np.ndarray:
    """Depth-resolution colour to the 960 x 540 colour frame (bilinear)."""
    from PIL import Image

    return np.asarray(Image.fromarray(color).resize((COLOR_W, COLOR_H), Image.BILINEAR))
