"""Scene changes between scans: moved, removed, added and non-rigidly changed objects.

Every rescan is drawn from the reference state independently, following the real figures
of :mod:`rio3d.synth.real_stats`: the number of changes, the rotation angle and tilt of each
motion, and translations from centimetres to metres. Moved objects stay physically placed
(on the floor without collisions, or on a support surface); the items a piece of furniture
carries ride along with it, or are moved on their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rio3d.dataset.labels import label_table
from rio3d.geometry.rotations import axis_angle_matrix, rotation_z
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform
from rio3d.synth import real_stats as rs
from rio3d.synth.furnisher import Furnisher, boxes_overlap, draw_wall, world_box
from rio3d.synth.furniture import blanket, curtain, make_model
from rio3d.synth.scene import Instance, SceneState, footprint


@dataclass
class ChangeSummary:
    """What changed from the reference to one rescan."""

    moved: list[int] = field(default_factory=list)
    removed: list[int] = field(default_factory=list)
    added: list[int] = field(default_factory=list)
    nonrigid: list[int] = field(default_factory=list)


def _centre(inst: Instance) -> np.ndarray:
    lo, hi = inst.model.bounds()
    return apply_transform(inst.pose, ((lo + hi) / 2)[None])[0]


def _seat(inst: Instance, pose: np.ndarray, z: float) -> np.ndarray:
    """Shift a pose vertically so the model's lowest point rests at height ``z``."""
    v = apply_transform(pose, np.concatenate([p.vertices for p in inst.model.parts]))
    out = pose.copy()
    out[2, 3] += z - v[:, 2].min()
    return out


LARGE_CLASSES = ("table / cabinet", "bed / sofa", "appliances")
"""The RIO7 classes of large furniture."""


def _is_large(inst: Instance) -> bool:
    return label_table().rio7(inst.model.label) in LARGE_CLASSES


AT_WALL = 0.4
"""With ``destinations``: the share of moves across the room that end against a wall..."""
BESIDE_FURNITURE = 0.3
"""...and the share that end beside another piece of furniture (the rest: anywhere)."""
ONTO_FURNITURE = 0.15
"""With ``destinations``: the chance that a small object on the floor is put on a table,
shelf or cabinet instead."""


def _hits_hung(state: SceneState, inst: Instance, pose: np.ndarray) -> bool:
    """Whether a posed instance's box meets the box of a picture on a wall."""
    hung = [i for i in state.instances.values() if i.model.placement == "wall_hung"]
    if not hung:
        return False
    box = world_box(inst.model, pose)
    return any(boxes_overlap(box, world_box(h.model, h.pose)) for h in hung)


def _floor_area(inst: Instance) -> float:
    lo, hi = inst.model.bounds()
    return float((hi[0] - lo[0]) * (hi[1] - lo[1]))


def _small_on_floor(state: SceneState, inst: Instance) -> bool:
    lo, hi = inst.model.bounds()
    return (inst.parent is None and inst.model.placement == "floor" and hi[2] - lo[2] < 0.5
            and float(np.hypot(*(hi - lo)[:2])) < 0.6 and not state.children(inst.id))


