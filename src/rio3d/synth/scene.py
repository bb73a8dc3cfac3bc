"""The state of a synthetic scene: a room and the object instances placed in it."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from matplotlib.path import Path as MplPath
from scipy.spatial import ConvexHull

from rio3d.geometry.transforms import apply_transform
from rio3d.synth import primitives as P
from rio3d.synth.furniture import ObjectModel


def _ccw(polygon: np.ndarray) -> np.ndarray:
    """The polygon in counter-clockwise order (matplotlib grows CCW paths by a positive
    radius and shrinks them by a negative one)."""
    x, y = polygon[:, 0], polygon[:, 1]
    area2 = np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))
    return polygon if area2 >= 0 else polygon[::-1]


@dataclass
class Room:
    """A room: its floor polygon (counter-clockwise, metres, z = 0 is the floor) and height."""

    polygon: np.ndarray
    height: float
    wall_thickness: float = 0.1

    @property
    def edges(self) -> list[tuple[np.ndarray, np.ndarray]]:
        p = self.polygon
        return [(p[i], p[(i + 1) % len(p)]) for i in range(len(p))]

    @property
    def edge_lengths(self) -> np.ndarray:
        """The length of each wall (edge ``k`` runs from vertex ``k`` to ``k + 1``)."""
        return np.array([np.linalg.norm(b - a) for a, b in self.edges])

    def inward_normal(self, k: int) -> np.ndarray:
        a, b = self.edges[k]
        d = (b - a) / np.linalg.norm(b - a)
        return np.array([-d[1], d[0]])

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points lie inside the floor polygon (shrunk by ``margin``)."""
        path = MplPath(_ccw(self.polygon))
        return path.contains_points(np.atleast_2d(xy), radius=-2 * margin if margin else 0.0)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.polygon.min(axis=0), self.polygon.max(axis=0)

    @property
    def area(self) -> float:
        x, y = self.polygon[:, 0], self.polygon[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))


@dataclass
class Instance:
    """An object instance placed in the scene.

    Attributes:
        id: instance id (objectId), kept across the scans of a scene.
        model: its model (identical copies share the model seed).
        pose: 4x4 local-to-world transform.
        parent: the id of the instance it rests on, if any.
        twin_group: instances with the same group id are interchangeable copies.
        structure: walls, floor, ceiling (part of the room, never moved).
    """

    id: int
    model: ObjectModel
    pose: np.ndarray
    parent: int | None = None
    twin_group: int | None = None
    structure: bool = False
    opening: float = 0.0
    """Doors: the opening angle of the leaf about its hinge (radians)."""

    def world_vertices(self) -> np.ndarray:
        v = np.concatenate([p.vertices for p in self.model.parts])
        return apply_transform(self.pose, v)


@dataclass
class SceneState:
    """A room with its instances at one point in time."""

    room: Room
    instances: dict[int, Instance] = field(default_factory=dict)
    first_new_id: int = 1
    """New instances get ids from here on (so that an added object never takes the id of a
    removed one)."""

    def copy(self) -> SceneState:
        inst = {k: Instance(v.id, v.model, v.pose.copy(), v.parent, v.twin_group, v.structure,
                            v.opening)
                for k, v in self.instances.items()}
        return SceneState(copy.copy(self.room), inst, self.first_new_id)

    def children(self, parent: int) -> list[int]:
        """Ids resting on an instance, recursively."""
        out = []
        for i in self.instances.values():
            if i.parent == parent:
                out.append(i.id)
                out.extend(self.children(i.id))
        return out

    def next_id(self) -> int:
        return max(max(self.instances, default=0) + 1, self.first_new_id)


def footprint(model: ObjectModel, pose: np.ndarray) -> np.ndarray:
    """The convex hull (K, 2) of a posed model's vertices seen from above."""
    xy = apply_transform(pose, np.concatenate([p.vertices for p in model.parts]))[:, :2]
    try:
        hull = ConvexHull(xy)
        return xy[hull.vertices]
    except Exception:  # degenerate (a flat panel seen edge-on)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


