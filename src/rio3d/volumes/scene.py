"""The geometry of one scan as the pipeline sees it, with everything derived from it cached.

A :class:`SceneGeometry` is built from a dataset scan (mesh or point cloud, optionally its
RGB-D sequence) or from plain arrays (user data), and lazily provides the TSDF volumes at
the two patch scales, a down-sampled point cloud with normals (for FPFH and SHOT), and the
Harris response.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import numpy as np
import open3d as o3d

from rio3d.geometry.icp import vertex_normals
from rio3d.geometry.nearest import NearestTree
from rio3d.geometry.rotations import rotation_z
from rio3d.utils.config import check_choice
from rio3d.utils.threads import thread_count, tree_query
from rio3d.volumes.keypoints import HarrisConfig, harris_response
from rio3d.volumes.tsdf import TSDFVolume, tsdf_from_mesh, tsdf_from_points


@dataclass
class GeometryConfig:
    """How scans are turned into volumes and point clouds.

    Attributes:
        voxel_sizes: the TSDF grids, one per patch scale (metres).
        truncation_voxels: truncation distance, in voxels of each grid.
        keypoint_voxel: the grid the Harris response is computed on (one of voxel_sizes).
        tsdf_source: ``mesh`` (from the mesh or point cloud) or ``sequence`` (fused from the
            RGB-D frames, when the scan has them).
        cloud_voxel: down-sampling of the point cloud used by FPFH and SHOT.
        normal_radius: radius for normals of point clouds without faces.
        harris: Harris 3D settings.
    """

    voxel_sizes: tuple[float, ...] = (0.01875, 0.0375)
    truncation_voxels: float = 3.0
    keypoint_voxel: float = 0.0375
    tsdf_source: Literal["mesh", "sequence"] = "mesh"
    cloud_voxel: float = 0.025
    normal_radius: float = 0.075
    harris: HarrisConfig = field(default_factory=HarrisConfig)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Refuse unknown modes (:class:`~rio3d.errors.UsageError`)."""
        check_choice("GeometryConfig", "tsdf_source", self.tsdf_source, ("mesh", "sequence"))


VOLUME_MARGIN = 0.9
"""How far beyond the described points a restricted volume reaches (metres): half the
largest patch (0.6 m), the lattice snap and one voxel of interpolation (0.06 m), and the
reach of the TSDF's nearest-sample search (1.5 truncations of the 3.75 cm grid, 0.17 m)."""

PATCH_VOXELS = 32
"""The most voxels of its grid that a patch spans along an axis: the paper's patches are
32 samples one voxel apart (0.6 m on the 1.875 cm grid, 1.2 m on the 3.75 cm one), and
3DMatch's 0.3 m span 16 voxels of the 1.875 cm grid."""

PATCH_SLACK = 0.15
"""What a restricted volume computes beyond half a patch of its grid (metres): the lattice
snap (up to 1.875 cm per axis), one voxel of interpolation, and two voxels of the 3.75 cm
grid for keypoints that lie off the points given (Harris maxima near an object's
vertices), with room to spare."""


def patch_reach(voxel_size: float) -> float:
    """How far from the described points, along each axis, a restricted volume of this
    grid is computed (metres): half the largest patch that samples it, and
    :data:`PATCH_SLACK`. The box of :data:`VOLUME_MARGIN` holds the samples those voxels
    are computed from."""
    return 0.5 * PATCH_VOXELS * float(voxel_size) + PATCH_SLACK