class SceneChanger:
    """Draws one rescan's state from the reference state."""

    ADDABLE = ("chair", "box_item", "bag", "backpack", "trash_can", "plant", "suitcase",
               "cushion", "stool_round", "floor_lamp", "ottoman")

    def __init__(self, reference: SceneState, rng: np.random.Generator, seed: int,
                 wall_gap: bool = False, large_weight: float = 1.0,
                 destinations: bool = False) -> None:
        self.ref = reference
        self.rng = rng
        self.seed = seed
        self.wall_gap = wall_gap
        """Keep clearances from walls too (see :class:`rio3d.synth.scene.Occupancy`)."""
        self.large_weight = large_weight
        """Multiplies the chance of moving large furniture (:data:`LARGE_CLASSES`)."""
        self.destinations = destinations
        """Send moved objects where people put things (generator version 5): a move across
        the room ends against a wall (:data:`AT_WALL`) or beside furniture
        (:data:`BESIDE_FURNITURE`), and small floor objects may go onto furniture
        (:data:`ONTO_FURNITURE`); without it a move across the room ends anywhere."""

    def draw(self, n_moved: int | None = None) -> tuple[SceneState, ChangeSummary]:
        rng = self.rng
        state = self.ref.copy()
        state.first_new_id = max(self.ref.instances) + 1
        f = Furnisher(state, rng, self.seed, self.wall_gap)
        for inst in state.instances.values():
            if inst.parent is None and not inst.structure and \
                    inst.model.placement not in ("door", "wall_hung"):
                f.occ.place(footprint(inst.model, inst.pose), inst.id)
        self._reserve_doors(f)
        self._register_surface_items(f)
        out = ChangeSummary()
        # removals -------------------------------------------------------------------------
        n_removed = rs.sample_count(rng, rs.REMOVED_PER_RESCAN)
        cands = [i for i in state.instances.values()
                 if not i.structure and i.model.mobility > 0 and i.model.placement != "door"
                 and not state.children(i.id)]
        rng.shuffle(cands)
        for inst in cands[:n_removed]:
            out.removed.append(inst.id)
            f.occ.release(inst.id)
            del state.instances[inst.id]
        # moves ----------------------------------------------------------------------------
        target = rs.sample_count(rng, rs.RIGID_PER_RESCAN) if n_moved is None else n_moved
        movable = [i for i in state.instances.values()
                   if not i.structure and i.model.mobility > 0 and not i.model.nonrigid]
        w = np.array([i.model.mobility * (self.large_weight if _is_large(i) else 1.0)
                      for i in movable])
        order = list(rng.choice(len(movable), size=len(movable), replace=False,
                                p=w / w.sum())) if movable else []
        moved: set[int] = set()
        for k in order:
            if len(moved) >= target:
                break
            inst = movable[k]
            if inst.id in moved or inst.id not in state.instances:
                continue
            riders = self._move(f, state, inst)
            if riders is not None:
                moved.add(inst.id)
                moved.update(riders)
        out.moved = sorted(moved)
        # additions -------------------------------------------------------------------------
        n_added = rs.sample_count(rng, rs.REMOVED_PER_RESCAN)
        supports = [i for i in state.instances.values() if i.model.supports and
                    not i.model.supports[0].soft]
        for j in range(min(n_added, 6)):
            fam = str(rng.choice(self.ADDABLE))
            m = make_model(fam, self.seed * 104729 + 7 * j + int(rng.integers(1 << 20)))
            inst = None
            if m.placement == "surface" and supports:
                inst = f.place_on(fam, supports, model=m, soft=False)
            else:
                pose = f.free_pose(m) if rng.random() < 0.6 else f.wall_pose(m)
                if pose is not None:
                    inst = f.add(m, pose)
            if inst is not None:
                out.added.append(inst.id)
        # non-rigid changes -------------------------------------------------------------------
        n_nr = rs.sample_count(rng, rs.NONRIGID_PER_RESCAN)
        # a soft object carried by a moved one (a cushion on a moved chair) moved rigidly:
        # it is not also reshaped, which would make it a rigid and a non-rigid change at once
        soft_ones = [i for i in state.instances.values() if i.model.nonrigid
                     and i.id not in moved]
        rng.shuffle(soft_ones)
        for inst in soft_ones[:n_nr]:
            inst.model = self._reshape(inst)
            out.nonrigid.append(inst.id)
        return state, out

    # ----------------------------------------------------------------------------------------
    def _reserve_doors(self, f: Furnisher) -> None:
        for inst in f.state.instances.values():
            if inst.model.family == "door":
                w = inst.model.bounds()[1][0]
                a = np.linspace(0, np.pi / 2, 12)
                local = np.vstack([[0.0, 0.0], np.c_[w * np.cos(a), w * np.sin(a)] * 1.05])
                hinge = inst.pose @ make_transform(rotation_z(-inst.opening))
                f.occ.reserve(apply_transform(hinge, np.c_[local, np.zeros(len(local))])[:, :2])

    def _register_surface_items(self, f: Furnisher) -> None:
        for inst in f.state.instances.values():
            if inst.parent is None:
                continue
            parent = f.state.instances[inst.parent]
            for k, _ in enumerate(parent.model.supports):
                local = invert_transform(parent.pose) @ inst.pose
                lo, hi = inst.model.bounds()
                r = 0.5 * float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
                f.surface_items.setdefault((parent.id, k), []).append((local[:2, 3], r))

    def _rotation(self, inst: Instance) -> np.ndarray:
        """A motion's rotation with the real distributions of the total angle and of the tilt.

        The total angle is drawn first, then the tilt (never more than the total; large tilts
        only for objects that can lie on their side, and past 45 degrees they lie at 90); the
        turn about the vertical makes up the rest of the angle.
        """
        rng = self.rng
        total = rs.sample_quantiles(rng, rs.OBJECT_ROTATION_DEG)
        # a tilt never exceeds the total angle of the motion
        cap = total if inst.model.tippable and not self.ref.children(inst.id) else min(total,
                                                                                       15.0)
        tilt = rs.sample_quantiles(rng, rs.OBJECT_TILT_DEG, 0.0,
                                   rs.quantile_probability(rs.OBJECT_TILT_DEG, cap))
        if tilt > 45:  # past 45 degrees an object lies on its side
            tilt = min(90.0 + rng.normal(0, 1.5), total)
        if cap == total and rng.random() < 0.015:  # knocked over
            tilt = 90.0 + rng.normal(0, 1.5)
            total = max(total, tilt)
        # for a tilt t and a turn th, the total angle is about sqrt(t^2 + th^2)
        theta = np.sqrt(max(total ** 2 - tilt ** 2, 0.0))
        theta = np.radians(theta) * rng.choice([-1, 1])
        a = rng.uniform(0, 2 * np.pi)
        tilt_R = axis_angle_matrix([np.cos(a), np.sin(a), 0.0], np.radians(tilt))
        return tilt_R @ rotation_z(theta)

    def _move(self, f: Furnisher, state: SceneState, inst: Instance) -> list[int] | None:
        """Move one instance; returns the ids that ride along, or None if no valid pose."""
        rng = self.rng
        if inst.model.family == "door":
            return self._swing_door(inst)
        old = inst.pose.copy()
        riders = list(state.children(inst.id))
        if inst.parent is not None:
            ok = self._move_item(f, state, inst)
        elif self.destinations and _small_on_floor(state, inst) and \
                rng.random() < ONTO_FURNITURE:
            ok = self._onto_furniture(f, state, inst) or self._move_floor(f, state, inst)
        else:
            ok = self._move_floor(f, state, inst)
        if not ok:
            inst.pose = old
            return None
        delta = inst.pose @ invert_transform(old)
        for r in riders:
            if rng.random() < 0.85 or not self._move_item(f, state, state.instances[r]):
                state.instances[r].pose = delta @ state.instances[r].pose
        return riders

    def _swing_door(self, inst: Instance) -> list[int] | None:
        rng = self.rng
        # the leaf turns about its hinge (its local origin) by at least 15 degrees
        opening = inst.opening
        new = float(np.clip(opening + rng.choice([-1, 1]) * rng.uniform(0.26, 1.4), 0.0, 1.6))
        if abs(new - opening) < 0.2:
            new = 1.2 if opening < 0.6 else 0.0
        inst.pose = inst.pose @ make_transform(rotation_z(new - opening))
        inst.opening = new
        return []

    def _move_floor(self, f: Furnisher, state: SceneState, inst: Instance) -> bool:
        rng = self.rng
        f.occ.release(inst.id)
        room = state.room
        lo, hi = room.bounds
        for _attempt in range(6):
            R = self._rotation(inst)
            c = _centre(inst)
            turned = make_transform(R, c - R @ c) @ inst.pose
            theta = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
            for _t in range(25):
                if theta < 5 or rng.random() < 0.55:
                    dist = float(np.clip(rng.lognormal(np.log(0.12 if theta < 5 else 0.3), 0.8),
                                         0.015, 1.5))
                    a = rng.uniform(0, 2 * np.pi)
                    shift = dist * np.array([np.cos(a), np.sin(a)])
                elif self.destinations:
                    shift = self._destination(state, inst, turned, c) - c[:2]
                else:
                    shift = rng.uniform(lo, hi) - c[:2]
                pose = turned.copy()
                pose[:2, 3] += shift
                pose = _seat(inst, pose, 0.0)
                poly = footprint(inst.model, pose)
                if f.occ.fits(poly, 0.02, allow_reserved=False) and \
                        not _hits_hung(state, inst, pose):
                    inst.pose = pose
                    f.occ.place(poly, inst.id)
                    return True
        f.occ.place(footprint(inst.model, inst.pose), inst.id)
        return False

    def _destination(self, state: SceneState, inst: Instance, turned: np.ndarray,
                     c: np.ndarray) -> np.ndarray:
        """Where a move across the room takes the centre ``c`` of an instance (already
        turned, as ``turned``): against a wall, beside another piece of furniture, or
        anywhere (floor coordinates)."""
        rng, room = self.rng, state.room
        fp = footprint(inst.model, turned) - c[:2]
        u = rng.random()
        if u < AT_WALL:
            k = draw_wall(rng, room)
            a, b = room.edges[k]
            n = room.inward_normal(k)
            p = a + (b - a) * rng.uniform(0.05, 0.95)
            return p + n * (rng.uniform(0.02, 0.05) - float((fp @ n).min()))
        if u < AT_WALL + BESIDE_FURNITURE:
            others = [i for i in state.instances.values()
                      if i.parent is None and not i.structure and i.id != inst.id
                      and i.model.placement in ("floor", "wall")
                      and _floor_area(i) > 0.1]
            if others:
                o = others[int(rng.integers(len(others)))]
                ofp = footprint(o.model, o.pose)
                oc = ofp.mean(axis=0)
                th = rng.uniform(0, 2 * np.pi)
                d = np.array([np.cos(th), np.sin(th)])
                reach = float(((ofp - oc) @ d).max()) + float((fp @ -d).max())
                return oc + d * (reach + rng.uniform(0.03, 0.25))
        lo, hi = room.bounds
        return rng.uniform(lo, hi)

    def _onto_furniture(self, f: Furnisher, state: SceneState, inst: Instance) -> bool:
        """Put a small object from the floor onto a hard support surface below 1.6 m."""
        rng = self.rng
        targets = [i for i in state.instances.values()
                   if i.id != inst.id and any(not s.soft for s in i.model.supports)]
        rng.shuffle(targets)
        old = inst.pose.copy()
        for p in targets[:6]:
            for k, sp in enumerate(p.model.supports):
                if sp.soft or sp.z > 1.6:
                    continue
                pose = f.surface_pose(inst.model, p, k)
                if pose is None:
                    continue
                pose[:3, :3] = self._rotation(inst) @ old[:3, :3]
                sup_z = (p.pose @ make_transform(translation=[0, 0, sp.z]))[2, 3]
                inst.pose = _seat(inst, pose, sup_z)
                inst.parent = p.id
                f.occ.release(inst.id)
                return True
        return False

    def _move_item(self, f: Furnisher, state: SceneState, inst: Instance) -> bool:
        """A small item: elsewhere on its support, on another support, or onto the floor."""
        rng = self.rng
        parent = state.instances.get(inst.parent) if inst.parent is not None else None
        supports = [i for i in state.instances.values()
                    if i.model.supports and i.id != inst.id and i.id not in
                    state.children(inst.id)]
        r = rng.random()
        if parent is not None and r < 0.6:
            targets = [parent]
        elif r < 0.85 and supports:
            soft = inst.model.placement == "soft"
            targets = [s for s in supports if any(sp.soft == soft for sp in s.model.supports)]
            if not targets and parent is not None:
                targets = [parent]
        else:
            targets = []
        old_pose = inst.pose.copy()
        for p in targets:
            for k, sp in enumerate(p.model.supports):
                if (inst.model.placement == "soft") != sp.soft and p is not parent:
                    continue
                pose = f.surface_pose(inst.model, p, k)
                if pose is None:
                    continue
                R = self._rotation(inst)
                # keep the sampled turn relative to the old orientation
                yaw_old = old_pose[:3, :3]
                pose[:3, :3] = R @ yaw_old
                sup_z = (p.pose @ make_transform(translation=[0, 0, sp.z]))[2, 3]
                pose = _seat(inst, pose, sup_z)
                inst.pose = pose
                inst.parent = p.id
                return True
        m = inst.model
        pose = f.free_pose(m)
        if pose is None:
            return False
        R = self._rotation(inst)
        pose[:3, :3] = R @ old_pose[:3, :3]
        pose = _seat(inst, pose, 0.0)
        if not f.occ.fits(footprint(m, pose), 0.02):
            return False
        inst.pose = pose
        inst.parent = None
        f.occ.place(footprint(m, pose), inst.id)
        return True

    def _reshape(self, inst: Instance):
        """A new shape for a curtain or blanket (same size and place, other folds)."""
        fam = inst.model.family
        rng = np.random.default_rng(self.seed * 613 + inst.id + int(self.rng.integers(1 << 20)))
        lo, hi = inst.model.bounds()
        if fam == "curtain":
            return curtain(rng, width=float(hi[0] - lo[0]) * rng.uniform(0.6, 1.3),
                           height=float(hi[2] - lo[2]))
        return blanket(rng, width=float(hi[1] - lo[1]), length=float(hi[0] - lo[0]) *
                       rng.uniform(0.7, 1.2))
