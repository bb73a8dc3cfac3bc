"""Placing instances into a room: against walls, in the free floor, beside or in front of
other furniture, around tables and on support surfaces, with collision checks on a floor
grid (or on the support surface for small items)."""

from __future__ import annotations

import numpy as np

from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.synth.furniture import (
    ObjectModel,
    SupportSurface,
    curtain,
    door,
    doorframe,
    make_model,
    window,
)
from rio3d.synth.scene import Instance, Occupancy, Room, SceneState, footprint


def _wall_frame(room: Room, k: int, s: float, offset: float = 0.0) -> np.ndarray:
    """Pose whose x runs along wall ``k`` at arc length ``s`` and whose y points into the room."""
    a, b = room.edges[k]
    d = (b - a) / np.linalg.norm(b - a)
    n = room.inward_normal(k)
    R = np.array([[d[0], n[0], 0], [d[1], n[1], 0], [0, 0, 1.0]])
    p = a + d * s + n * offset
    return make_transform(R, [p[0], p[1], 0.0])


def world_box(model: ObjectModel, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box of a posed model in world coordinates."""
    v = apply_transform(pose, np.concatenate([p.vertices for p in model.parts]))
    return v.min(axis=0), v.max(axis=0)


def boxes_overlap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    """Whether two axis-aligned boxes ``(lo, hi)`` overlap (touching is not overlapping)."""
    return bool(np.all(a[0] < b[1]) and np.all(a[1] > b[0]))


def draw_wall(rng: np.random.Generator, room: Room) -> int:
    """A wall of the room, drawn with chances proportional to the walls' lengths."""
    lengths = room.edge_lengths
    return int(rng.choice(len(lengths), p=lengths / lengths.sum()))


def clear_in_3d(state: SceneState, model: ObjectModel, pose: np.ndarray, margin: float,
                ignore: set[int | None] | None = None) -> bool:
    """Whether a posed model's box stays ``margin`` away from the box of every instance but
    the floor, the ceiling and the walls (and the ids in ``ignore``)."""
    ignore = ignore or set()
    lo, hi = world_box(model, pose)
    box = (lo - margin, hi + margin)
    return not any(boxes_overlap(box, world_box(inst.model, inst.pose))
                   for inst in state.instances.values()
                   if inst.id not in ignore and inst.model.label not in ("floor", "ceiling",
                                                                         "wall"))


class Furnisher:
    """Places instances into a room, keeping the floor grid and support surfaces up to date."""

    def __init__(self, state: SceneState, rng: np.random.Generator, seed: int,
                 wall_gap: bool = False, variants: dict[str, tuple[str, ...]] | None = None
                 ) -> None:
        self.state = state
        self.variants = variants or {}
        """Families drawn in place of a named one (``{"sofa": ("sofa", "sofa_loose")}``);
        empty, no draw is made, so rooms without variants stay as they were."""
        self.rng = rng
        self.seed = seed
        self.occ = Occupancy(state.room, wall_gap=wall_gap)
        self.surface_items: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}
        self._model_count = 0
        self._groups = 0

    # models and ids --------------------------------------------------------------------------
    def model(self, family: str) -> ObjectModel:
        """A new model of a family (or of one of its :attr:`variants`), with its own seed."""
        options = self.variants.get(family)
        if options:
            family = str(self.rng.choice(options))
        self._model_count += 1
        return make_model(family, self.seed * 7919 + self._model_count)

    def add(self, model: ObjectModel, pose: np.ndarray, parent: int | None = None,
            group: int | None = None, structure: bool = False, occupy: bool = True) -> Instance:
        inst = Instance(self.state.next_id(), model, pose, parent, group, structure)
        self.state.instances[inst.id] = inst
        if occupy and parent is None and not structure:
            self.occ.place(footprint(model, pose), inst.id)
        return inst

    def new_group(self) -> int:
        self._groups += 1
        return self._groups

    # placement strategies --------------------------------------------------------------------
    def wall_pose(self, model: ObjectModel, wall: int | None = None, s: float | None = None,
                  tries: int = 40, clearance: float = 0.04) -> np.ndarray | None:
        """A pose with the model's back against a wall, free of collisions."""
        room = self.state.room
        lo, hi = model.bounds()
        half_w = max(abs(lo[0]), abs(hi[0]))
        lengths = room.edge_lengths
        for _ in range(tries):
            k = wall if wall is not None else draw_wall(self.rng, room)
            L = lengths[k]
            if 2 * half_w + 0.1 > L:
                continue
            pos = s if s is not None else self.rng.uniform(half_w + 0.03, L - half_w - 0.03)
            pose = _wall_frame(room, k, pos, 0.015 - lo[1])
            if self.occ.fits(footprint(model, pose), clearance):
                return pose
            s = None
        return None

    def free_pose(self, model: ObjectModel, centre: np.ndarray | None = None,
                  radius: float | None = None, yaw: float | None = None, tries: int = 60,
                  clearance: float = 0.05) -> np.ndarray | None:
        """A collision-free pose on the floor (optionally near a point, optionally facing)."""
        lo, hi = self.state.room.bounds
        for _ in range(tries):
            if centre is None:
                xy = self.rng.uniform(lo, hi)
            else:
                a = self.rng.uniform(0, 2 * np.pi)
                xy = centre + self.rng.uniform(0, radius or 0.5) * np.array([np.cos(a),
                                                                              np.sin(a)])
            th = self.rng.uniform(0, 2 * np.pi) if yaw is None else yaw
            pose = make_transform(rotation_z(th), [xy[0], xy[1], 0.0])
            if self.occ.fits(footprint(model, pose), clearance):
                return pose
        return None

    def surface_pose(self, model: ObjectModel, parent: Instance, support: int,
                     yaw: float | None = None, tries: int = 25) -> np.ndarray | None:
        """A pose resting on a support surface of ``parent``, clear of its other items."""
        sup: SupportSurface = parent.model.supports[support]
        lo, hi = model.bounds()
        r = 0.5 * float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
        items = self.surface_items.setdefault((parent.id, support), [])
        for _ in range(tries):
            th = self.rng.uniform(0, 2 * np.pi) if yaw is None else yaw + self.rng.normal(0, 0.15)
            R = rotation_z(th)
            # keep the rotated footprint inside the support rectangle
            corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
            rc = corners @ R[:2, :2].T
            ext_lo, ext_hi = rc.min(axis=0), rc.max(axis=0)
            xlo = np.array(sup.lo) - ext_lo
            xhi = np.array(sup.hi) - ext_hi
            if np.any(xlo > xhi):
                return None
            xy = self.rng.uniform(xlo, xhi)
            if any(np.linalg.norm(xy - c) < r + cr for c, cr in items):
                continue
            items.append((xy, r))
            local = make_transform(R, [xy[0], xy[1], sup.z - lo[2]])
            return parent.pose @ local
        return None

    def hang(self, model: ObjectModel, height: tuple[float, float], wall: int | None = None,
             tries: int = 30) -> Instance | None:
        """Hang a wall object (a picture) on a wall, its bottom edge at a height drawn from
        ``height``, clear in 3D of every window, door and piece of furniture."""
        room = self.state.room
        lo, hi = model.bounds()
        half_w = max(abs(lo[0]), abs(hi[0]))
        lengths = room.edge_lengths
        for _ in range(tries):
            k = wall if wall is not None else draw_wall(self.rng, room)
            if 2 * half_w + 0.2 > lengths[k]:
                continue
            s = self.rng.uniform(half_w + 0.1, lengths[k] - half_w - 0.1)
            z = self.rng.uniform(*height)
            if z + hi[2] > room.height - 0.1:
                continue
            pose = _wall_frame(room, k, s, 0.005) @ make_transform(translation=[0.0, 0.0, z])
            if clear_in_3d(self.state, model, pose, 0.03):
                return self.add(model, pose, occupy=False)
        return None

    # compound placements ---------------------------------------------------------------------
    def place_wall(self, family: str, **kw) -> Instance | None:
        m = self.model(family)
        pose = self.wall_pose(m, **kw)
        return None if pose is None else self.add(m, pose)

    def place_free(self, family: str, **kw) -> Instance | None:
        m = self.model(family)
        pose = self.free_pose(m, **kw)
        return None if pose is None else self.add(m, pose)

    def place_on(self, family: str, parents: list[Instance], yaw: float | None = None,
                 model: ObjectModel | None = None, group: int | None = None,
                 soft: bool | None = None) -> Instance | None:
        m = model or self.model(family)
        cands = [(p, k) for p in parents for k, s in enumerate(p.model.supports)
                 if soft is None or s.soft == soft]
        self.rng.shuffle(cands)
        for p, k in cands[:6]:
            pose = self.surface_pose(m, p, k, yaw=yaw)
            if pose is not None:
                return self.add(m, pose, parent=p.id, group=group)
        return None

    def beside(self, anchor: Instance, family: str, side: float, model: ObjectModel | None = None,
               group: int | None = None) -> Instance | None:
        """Against the same wall as ``anchor``, right beside it (side = -1 left, +1 right)."""
        m = model or self.model(family)
        alo, ahi = anchor.model.bounds()
        lo, hi = m.bounds()
        x = (ahi[0] + 0.05 - lo[0]) if side > 0 else (alo[0] - 0.05 - hi[0])
        local = make_transform(translation=[x, alo[1] - lo[1], 0.0])
        pose = anchor.pose @ local
        if self.occ.fits(footprint(m, pose), 0.01):
            return self.add(m, pose, group=group)
        return None

    def in_front(self, anchor: Instance, family: str, gap: tuple[float, float],
                 facing: bool = True, model: ObjectModel | None = None) -> Instance | None:
        """In front of ``anchor`` (its +y side), optionally turned to face it."""
        m = model or self.model(family)
        _, ahi = anchor.model.bounds()
        lo, hi = m.bounds()
        for _ in range(10):
            g = self.rng.uniform(*gap)
            if facing:
                local = make_transform(rotation_z(np.pi), [self.rng.normal(0, 0.05),
                                                            ahi[1] + g + hi[1], 0.0])
            else:
                local = make_transform(translation=[self.rng.normal(0, 0.05),
                                                    ahi[1] + g - lo[1], 0.0])
            pose = anchor.pose @ local @ make_transform(rotation_z(self.rng.normal(0, 0.08)))
            if self.occ.fits(footprint(m, pose), 0.02):
                return self.add(m, pose)
        return None

    def chairs_around(self, table: Instance, family: str, count: int) -> list[Instance]:
        """Identical chairs around a table, each facing it (one ambiguity group)."""
        m = self.model(family)
        group = self.new_group()
        lo, hi = table.model.bounds()
        clo, _ = m.bounds()
        round_table = table.model.family in ("table_round",)
        slots = []
        if round_table:
            r = hi[0] + 0.1 - clo[1]
            slots = [(r * np.cos(a), r * np.sin(a), a + np.pi / 2)
                     for a in 2 * np.pi * np.arange(count) / count + self.rng.uniform(0, 1)]
        else:
            xs = np.linspace(lo[0], hi[0], 2 + (count > 4) + (count > 6) + 2)[1:-1]
            for x in xs:
                slots.append((x, lo[1] - 0.12 + clo[1], 0.0))
                slots.append((x, hi[1] + 0.12 - clo[1], np.pi))
            slots += [(lo[0] - 0.12 + clo[1], 0.0, -np.pi / 2), (hi[0] + 0.12 - clo[1], 0.0,
                                                                 np.pi / 2)]
        self.rng.shuffle(slots)
        out = []
        for x, y, a in slots:
            if len(out) == count:
                break
            pose = table.pose @ make_transform(rotation_z(a + self.rng.normal(0, 0.1)),
                                               [x + self.rng.normal(0, 0.03),
                                                y + self.rng.normal(0, 0.03), 0])
            if self.occ.fits(footprint(m, pose), 0.0):
                out.append(self.add(m, pose, group=group))
        if len(out) == 1:
            out[0].twin_group = None
        return out

    # structure ---------------------------------------------------------------------------
    def doors_and_windows(self, n_windows: int) -> None:
        room = self.state.room
        lengths = [float(np.linalg.norm(b - a)) for a, b in room.edges]
        walls = [k for k, L in enumerate(lengths) if L >= 1.4]
        k = int(self.rng.choice(walls))
        w = self.rng.uniform(0.78, 0.92)
        s = self.rng.uniform(0.15, lengths[k] - w - 0.15)
        base = _wall_frame(room, k, s, 0.0)
        frame = doorframe(np.random.default_rng(self.seed * 31 + 1), width=w)
        leaf = door(np.random.default_rng(self.seed * 31 + 2), width=w)
        self.add(frame, base, structure=True, occupy=False)
        opening = float(self.rng.choice([0.0, self.rng.uniform(0.2, 1.6)]))
        hinge = base @ make_transform(translation=[0.0, 0.025, 0.0])
        self.add(leaf, hinge @ make_transform(rotation_z(opening)), structure=False,
                 occupy=False).opening = opening
        # keep the swing area clear of furniture
        a = np.linspace(0, np.pi / 2, 12)
        arc = np.c_[w * np.cos(a), w * np.sin(a)] * 1.05
        poly_local = np.vstack([[0.0, 0.0], arc])
        poly = apply_transform(hinge, np.c_[poly_local, np.zeros(len(poly_local))])[:, :2]
        self.occ.reserve(poly)
        # windows on other walls
        others = [j for j, L in enumerate(lengths) if L >= 1.8 and j != k]
        self.rng.shuffle(others)
        for j in others[:n_windows]:
            ww = self.rng.uniform(0.8, min(1.8, lengths[j] - 0.8))
            wh = self.rng.uniform(1.0, min(1.45, room.height - 1.15))
            sill = self.rng.uniform(0.8, min(1.0, room.height - wh - 0.15))
            s = self.rng.uniform(0.4 + ww / 2, lengths[j] - 0.4 - ww / 2)
            win = window(np.random.default_rng(self.seed * 37 + j), width=ww, height=wh)
            self.add(win, _wall_frame(room, j, s, 0.0) @ make_transform(translation=[0, 0, sill]),
                     structure=True, occupy=False)
            if self.rng.random() < 0.5:
                ch = room.height - 0.12
                cw = self.rng.uniform(0.4, 0.7)
                for side in (-1, 1):
                    if self.rng.random() < 0.7:
                        c = curtain(np.random.default_rng(self.seed * 41 + j * 2 + side),
                                    width=cw, height=ch)
                        x = s + side * (ww / 2 + 0.08 + cw / 2 - 0.15)
                        pose = _wall_frame(room, j, x, 0.1)
                        if self.occ.fits(footprint(c, pose), 0.0, allow_reserved=False):
                            self.add(c, pose)
