"""Room programmes: what goes into a room of each type, one function per type.

:data:`ROOMS` maps each room type to its function; :data:`ROOM_WEIGHTS` gives how often each
type is drawn, and the tables below give the counts and probabilities of the optional
furniture of each room. :func:`furnish` runs a room's programme and then spreads the small
items. Every draw comes from the :class:`~rio3d.synth.furnisher.Furnisher`'s generator in a
fixed order, so a seed gives the same room.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import make_transform
from rio3d.synth.furnisher import Furnisher, clear_in_3d, world_box
from rio3d.synth.furniture import blanket
from rio3d.synth.scene import Instance, footprint

ROOM_WEIGHTS = {"bedroom": 0.3, "living": 0.25, "dining": 0.15, "office": 0.2, "bathroom": 0.1}
"""How often each room type is drawn (relative weights)."""

BEDROOM_STORAGE = (("wardrobe", 0, 1), ("commode", 0, 1), ("shelf", 0, 1))
"""bedroom: (family, min, max) count at furniture_scale 1."""
BEDROOM_EXTRAS = (("chair", 0.3), ("bean_bag", 0.2), ("floor_lamp", 0.3), ("armchair", 0.2))
"""bedroom: (family, probability)."""
LIVING_STORAGE = (("shelf", 0, 2), ("commode", 0, 1), ("cabinet", 0, 1))
"""living: (family, min, max) count at furniture_scale 1."""
LIVING_EXTRAS = (("floor_lamp", 0.5), ("ottoman", 0.4), ("bean_bag", 0.3))
"""living: (family, probability)."""
DINING_WALL_EXTRAS = (("sink", 0.4), ("washing_machine", 0.3), ("shelf", 0.5), ("commode", 0.3))
"""dining: (family, probability)."""
OFFICE_STORAGE = (("shelf", 1, 2), ("cabinet", 0, 2), ("commode", 0, 1))
"""office: (family, min, max) count at furniture_scale 1."""
CLUTTER_SURFACE = (("book_stack", 0.25), ("monitor", 0.1), ("vase", 0.1))
"""Clutter on support surfaces: (family, weight beside the base items' 0.4, 0.2, 0.15, 0.15,
0.1 for boxes, plants, table lamps, laptops and bags)."""
CLUTTER_FLOOR = (("shoes", 2.0), ("basket", 1.5))
"""Clutter on the floor: (family, weight beside the base floor items' weights)."""
BATHROOM_EXTRAS = (("washing_machine", 0.5), ("cabinet", 0.5), ("shelf", 0.4))
"""bathroom: (family, probability)."""

# generator version 5 (``LayoutConfig.detail``) -----------------------------------------------
MODEL_VARIANTS: dict[str, tuple[str, ...]] = {
    "sofa": ("sofa", "sofa_loose"),
    "chair": ("chair", "chair_armed"),
    "table_rect": ("table_rect", "table_trestle"),
    "box_item": ("box_item", "box_lidded"),
    "trash_can": ("trash_can", "trash_bin"),
}
"""Other designs drawn in place of a family, with equal chances."""
PICTURES = {"bedroom": (1, 3), "living": (1, 4), "dining": (1, 3), "office": (0, 3),
            "bathroom": (0, 1)}
"""Pictures per room type: (min, max), hung with their bottom edge 1.1 to 1.6 m high."""
RADIATOR_UNDER_WINDOW = 0.6
"""The chance that a window has a radiator below it."""
CLOTHES = {"bedroom": (1, 3), "living": (0, 1), "dining": (0, 0), "office": (0, 1),
           "bathroom": (0, 1)}
"""Heaps of clothes per room type: (min, max), on beds and sofas or on the floor."""
KITCHEN_ITEMS = (("microwave", 0.5), ("kettle", 0.5))
"""Dining rooms (which have the kitchen's furniture): (family, probability) on a cabinet,
commode or sink."""


@dataclass
class Furnished:
    """What a room programme has placed that later placements build on."""

    scale: float = 1.0
    """The layout's ``furniture_scale``: multiplies the counts of optional furniture."""
    tables: list[Instance] = field(default_factory=list)
    """Anything with a hard support surface (small items go there)."""
    soft: list[Instance] = field(default_factory=list)
    """Beds, sofas and armchairs (cushions and bags go there)."""


def _keep(inst: Instance | None, out: list[Instance] | None = None) -> Instance | None:
    if inst is not None and out is not None:
        out.append(inst)
    return inst


def _n(rng: np.random.Generator, lo: int, hi: int, scale: float = 1.0) -> int:
    return int(rng.integers(lo, int(round(lo + (hi - lo) * scale)) + 1))


def bedroom(f: Furnisher, out: Furnished) -> None:
    """A bed (nightstands, pillows, maybe a blanket), storage, maybe a desk, extras."""
    rng, sc = f.rng, out.scale
    tables, soft = out.tables, out.soft
    b = _keep(f.place_wall("bed"), soft)
    if b is not None:
        n = 2 if b.model.bounds()[1][0] * 2 > 1.3 and rng.random() < 0.7 else 1
        ns_model = f.model("nightstand")
        group = f.new_group() if n == 2 else None
        sides = [1, -1] if n == 2 else [float(rng.choice([-1, 1]))]
        for sd in sides:
            _keep(f.beside(b, "nightstand", sd, model=ns_model, group=group), tables)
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
    for fam, lo_, hi_ in BEDROOM_STORAGE:
        for _ in range(_n(rng, lo_, hi_, sc)):
            _keep(f.place_wall(fam), tables)
    if rng.random() < 0.6:
        d = _keep(f.place_wall("desk"), tables)
        if d is not None:
            f.in_front(d, str(rng.choice(["chair", "office_chair"])), (-0.25, -0.05))
    for fam, p in BEDROOM_EXTRAS:
        if rng.random() < p * sc:
            f.place_free(fam)


def living(f: Furnisher, out: Furnished) -> None:
    """A sofa (coffee table, cushions, side table, TV), armchairs, storage, extras."""
    rng, sc = f.rng, out.scale
    tables, soft = out.tables, out.soft
    s = _keep(f.place_wall("sofa"), soft)
    ct = None
    if s is not None:
        if rng.random() < 0.9:
            ct = _keep(f.in_front(s, "coffee_table", (0.35, 0.6), facing=False), tables)
        cm = f.model("cushion")
        n = _n(rng, 1, 3)
        g = f.new_group() if n > 1 else None
        for _ in range(n):
            f.place_on("cushion", [s], yaw=0.0, model=cm, group=g, soft=True)
        if rng.random() < 0.5:
            _keep(f.beside(s, "side_table", float(rng.choice([-1, 1]))), tables)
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
    for fam, lo_, hi_ in LIVING_STORAGE:
        for _ in range(_n(rng, lo_, hi_, sc)):
            _keep(f.place_wall(fam), tables)
    for fam, p in LIVING_EXTRAS:
        if rng.random() < p * sc:
            f.place_free(fam)
    if rng.random() < 0.3 * sc:
        t = _keep(f.place_free("table_round", clearance=0.6), tables)
        if t is not None:
            f.chairs_around(t, "chair", int(rng.integers(2, 4)))


def dining(f: Furnisher, out: Furnished) -> None:
    """A table with chairs, a refrigerator, cabinets and wall appliances, stools."""
    rng, sc = f.rng, out.scale
    tables = out.tables
    fam = str(rng.choice(["table_rect", "table_rect", "table_square", "table_round"]))
    t = _keep(f.place_free(fam, clearance=0.7), tables)
    if t is not None:
        f.chairs_around(t, str(rng.choice(["dining_chair", "chair"])),
                        int(rng.integers(2, 7)))
    if rng.random() < 0.7:
        f.place_wall("refrigerator")
    cm = f.model("cabinet")
    for _ in range(_n(rng, 1, 3, sc)):
        _keep(f.place_wall("cabinet"), tables) if rng.random() < 0.5 else _keep(
            f.beside(tables[-1], "cabinet", 1, model=cm) if tables else None, tables)
    for fam, p in DINING_WALL_EXTRAS:
        if rng.random() < p * sc:
            _keep(f.place_wall(fam), tables)
    if rng.random() < 0.3:
        sm = f.model(str(rng.choice(["stool_round", "stool_square"])))
        g = f.new_group()
        for _ in range(int(rng.integers(2, 4))):
            pose = f.free_pose(sm)
            if pose is not None:
                f.add(sm, pose, group=g)


def office(f: Furnisher, out: Furnished) -> None:
    """Desks with chairs (twins), storage, maybe a meeting table and a bench."""
    rng, sc = f.rng, out.scale
    tables = out.tables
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
    for fam, lo_, hi_ in OFFICE_STORAGE:
        for _ in range(_n(rng, lo_, hi_, sc)):
            _keep(f.place_wall(fam), tables)
    if rng.random() < 0.4 * sc:
        t = _keep(f.place_free("table_rect", clearance=0.6), tables)
        if t is not None:
            f.chairs_around(t, "chair", int(rng.integers(2, 5)))
    if rng.random() < 0.3 * sc:
        f.place_wall("bench")


def bathroom(f: Furnisher, out: Furnished) -> None:
    """A toilet, a sink, wall appliances and storage, maybe a stool."""
    rng, tables = f.rng, out.tables
    f.place_wall("toilet")
    _keep(f.place_wall("sink"), tables)
    for fam, p in BATHROOM_EXTRAS:
        if rng.random() < p:
            _keep(f.place_wall(fam), tables)
    if rng.random() < 0.4:
        f.place_free(str(rng.choice(["stool_round", "stool_square"])))


ROOMS: dict[str, Callable[[Furnisher, Furnished], None]] = {
    "bedroom": bedroom, "living": living, "dining": dining, "office": office,
    "bathroom": bathroom,
}
"""The programme of each room type."""
ROOM_TYPES = tuple(ROOMS)


def small_items(f: Furnisher, out: Furnished, room_type: str, items: tuple[int, int],
                clutter: bool = True) -> None:
    """Items on the support surfaces, cushions on soft furniture, clutter on the floor, and
    sometimes a set of identical boxes (an ambiguity group). ``clutter`` adds the families
    of :data:`CLUTTER_SURFACE` and :data:`CLUTTER_FLOOR` (generator version 3; the
    ``simple`` preset has none)."""
    rng = f.rng
    tables, soft = out.tables, out.soft
    surface_families = ["box_item", "plant", "table_lamp", "laptop", "bag"]
    sw = np.array([0.4, 0.2, 0.15, 0.15, 0.1])
    if room_type == "bathroom":
        floor_families = ["trash_can", "box_item", "bag", "plant"]
        floor_weights = np.array([3, 2, 1, 0.5])
        surface_families = ["box_item", "plant"]
        sw = sw[:2]
    else:
        floor_families = ["trash_can", "box_item", "bag", "backpack", "suitcase", "plant",
                          "floor_lamp", "bean_bag", "ottoman", "chair", "stool_round"]
        floor_weights = np.array([1.5, 4, 2, 2, 1, 1.5, 0.6, 0.5, 0.5, 1.5, 0.3])
    if clutter:
        surface_families += [fam for fam, _ in CLUTTER_SURFACE]
        sw = np.r_[sw, [w for _, w in CLUTTER_SURFACE]]
        floor_families += [fam for fam, _ in CLUTTER_FLOOR]
        floor_weights = np.r_[floor_weights, [w for _, w in CLUTTER_FLOOR]]
    n_items = int(rng.integers(items[0], items[1] + 1))
    lamp_done = set()
    for _ in range(n_items):
        if tables and rng.random() < 0.5:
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


def details(f: Furnisher, out: Furnished, room_type: str) -> None:
    """Generator version 5's details: pictures on the walls, radiators under windows, heaps
    of clothes, and a microwave and a kettle in the kitchen."""
    rng, state = f.rng, f.state
    lo, hi = PICTURES[room_type]
    for _ in range(int(rng.integers(lo, hi + 1))):
        f.hang(f.model("picture"), (1.1, 1.6))
    windows = sorted((i for i in state.instances.values() if i.model.family == "window"),
                     key=lambda i: i.id)
    for win in windows:
        if rng.random() >= RADIATOR_UNDER_WINDOW:
            continue
        m = f.model("radiator")
        below = world_box(win.model, win.pose)[0][2] - 0.04
        pose = win.pose @ make_transform(translation=[0.0, 0.015, -win.pose[2, 3]])
        if m.bounds()[1][2] < below and f.occ.fits(footprint(m, pose), 0.0) and \
                clear_in_3d(state, m, pose, 0.01):
            f.add(m, pose)
    lo, hi = CLOTHES[room_type]
    for _ in range(int(rng.integers(lo, hi + 1))):
        m = f.model("clothes")
        if out.soft and rng.random() < 0.6:
            inst = f.place_on("clothes", out.soft, model=m, soft=True)
            if inst is not None and not clear_in_3d(state, m, inst.pose, 0.0,
                                                    ignore={inst.id, inst.parent}):
                del state.instances[inst.id]  # it would lie in a pillow or the blanket
        else:
            pose = f.wall_pose(m, clearance=0.03) if rng.random() < 0.4 else f.free_pose(m)
            if pose is not None:
                f.add(m, pose)
    if room_type == "dining":
        hard = [t for t in out.tables if t.model.family in ("cabinet", "commode", "sink")]
        for fam, p in KITCHEN_ITEMS:
            if hard and rng.random() < p:
                f.place_on(fam, hard, soft=False)


def furnish(f: Furnisher, room_type: str, scale: float = 1.0,
            items: tuple[int, int] = (6, 14), clutter: bool = True, detail: bool = False
            ) -> None:
    """Fill a room: its type's programme, then the small items, then (``detail``) the
    details of :func:`details`.

    Raises:
        ValueError: an unknown room type.
    """
    if room_type not in ROOMS:
        raise ValueError(f"unknown room type {room_type!r} (expected one of "
                         f"{', '.join(ROOMS)})")
    out = Furnished(scale)
    ROOMS[room_type](f, out)
    small_items(f, out, room_type, items, clutter)
    if detail:
        details(f, out, room_type)