class Occupancy:
    """A floor grid of which cells are taken, for collision-free placement.

    Cells inside the room start free; ``reserve`` keeps areas clear (a door's swing).
    A placement's clearance keeps it away from other objects; only with ``wall_gap`` does it
    keep it away from the walls too (generator version 1 did, so that in practice nothing
    fitted against a wall; the ``simple`` preset keeps that).
    """

    def __init__(self, room: Room, resolution: float = 0.025, wall_gap: bool = False) -> None:
        self.room = room
        self.res = resolution
        self.wall_gap = wall_gap
        lo, hi = room.bounds
        self.origin = lo - 2 * resolution
        shape = np.ceil((hi - lo) / resolution).astype(int) + 4
        self.shape = (int(shape[0]), int(shape[1]))
        gx = self.origin[0] + (np.arange(self.shape[0]) + 0.5) * resolution
        gy = self.origin[1] + (np.arange(self.shape[1]) + 0.5) * resolution
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        self.centres = np.stack([X.ravel(), Y.ravel()], axis=1)
        self.inside = room.contains(self.centres).reshape(self.shape)
        self.taken = np.zeros(self.shape, bool)
        self.reserved = np.zeros(self.shape, bool)
        self.owner = np.zeros(self.shape, np.int64)

    def mask(self, polygon: np.ndarray, grow: float = 0.0
             ) -> tuple[tuple[slice, slice], np.ndarray]:
        """Cells covered by a polygon (optionally grown), as a window and a boolean mask."""
        lo = polygon.min(axis=0) - grow - self.res
        hi = polygon.max(axis=0) + grow + self.res
        i0 = np.clip(np.floor((lo - self.origin) / self.res).astype(int), 0, self.shape)
        i1 = np.clip(np.ceil((hi - self.origin) / self.res).astype(int), 0, self.shape)
        win = (slice(i0[0], i1[0]), slice(i0[1], i1[1]))
        nx, ny = i1 - i0
        if nx <= 0 or ny <= 0:
            return win, np.zeros((max(nx, 0), max(ny, 0)), bool)
        gx = self.origin[0] + (np.arange(i0[0], i1[0]) + 0.5) * self.res
        gy = self.origin[1] + (np.arange(i0[1], i1[1]) + 0.5) * self.res
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        pts = np.stack([X.ravel(), Y.ravel()], axis=1)
        m = MplPath(_ccw(polygon)).contains_points(pts, radius=2 * grow if grow else 0.0)
        return win, m.reshape(nx, ny)

    def fits(self, polygon: np.ndarray, clearance: float = 0.0, allow_reserved: bool = False,
             ignore: set[int] | None = None) -> bool:
        """True when the polygon lies inside the room and on free cells."""
        win, m = self.mask(polygon, clearance)
        if m.size == 0 or not m.any():
            return False
        # the object inside the room; its clearance is kept from other objects, and from the
        # walls only with wall_gap
        win0, m0 = (win, m) if self.wall_gap or clearance == 0 else self.mask(polygon)
        if not m0.any() or not np.all(self.inside[win0][m0]):
            return False
        taken = self.taken[win][m]
        if ignore:
            taken = taken & ~np.isin(self.owner[win][m], list(ignore))
        if taken.any():
            return False
        return allow_reserved or not self.reserved[win][m].any()

    def place(self, polygon: np.ndarray, owner: int) -> None:
        win, m = self.mask(polygon)
        self.taken[win] |= m
        self.owner[win][m] = owner

    def release(self, owner: int) -> None:
        sel = self.owner == owner
        self.taken[sel] = False
        self.owner[sel] = 0

    def reserve(self, polygon: np.ndarray) -> None:
        win, m = self.mask(polygon)
        self.reserved[win] |= m

    def free_cells(self, margin_cells: int = 0) -> np.ndarray:
        """Boolean grid of cells inside the room, not taken, at least ``margin_cells`` away
        from anything taken or outside."""
        free = self.inside & ~self.taken
        if margin_cells > 0:
            from scipy.ndimage import binary_erosion

            free = binary_erosion(free, iterations=margin_cells, border_value=0)
        return free


def structure_models(room: Room, rng: np.random.Generator
                     ) -> list[tuple[str, str, P.Geometry, tuple[int, int, int]]]:
    """Floor, ceiling and wall slabs of a room: (family, label, geometry, colour)."""
    out = []
    h, t = room.height, room.wall_thickness
    wall_c = tuple(int(x) for x in rng.choice([(225, 222, 214), (236, 232, 220), (200, 210, 215),
                                               (215, 205, 190), (190, 200, 185)]))
    floor_c = tuple(int(x) for x in rng.choice([(150, 110, 70), (120, 90, 60), (170, 165, 155),
                                                (110, 110, 115), (185, 150, 110)]))
    ceil_c = (240, 240, 238)
    tris = _triangulate_polygon(room.polygon)
    fv = np.concatenate([np.c_[room.polygon, np.zeros(len(room.polygon))]])
    out.append(("floor", "floor", (fv, tris.copy()), floor_c))  # facing up
    cv = np.c_[room.polygon, np.full(len(room.polygon), h)]
    out.append(("ceiling", "ceiling", (cv, tris[:, ::-1].copy()), ceil_c))  # facing down
    for k, (a, b) in enumerate(room.edges):
        n = room.inward_normal(k)
        d = (b - a) / np.linalg.norm(b - a)
        a2, b2 = a - d * t, b + d * t
        quad = np.array([a2, b2, b2 - n * t, a2 - n * t])
        v = np.concatenate([np.c_[quad, np.zeros(4)], np.c_[quad, np.full(4, h)]])
        f = np.array([[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6],
                      [3, 0, 4], [3, 4, 7], [4, 5, 6], [4, 6, 7], [0, 3, 2], [0, 2, 1]])
        out.append((f"wall{k}", "wall", (v, f), wall_c))
    return out


def _triangulate_polygon(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple counter-clockwise polygon."""
    idx = list(range(len(poly)))
    tris = []

    def cross(u, v):
        return u[0] * v[1] - u[1] * v[0]

    def is_ear(i0, i1, i2):
        a, b, c = poly[i0], poly[i1], poly[i2]
        if cross(b - a, c - b) <= 0:
            return False
        for j in idx:
            if j in (i0, i1, i2):
                continue
            p = poly[j]
            if cross(b - a, p - a) >= 0 and cross(c - b, p - b) >= 0 and cross(a - c, p - c) >= 0:
                return False
        return True

    guard = 0
    while len(idx) > 3 and guard < 1000:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if is_ear(i0, i1, i2):
                tris.append((i0, i1, i2))
                idx.pop(k)
                break
    tris.append(tuple(idx))
    return np.asarray(tris, np.int64)