class SceneGeometry:
    """One scan's geometry: vertices, faces (none for a point cloud), derived data cached."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray | None = None,
                 normals: np.ndarray | None = None, cfg: GeometryConfig | None = None,
                 sequence=None, name: str = "",
                 colors: np.ndarray | Callable[[], np.ndarray | None] | None = None) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self._colors = colors
        self.faces = None if faces is None or len(faces) == 0 else np.asarray(faces, np.int64)
        self._normals = normals
        self._given_normals = normals  # (``_normals`` is filled on demand)
        self.cfg = cfg or GeometryConfig()
        self.sequence = sequence
        self.name = name
        self._volumes: dict[float, TSDFVolume] = {}
        self._region: tuple[np.ndarray, np.ndarray] | None = None
        self._near: np.ndarray | None = None
        self._near_digest: str | None = None
        self._response: np.ndarray | None = None
        self._cloud: tuple[np.ndarray, np.ndarray] | None = None
        self.cache: dict = {}
        """Derived data of descriptors, keyed by them (FPFH of the whole cloud, ...)."""
        self.volume_cache: dict = {}
        """Data derived from the volumes (patch samplers, dense front maps), dropped when
        :meth:`restrict_volumes` rebuilds them."""
        if len(self.vertices) == 0:
            raise ValueError(f"scan {name!r} has no vertices")

    @classmethod
    def from_scan(cls, scan, cfg: GeometryConfig | None = None) -> SceneGeometry:
        """From a :class:`~rio3d.dataset.Scan` (its mesh; a mesh without faces is a point
        cloud)."""
        cfg = cfg or GeometryConfig()
        m = scan.mesh
        seq = scan if cfg.tsdf_source == "sequence" and scan.has_sequence else None
        return cls(m.vertices, m.faces, cfg=cfg, sequence=seq, name=scan.scan_id,
                   colors=partial(getattr, scan, "vertex_colors"))

    def turned(self, angle_rad: float) -> SceneGeometry:
        """This scan turned about the vertical through the origin by ``angle_rad``: the same
        surface (the faces, or a point cloud's normals turned alike), so that its volumes
        are those the scan would have in a frame turned the other way, their axes turned
        against the scan's. Colours are not carried. The volumes cover the whole turned
        scan until :meth:`restrict_volumes`. Not for volumes fused from an RGB-D sequence,
        which has no turned form (``ValueError``)."""
        if self.sequence is not None:
            raise ValueError(f"scan {self.name!r}: volumes fused from a sequence cannot be "
                             "turned")
        R = rotation_z(float(angle_rad))
        normals = None
        if self.faces is None:
            normals = self.vertex_normals() @ R.T
        elif self._given_normals is not None:
            normals = np.asarray(self._given_normals, np.float64) @ R.T
        return SceneGeometry(self.vertices @ R.T, self.faces, normals, self.cfg,
                             name=f"{self.name}@turn{np.degrees(angle_rad):+.4f}")

    def part(self, points: np.ndarray, tolerance: float = 1e-4) -> SceneGeometry | None:
        """The part of this scan at ``points`` (an object's labelled vertices): the vertices
        within ``tolerance`` (metres) of one of them and the faces among those (a point
        cloud: those vertices with their normals in the whole scan), so that its volumes
        hold the object's own surface alone, without what lies around it (from the mesh,
        also where the scan's own volumes are fused from its sequence). Made once per
        set of points (kept in :attr:`cache`). None where fewer than half the points are
        vertices of the scan (another mesh's labels)."""
        from rio3d.utils.digest import array_digest

        p = np.asarray(points, np.float64).reshape(-1, 3)
        key = ("part", array_digest(p), float(tolerance))
        if key in self.cache:
            return self.cache[key]
        found = None
        if len(p):
            dist, j = tree_query(self._vertex_tree(), p)
            j = j[dist <= tolerance]
            if 2 * len(j) >= len(p):
                keep = np.zeros(len(self.vertices), bool)
                keep[j] = True
                index = np.cumsum(keep) - 1
                faces = normals = None
                if self.faces is not None:
                    faces = index[self.faces[keep[self.faces].all(axis=1)]]
                else:
                    normals = self.vertex_normals()[keep]
                found = SceneGeometry(self.vertices[keep], faces, normals, self.cfg,
                                      name=f"{self.name}#part")
        self.cache[key] = found
        return found

    def content_digest(self) -> str | None:
        """The SHA-256 of what derived data depends on: the vertices, faces and given normals,
        the geometry settings and the region the volumes cover (its box and near points;
        computed once per region).
        None where the volumes are fused from an RGB-D sequence, whose files it does not
        read (a cache keyed on it must then compute afresh)."""
        if self.sequence is not None:
            return None
        region = None if self._region is None else np.concatenate(self._region)
        key = ("digest", None if region is None else region.tobytes(), self._near_digest)
        if key not in self.cache:
            import json

            from rio3d.utils.config import config_to_dict
            from rio3d.utils.digest import array_digest

            head = json.dumps(config_to_dict(self.cfg), sort_keys=True).encode()
            near = None if self._near_digest is None else \
                np.frombuffer(self._near_digest.encode(), np.uint8)
            self.cache[key] = array_digest(np.frombuffer(head, np.uint8), self.vertices,
                                           self.faces, self._given_normals, region,
                                           *([] if near is None else [near]))
        return self.cache[key]

    @property
    def colors(self) -> np.ndarray | None:
        """Per-vertex RGB in [0, 1] (for the verifier's colour check), or None where the scan
        has none; given as an array, or as a function called on first use (a scan's texture
        is read only when a colour is asked for)."""
        if callable(self._colors):
            self._colors = self._colors()
        if self._colors is None:
            return None
        c = np.asarray(self._colors, np.float64).reshape(-1, 3)
        if len(c) != len(self.vertices):
            raise ValueError(f"scan {self.name!r}: {len(c)} colours for "
                             f"{len(self.vertices)} vertices")
        if np.asarray(self._colors).dtype == np.uint8:
            c = c / 255.0
        self._colors = c
        return c

    def balanced_colors(self) -> np.ndarray | None:
        """:attr:`colors` white-balanced by the grey-world rule: each channel divided by its
        mean over the scan's vertices and multiplied by the mean of the three, so that two
        scans of one room whose exposure or white balance differ (a real rescan's do) agree
        again, while a colour's brightness relative to the room's is kept. What the colour
        steps of the pose stage compare; None without colours."""
        c = self.colors
        if c is None:
            return None
        if "balanced-colors" not in self.cache:
            m = np.maximum(c.mean(axis=0), 1e-6)
            self.cache["balanced-colors"] = c * (m.mean() / m)
        return self.cache["balanced-colors"]

    @property
    def is_point_cloud(self) -> bool:
        return self.faces is None

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    # normals and clouds ---------------------------------------------------------------------
    def vertex_normals(self) -> np.ndarray:
        """Per-vertex normals: from the faces (which face the free side in a fused mesh), or
        estimated for point clouds (see :func:`estimate_normals`)."""
        if self._normals is None:
            if self.faces is not None:
                self._normals = vertex_normals(self.vertices, self.faces)
            else:
                self._normals = estimate_normals(self.vertices, self.cfg.normal_radius)
        return self._normals

    def cloud(self) -> tuple[np.ndarray, np.ndarray]:
        """The down-sampled point cloud ``(points, normals)`` for FPFH and SHOT."""
        if self._cloud is None:
            self._cloud = voxel_down(self.vertices, self.vertex_normals(), self.cfg.cloud_voxel)
        return self._cloud

    def cloud_tree(self):
        """A KD-tree (:class:`~rio3d.geometry.nearest.NearestTree`) of the down-sampled
        cloud's points, built once and shared by the descriptors and the pose refinement."""
        if "cloud-tree" not in self.cache:
            self.cache["cloud-tree"] = NearestTree(self.cloud()[0])
        return self.cache["cloud-tree"]

    def normals_at(self, points: np.ndarray) -> np.ndarray:
        """The vertex normal of the scan vertex nearest each point (for points taken from
        the scan's own vertices, their normals)."""
        _, j = tree_query(self._vertex_tree(), points)
        return self.vertex_normals()[j]

    def _vertex_tree(self):
        if "vertex-tree" not in self.cache:
            self.cache["vertex-tree"] = NearestTree(self.vertices)
        return self.cache["vertex-tree"]

    def colors_at(self, points: np.ndarray) -> np.ndarray | None:
        """The (balanced, :meth:`balanced_colors`) colour of the scan vertex nearest each
        point, ``(N, 3)``; None when the scan has no colours."""
        c = self.balanced_colors()
        if c is None:
            return None
        return c[tree_query(self._vertex_tree(), points)[1]]

    def mean_colors(self, points: np.ndarray, radius: float, most: int = 16
                    ) -> np.ndarray | None:
        """The mean (balanced) colour of the (at most ``most``) scan vertices nearest each
        point within ``radius`` (the nearest vertex's where none is that near), ``(N, 3)``;
        None when the scan has no colours."""
        colors = self.balanced_colors()
        if colors is None:
            return None
        p = np.asarray(points, np.float64).reshape(-1, 3)
        if radius <= 0 or len(p) == 0:
            return self.colors_at(p)
        most = min(most, len(self.vertices))
        d, j = tree_query(self._vertex_tree(), p, k=most)
        d, j = d.reshape(len(p), most), j.reshape(len(p), most)
        near = d <= radius
        near[:, 0] = True  # the nearest vertex counts, within radius or not
        c = colors[j] * near[..., None]
        return c.sum(axis=1) / near.sum(axis=1, keepdims=True)

    def cloud_colors(self) -> np.ndarray | None:
        """The (balanced) colours of :meth:`cloud`'s points (their nearest vertices'), or
        None."""
        if "cloud-colors" not in self.cache:
            self.cache["cloud-colors"] = self.colors_at(self.cloud()[0])
        return self.cache["cloud-colors"]

    # volumes --------------------------------------------------------------------------------
    def restrict_volumes(self, points: np.ndarray, margin: float = VOLUME_MARGIN,
                         near: bool = True) -> None:
        """Build the volumes only where the patches around keypoints at ``points`` read
        them: over the box of the points (widened by ``margin``), and in it, unless not
        ``near``, only the blocks of voxels within :func:`patch_reach` of a point (the rest
        stays unobserved). For a reference scan, whose few changed objects are all the
        pipeline describes, or a rescan of which the change masks leave a few regions, this
        saves most of the volumes' cost. With the defaults, every patch around a keypoint at
        one of the points is the same as in the whole scan's volume (but at a voxel with
        two mesh samples exactly as near, :func:`~rio3d.volumes.tsdf.tsdf_from_points`).

        Calls add up: points not covered by the volumes built so far (outside the box, or,
        with ``near``, not among the points given before) widen the region and drop them
        (and whatever was derived from them), to be built again on demand. Without a call
        the volumes cover the whole scan, and a call after they were built so keeps them."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(p) == 0:
            return
        want = (p.min(axis=0) - margin, p.max(axis=0) + margin)  # the grid clips it
        region = self._region
        built = bool(self._volumes) or self._response is not None
        if built and region is None:
            return  # the whole scan is built
        boxed = region is not None and (np.all(region[0] <= want[0])
                                        and np.all(region[1] >= want[1]))
        if built and boxed and (self._near is None or (near and _among(p, self._near))):
            return  # what is built covers it
        if region is not None:
            want = (np.minimum(region[0], want[0]), np.maximum(region[1], want[1]))
        if not near or (region is not None and self._near is None):
            self._near = self._near_digest = None  # the whole box (also where it was so)
        else:
            from rio3d.utils.digest import array_digest

            self._near = p if self._near is None else np.unique(
                np.concatenate([self._near, p]), axis=0)
            self._near_digest = array_digest(self._near)  # (for content_digest)
        self._region = want
        if built:
            self._volumes.clear()
            self._response = None
            self.volume_cache.clear()

    def prepare_volumes(self, voxel_sizes) -> None:
        """Build the volumes of ``voxel_sizes`` that are not built yet, at the same time on
        threads where there are several (each is built alone, with the values
        :meth:`volume` gives: the serial parts of one overlap the other's)."""
        todo = {}  # key -> the voxel size first given for it
        for v in voxel_sizes:
            todo.setdefault(_volume_key(v), float(v))
        for key in self._volumes:
            todo.pop(key, None)
        if len(todo) < 2 or thread_count() < 2 or self.sequence is not None:
            for v in todo.values():
                self.volume(v)
            return
        if self.faces is None:
            self.vertex_normals()  # (computed once, before the threads read it)
        from concurrent.futures import ThreadPoolExecutor

        # threads of their own: each build waits on the shared pool (its slabs' fills)
        with ThreadPoolExecutor(len(todo)) as ex:
            built = list(ex.map(self._build_volume, todo.values()))
        self._volumes.update(zip(todo, built, strict=True))

    def volume(self, voxel_size: float) -> TSDFVolume:
        """The TSDF volume at one voxel size (computed once), over the whole scan or the
        region of :meth:`restrict_volumes`."""
        key = _volume_key(voxel_size)
        if key not in self._volumes:
            self._volumes[key] = self._build_volume(float(voxel_size))
        return self._volumes[key]

    def _build_volume(self, voxel_size: float) -> TSDFVolume:
        """The volume at one voxel size over the whole scan or the restricted region."""
        trunc = self.cfg.truncation_voxels * voxel_size
        lo, hi = self.bounds
        region = self._region
        near = None if self._near is None else (self._near, patch_reach(voxel_size))
        if self.sequence is not None:  # (fused over the box)
            from rio3d.volumes.fusion import fuse_sequence

            with self.sequence.sequence() as seq:
                return fuse_sequence(seq, voxel_size, trunc,
                                     (lo, hi) if region is None else region)
        if self.faces is not None:
            return tsdf_from_mesh(self.vertices, self.faces, voxel_size, trunc, (lo, hi),
                                  region, near)
        spacing = mean_spacing(self.vertices)
        return tsdf_from_points(self.vertices, self.vertex_normals(), voxel_size, trunc,
                                (lo, hi), spacing=min(spacing, voxel_size), region=region,
                                near=near)

    def response(self) -> np.ndarray:
        """The Harris response on the keypoint grid (computed once)."""
        if self._response is None:
            self._response = harris_response(self.volume(self.cfg.keypoint_voxel),
                                             self.cfg.harris)
        return self._response

    def keypoint_volume(self) -> TSDFVolume:
        return self.volume(self.cfg.keypoint_voxel)


def _volume_key(voxel_size: float) -> float:
    """The key of a voxel size's volume (sizes equal to a micrometre share one)."""
    return round(float(voxel_size), 6)


def _among(points: np.ndarray, known: np.ndarray) -> bool:
    """Whether every one of ``points`` is one of ``known`` (exactly)."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(known).query(points, k=1)
    return bool(np.all(d == 0))


def voxel_down(points: np.ndarray, normals: np.ndarray, voxel: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Open3D's voxel down-sampling of points with normals: ``(points, unit normals)``."""
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.normals = o3d.utility.Vector3dVector(normals)
    down = pc.voxel_down_sample(voxel)
    n = np.asarray(down.normals)
    return np.asarray(down.points), n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True),
                                                   1e-12)


def estimate_normals(points: np.ndarray, radius: float) -> np.ndarray:
    """Normals of a point cloud (Open3D), turned towards the vertical axis through the cloud's
    centre: inside a room, that is towards the free space where the scanner stood."""
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=30))
    n = np.asarray(pc.normals)
    c = np.median(points, axis=0)
    to_axis = np.c_[c[:2] - points[:, :2], np.zeros(len(points))]
    # floor and ceiling: face up and down respectively, towards the room's middle height
    to_axis[:, 2] = (c[2] - points[:, 2]) * 0.5
    flip = np.einsum("ij,ij->i", n, to_axis) < 0
    n[flip] *= -1
    return n


def mean_spacing(points: np.ndarray, sample: int = 2000) -> float:
    """Typical distance between neighbouring points of a cloud."""
    from scipy.spatial import cKDTree

    pts = np.asarray(points)
    idx = np.linspace(0, len(pts) - 1, min(sample, len(pts))).astype(int)
    d, _ = cKDTree(pts).query(pts[idx], k=2)
    return float(np.median(d[:, 1]))
