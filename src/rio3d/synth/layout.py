"""Rooms and their furniture: a floor plan, doors and windows, and a plausible layout.

Large furniture stands against walls or in the free floor, with relations a person would
expect (nightstands beside the bed, chairs around the table, a coffee table before the sofa,
the TV facing it); small items rest on support surfaces, pillows and cushions on beds and
sofas. Sets of identical instances (dining chairs, pairs of nightstands or pillows) share one
model and form an ambiguity group. Every placement is checked for collisions on a floor grid
(or on the support surface for small items).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform
from rio3d.synth.models import (
    ObjectModel,
    Part,
    SupportSurface,
    blanket,
    curtain,
    door,
    doorframe,
    make_model,
    window,
)
from rio3d.synth.scene import (
    Instance,
    Occupancy,
    Room,
    SceneState,
    footprint,
    structure_models,
)

ROOM_TYPES = ("bedroom", "living", "dining", "office", "bathroom")
ROOM_WEIGHTS = {"bedroom": 0.3, "living": 0.25, "dining": 0.15, "office": 0.2, "bathroom": 0.1}


@dataclass
class LayoutConfig:
    """How big rooms are and how full.

    Attributes:
        side: (min, max) side length of the room in metres.
        height: (min, max) ceiling height.
        l_shape: probability of an L-shaped room.
        furniture_scale: multiplies the counts of optional furniture.
        items: (min, max) small items spread over support surfaces and the floor.
        room_types: which room programmes may be drawn.
        windows: (min, max) windows per room.
    """

    side: tuple[float, float] = (2.5, 8.0)
    height: tuple[float, float] = (2.4, 3.0)
    l_shape: float = 0.3
    furniture_scale: float = 1.0
    items: tuple[int, int] = (6, 14)
    room_types: tuple[str, ...] = ROOM_TYPES
    windows: tuple[int, int] = (1, 3)


def make_room(rng: np.random.Generator, cfg: LayoutConfig, room_type: str) -> Room:
    """A rectangular or L-shaped room (bathrooms are small and rectangular)."""
    lo, hi = cfg.side
    if room_type == "bathroom":
        hi = min(hi, max(lo + 0.5, 3.6))
    elif room_type in ("living", "dining", "office"):
        lo = min(max(lo, 3.2), hi)
    W, D = rng.uniform(lo, hi), rng.uniform(lo, hi)
    h = rng.uniform(*cfg.height)
    if room_type != "bathroom" and min(W, D) > 4.0 and rng.random() < cfg.l_shape:
        cw, cd = W * rng.uniform(0.3, 0.45), D * rng.uniform(0.3, 0.45)
        poly = np.array([[0, 0], [W, 0], [W, D - cd], [W - cw, D - cd], [W - cw, D], [0, D]])
    else:
        poly = np.array([[0, 0], [W, 0], [W, D], [0, D]])
    return Room(poly.astype(float), float(h))


def _wall_frame(room: Room, k: int, s: float, offset: float = 0.0) -> np.ndarray:
    """Pose whose x runs along wall ``k`` at arc length ``s`` and whose y points into the room."""
    a, b = room.edges[k]
    d = (b - a) / np.linalg.norm(b - a)
    n = room.inward_normal(k)
    R = np.array([[d[0], n[0], 0], [d[1], n[1], 0], [0, 0, 1.0]])
    p = a + d * s + n * offset
    return make_transform(R, [p[0], p[1], 0.0])


class Furnisher:
    """Places instances into a room, keeping the floor grid and support surfaces up to date."""

    def __init__(self, state: SceneState, rng: np.random.Generator, seed: int) -> None:
        self.state = state
        self.rng = rng
        self.seed = seed
        self.occ = Occupancy(state.room)
        self.surface_items: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}
        self._model_count = 0
        self._groups = 0

    # models and ids --------------------------------------------------------------------------
    def model(self, family: str) -> ObjectModel:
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
        lengths = np.array([np.linalg.norm(b - a) for a, b in room.edges])
        for _ in range(tries):
            k = wall if wall is not None else int(self.rng.choice(len(lengths),
                                                                  p=lengths / lengths.sum()))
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


# -----------------------------------------------------------------------------------------
# room programmes


def _n(rng: np.random.Generator, lo: int, hi: int, scale: float = 1.0) -> int:
    return int(rng.integers(lo, int(round(lo + (hi - lo) * scale)) + 1))


def furnish(f: Furnisher, room_type: str, cfg: LayoutConfig) -> None:
    """Fill a room according to its type."""
    rng, sc = f.rng, cfg.furniture_scale
    tables: list[Instance] = []  # anything with a hard support surface
    soft: list[Instance] = []

    def keep(inst: Instance | None, out: list[Instance] | None = None) -> Instance | None:
        if inst is not None and out is not None:
            out.append(inst)
        return inst

    if room_type == "bedroom":
        b = keep(f.place_wall("bed"), soft)
        if b is not None:
            n = 2 if b.model.bounds()[1][0] * 2 > 1.3 and rng.random() < 0.7 else 1
            ns_model = f.model("nightstand")
            group = f.new_group() if n == 2 else None
            sides = [1, -1] if n == 2 else [float(rng.choice([-1, 1]))]
            for sd in sides:
                keep(f.beside(b, "nightstand", sd, model=ns_model, group=group), tables)
            bw = b.model.bounds()[1][0] * 2
            pm = f.model("pillow")
            k = 2 if bw > 1.3 else 1
            g = f.new_group() if k == 2 else None
            _, hi = b.model.bounds()
            sup = b.model.supports[0]
            for i in range(k):
                x = 0.0 if k == 1 else (-1) ** i * bw / 4
                local = make_transform(rotation_z(rng.normal(0, 0.08)),
                                       [x, sup.lo[1] + 0.22, sup.z - pm.bounds()[0][2]])
                f.add(pm, b.pose @ local, parent=b.id, group=g)
            if rng.random() < 0.6:
                L = float(rng.uniform(0.6, 1.1))
                bl = blanket(np.random.default_rng(f.seed * 43 + 1), width=bw + 0.1, length=L)
                local = make_transform(translation=[0, hi[1] - L / 2 - 0.05, sup.z])
                f.add(bl, b.pose @ local, parent=b.id)
        for fam, lo_, hi_ in (("wardrobe", 0, 1), ("commode", 0, 1), ("shelf", 0, 1)):
            for _ in range(_n(rng, lo_, hi_, sc)):
                keep(f.place_wall(fam), tables)
        if rng.random() < 0.6:
            d = keep(f.place_wall("desk"), tables)
            if d is not None:
                f.in_front(d, str(rng.choice(["chair", "office_chair"])), (-0.25, -0.05))
        for fam, p in (("chair", 0.3), ("bean_bag", 0.2), ("floor_lamp", 0.3), ("armchair", 0.2)):
            if rng.random() < p * sc:
                f.place_free(fam)
    elif room_type == "living":
        s = keep(f.place_wall("sofa"), soft)
        ct = None
        if s is not None:
            if rng.random() < 0.9:
                ct = keep(f.in_front(s, "coffee_table", (0.35, 0.6), facing=False), tables)
            cm = f.model("cushion")
            n = _n(rng, 1, 3)
            g = f.new_group() if n > 1 else None
            for _ in range(n):
                f.place_on("cushion", [s], yaw=0.0, model=cm, group=g, soft=True)
            if rng.random() < 0.5:
                keep(f.beside(s, "side_table", float(rng.choice([-1, 1]))), tables)
            if rng.random() < 0.8:
                # TV stand on the wall facing the sofa
                sofa_xy = s.pose[:2, 3]
                room = f.state.room
                far = int(np.argmax([np.linalg.norm((a + b) / 2 - sofa_xy) for a, b in
                                     room.edges]))
                ts = f.place_wall("tv_stand", wall=far) or f.place_wall("tv_stand")
                if ts is not None:
                    tables.append(ts)
                    f.place_on("tv", [ts], yaw=0.0)
        n_arm = _n(rng, 0, 2, sc)
        am = f.model("armchair")
        g = f.new_group() if n_arm == 2 else None
        for _ in range(n_arm):
            centre = ct.pose[:2, 3] if ct is not None else None
            pose = None
            if centre is not None:
                for _t in range(20):
                    a = rng.uniform(0, 2 * np.pi)
                    xy = centre + rng.uniform(1.0, 1.5) * np.array([np.cos(a), np.sin(a)])
                    yaw = np.arctan2(centre[1] - xy[1], centre[0] - xy[0]) - np.pi / 2
                    cand = make_transform(rotation_z(yaw), [xy[0], xy[1], 0])
                    if f.occ.fits(footprint(am, cand), 0.05):
                        pose = cand
                        break
            pose = pose if pose is not None else f.free_pose(am)
            if pose is not None:
                soft.append(f.add(am, pose, group=g))
        for fam, lo_, hi_ in (("shelf", 0, 2), ("commode", 0, 1), ("cabinet", 0, 1)):
            for _ in range(_n(rng, lo_, hi_, sc)):
                keep(f.place_wall(fam), tables)
        for fam, p in (("floor_lamp", 0.5), ("ottoman", 0.4), ("bean_bag", 0.3)):
            if rng.random() < p * sc:
                f.place_free(fam)
        if rng.random() < 0.3 * sc:
            t = keep(f.place_free("table_round", clearance=0.6), tables)
            if t is not None:
                f.chairs_around(t, "chair", int(rng.integers(2, 4)))
    elif room_type == "dining":
        fam = str(rng.choice(["table_rect", "table_rect", "table_square", "table_round"]))
        t = keep(f.place_free(fam, clearance=0.7), tables)
        if t is not None:
            f.chairs_around(t, str(rng.choice(["dining_chair", "chair"])),
                            int(rng.integers(2, 7)))
        if rng.random() < 0.7:
            f.place_wall("refrigerator")
        cm = f.model("cabinet")
        for _ in range(_n(rng, 1, 3, sc)):
            keep(f.place_wall("cabinet"), tables) if rng.random() < 0.5 else keep(
                f.beside(tables[-1], "cabinet", 1, model=cm) if tables else None, tables)
        for fam, p in (("sink", 0.4), ("washing_machine", 0.3), ("shelf", 0.5), ("commode", 0.3)):
            if rng.random() < p * sc:
                keep(f.place_wall(fam), tables)
        if rng.random() < 0.3:
            sm = f.model(str(rng.choice(["stool_round", "stool_square"])))
            g = f.new_group()
            for _ in range(int(rng.integers(2, 4))):
                pose = f.free_pose(sm)
                if pose is not None:
                    f.add(sm, pose, group=g)
    elif room_type == "office":
        n = _n(rng, 1, 3, sc)
        dm = f.model("desk")
        cm = f.model(str(rng.choice(["office_chair", "chair"])))
        g = f.new_group() if n > 1 else None
        gc = f.new_group() if n > 1 else None
        for _ in range(n):
            pose = f.wall_pose(dm)
            if pose is None:
                continue
            d = f.add(dm, pose, group=g)
            tables.append(d)
            ch = f.in_front(d, "", (-0.25, -0.05), model=cm)
            if ch is not None:
                ch.twin_group = gc
        for fam, lo_, hi_ in (("shelf", 1, 2), ("cabinet", 0, 2), ("commode", 0, 1)):
            for _ in range(_n(rng, lo_, hi_, sc)):
                keep(f.place_wall(fam), tables)
        if rng.random() < 0.4 * sc:
            t = keep(f.place_free("table_rect", clearance=0.6), tables)
            if t is not None:
                f.chairs_around(t, "chair", int(rng.integers(2, 5)))
        if rng.random() < 0.3 * sc:
            f.place_wall("bench")
    else:  # bathroom
        f.place_wall("toilet")
        keep(f.place_wall("sink"), tables)
        for fam, p in (("washing_machine", 0.5), ("cabinet", 0.5), ("shelf", 0.4)):
            if rng.random() < p:
                keep(f.place_wall(fam), tables)
        if rng.random() < 0.4:
            f.place_free(str(rng.choice(["stool_round", "stool_square"])))
    # small items -------------------------------------------------------------------------
    surface_families = ["box_item", "plant", "table_lamp", "laptop", "bag"]
    if room_type == "bathroom":
        floor_families = ["trash_can", "box_item", "bag", "plant"]
        floor_weights = np.array([3, 2, 1, 0.5])
        surface_families = ["box_item", "plant"]
    else:
        floor_families = ["trash_can", "box_item", "bag", "backpack", "suitcase", "plant",
                          "floor_lamp", "bean_bag", "ottoman", "chair", "stool_round"]
        floor_weights = np.array([1.5, 4, 2, 2, 1, 1.5, 0.6, 0.5, 0.5, 1.5, 0.3])
    n_items = int(rng.integers(cfg.items[0], cfg.items[1] + 1))
    lamp_done = set()
    for _ in range(n_items):
        if tables and rng.random() < 0.5:
            sw = np.array([0.4, 0.2, 0.15, 0.15, 0.1][:len(surface_families)])
            fam = str(rng.choice(surface_families, p=sw / sw.sum()))
            if fam == "table_lamp":
                cands = [t for t in tables if t.id not in lamp_done]
                if not cands:
                    continue
                inst = f.place_on(fam, cands, soft=False)
                if inst is not None:
                    lamp_done.add(inst.parent)
                continue
            model = f.model(fam)
            if fam == "box_item" and model.height > 0.3:
                continue
            if fam == "plant" and model.height > 0.6:
                continue
            f.place_on(fam, tables, model=model, soft=False)
        elif soft and rng.random() < 0.3:
            f.place_on(str(rng.choice(["cushion", "pillow", "bag"])), soft, soft=True)
        else:
            fam = str(rng.choice(floor_families, p=floor_weights / floor_weights.sum()))
            m = f.model(fam)
            if fam == "plant" and m.height < 0.5:
                continue
            pose = f.wall_pose(m, clearance=0.03) if rng.random() < 0.5 else f.free_pose(m)
            if pose is not None:
                f.add(m, pose)
    # sets of identical boxes (moving boxes, storage)
    if rng.random() < 0.25:
        bm = f.model("box_item")
        g = f.new_group()
        n = 0
        for _ in range(int(rng.integers(2, 4))):
            pose = f.wall_pose(bm, clearance=0.02)
            if pose is not None:
                f.add(bm, pose, group=g)
                n += 1
        if n < 2:
            for i in f.state.instances.values():
                if i.twin_group == g:
                    i.twin_group = None


def build_scene(rng: np.random.Generator, seed: int, cfg: LayoutConfig,
                room_type: str | None = None) -> tuple[SceneState, Furnisher, str]:
    """A furnished room: structure first (floor, ceiling, walls, door, windows), then
    furniture and items."""
    if room_type is None:
        w = np.array([ROOM_WEIGHTS.get(t, 0.1) for t in cfg.room_types])
        room_type = str(rng.choice(cfg.room_types, p=w / w.sum()))
    room = make_room(rng, cfg, room_type)
    state = SceneState(room)
    f = Furnisher(state, rng, seed)
    for fam, label, (v, fc), color in structure_models(room, rng):
        model = ObjectModel(fam, label, [Part(v, fc, color, fam)], placement="fixed",
                            mobility=0.0)
        f.add(model, np.eye(4), structure=True, occupy=False)
    f.doors_and_windows(int(rng.integers(cfg.windows[0], cfg.windows[1] + 1)))
    furnish(f, room_type, cfg)
    return state, f, room_type


def local_pose(state: SceneState, inst: Instance) -> np.ndarray:
    """The pose of an instance relative to its parent (its world pose when it has none)."""
    if inst.parent is None:
        return inst.pose
    return invert_transform(state.instances[inst.parent].pose) @ inst.pose
