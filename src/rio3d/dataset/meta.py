"""The dataset's metadata files: ``3RScan.json``, ``objects.json`` and ``splits/``.

Parsing is strict about structure and lenient about extras: unknown keys are kept in
``extra`` dictionaries and written back unchanged, so a read-write round trip preserves a
file. Test-split scenes whose transforms are stripped (rigid entries as bare ids, rescans
without ``transform``) are accepted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rio3d.dataset.conventions import matrix_from_json, matrix_to_json
from rio3d.dataset.records import AmbiguityPair, Rescan, RigidEntry, Scene
from rio3d.errors import DatasetError
from rio3d.geometry.symmetry import Symmetry
from rio3d.utils.io import load_json, write_json_atomic, write_text_atomic

SPLITS = ("train", "validation", "test")
SPLIT_FILES = {"train": "train.txt", "validation": "val.txt", "test": "test.txt"}


# ---------------------------------------------------------------------------------------------
# parsing helpers


def _req(obj: dict, key: str, kind: type | tuple[type, ...], path: Path, where: str) -> Any:
    if key not in obj:
        raise DatasetError(path, f"{where}: missing key {key!r}")
    val = obj[key]
    if not isinstance(val, kind) or (isinstance(val, bool) and kind is not bool):
        raise DatasetError(path, f"{where}.{key}: expected {_kind_name(kind)}, got "
                                 f"{type(val).__name__}")
    return val


def _kind_name(kind: type | tuple[type, ...]) -> str:
    if isinstance(kind, tuple):
        return " or ".join(k.__name__ for k in kind)
    return kind.__name__


def _int(v: Any, path: Path, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
        raise DatasetError(path, f"{where}: expected an integer id, got {v!r}")
    return int(v)


def _id_list(v: Any, path: Path, where: str) -> list[int]:
    if not isinstance(v, list):
        raise DatasetError(path, f"{where}: expected a list of ids, got {type(v).__name__}")
    return [_int(x, path, f"{where}[{i}]") for i, x in enumerate(v)]


def _parse_rigid(v: Any, path: Path, where: str) -> RigidEntry:
    if not isinstance(v, dict):  # test split: a bare instance id
        i = _int(v, path, where)
        return RigidEntry(i, i, Symmetry.NONE, None, {"__bare__": True})
    ref = _int(_req(v, "instance_reference", (int, float), path, where), path,
               f"{where}.instance_reference")
    res = _int(v.get("instance_rescan", ref), path, f"{where}.instance_rescan")
    try:
        sym = Symmetry.parse(v.get("symmetry"))
    except ValueError as exc:
        raise DatasetError(path, f"{where}.symmetry: {exc}") from None
    T = None
    if "transform" in v:
        T = matrix_from_json(v["transform"], path=path, where=f"{where}.transform")
    extra = {k: x for k, x in v.items()
             if k not in ("instance_reference", "instance_rescan", "symmetry", "transform")}
    if "symmetry" not in v:
        extra["__no_symmetry__"] = True
    return RigidEntry(ref, res, sym, T, extra)


def _parse_rescan(v: Any, path: Path, where: str) -> Rescan:
    if not isinstance(v, dict):
        raise DatasetError(path, f"{where}: expected an object, got {type(v).__name__}")
    sid = _req(v, "reference", str, path, where)
    T = None
    if "transform" in v:
        T = matrix_from_json(v["transform"], path=path, where=f"{where}.transform")
    rigid_raw = v.get("rigid", [])
    if not isinstance(rigid_raw, list):
        raise DatasetError(path, f"{where}.rigid: expected a list")
    rigid = [_parse_rigid(x, path, f"{where}.rigid[{i}]") for i, x in enumerate(rigid_raw)]
    nonrigid = _id_list(v.get("nonrigid", []), path, f"{where}.nonrigid")
    removed = _id_list(v.get("removed", []), path, f"{where}.removed")
    extra = {k: x for k, x in v.items()
             if k not in ("reference", "transform", "rigid", "nonrigid", "removed")}
    return Rescan(sid, T, rigid, nonrigid, removed, extra)


def _parse_ambiguity(v: Any, path: Path, where: str) -> list[list[AmbiguityPair]]:
    if not isinstance(v, list):
        raise DatasetError(path, f"{where}: expected a list of groups")
    groups = []
    for gi, g in enumerate(v):
        if isinstance(g, dict):  # tolerate a flat list of pairs
            g = [g]
        if not isinstance(g, list):
            raise DatasetError(path, f"{where}[{gi}]: expected a list of pairs")
        pairs = []
        for pi, p in enumerate(g):
            w = f"{where}[{gi}][{pi}]"
            if not isinstance(p, dict):
                raise DatasetError(path, f"{w}: expected an object")
            src = _int(_req(p, "instance_source", (int, float), path, w), path, w)
            tgt = _int(_req(p, "instance_target", (int, float), path, w), path, w)
            T = (matrix_from_json(p["transform"], path=path, where=f"{w}.transform")
                 if "transform" in p else None)
            extra = {k: x for k, x in p.items()
                     if k not in ("instance_source", "instance_target", "transform")}
            pairs.append(AmbiguityPair(src, tgt, T, extra))
        groups.append(pairs)
    return groups


def parse_scenes(data: Any, path: Path) -> list[Scene]:
    """Parse the decoded content of ``3RScan.json``."""
    if not isinstance(data, list):
        raise DatasetError(path, f"expected a list of scenes, got {type(data).__name__}")
    scenes = []
    for si, s in enumerate(data):
        where = f"scene {si}"
        if not isinstance(s, dict):
            raise DatasetError(path, f"{where}: expected an object, got {type(s).__name__}")
        ref = _req(s, "reference", str, path, where)
        where = f"scene {si} ({ref})"
        split = s.get("type", "train")
        if split not in SPLITS:
            raise DatasetError(path, f"{where}.type: {split!r} is not one of {SPLITS}")
        scans_raw = s.get("scans", [])
        if not isinstance(scans_raw, list):
            raise DatasetError(path, f"{where}.scans: expected a list")
        scans = [_parse_rescan(x, path, f"{where}.scans[{i}]") for i, x in enumerate(scans_raw)]
        amb = _parse_ambiguity(s.get("ambiguity", []), path, f"{where}.ambiguity")
        extra = {k: x for k, x in s.items() if k not in ("reference", "type", "scans",
                                                        "ambiguity")}
        if "ambiguity" not in s:
            extra["__no_ambiguity__"] = True
        scenes.append(Scene(ref, split, scans, amb, extra))
    seen: set[str] = set()
    for sc in scenes:
        for sid in sc.scan_ids:
            if sid in seen:
                raise DatasetError(path, f"scan id {sid!r} appears more than once")
            seen.add(sid)
    return scenes


def _public(extra: dict) -> dict:
    return {k: v for k, v in extra.items() if not k.startswith("__")}


def scenes_to_json(scenes: list[Scene]) -> list[dict]:
    """The JSON-ready content of ``3RScan.json`` for these scenes."""
    out = []
    for s in scenes:
        scans = []
        for r in s.scans:
            d: dict[str, Any] = {"reference": r.scan_id}
            if r.transform is not None:
                d["transform"] = matrix_to_json(r.transform)
            rigid = []
            for e in r.rigid:
                if e.extra.get("__bare__"):
                    rigid.append(e.instance_reference)
                    continue
                ed: dict[str, Any] = {"instance_reference": e.instance_reference,
                                      "instance_rescan": e.instance_rescan}
                if not e.extra.get("__no_symmetry__"):
                    ed["symmetry"] = int(e.symmetry)
                if e.transform is not None:
                    ed["transform"] = matrix_to_json(e.transform)
                ed.update(_public(e.extra))
                rigid.append(ed)
            d["rigid"] = rigid
            d["nonrigid"] = list(r.nonrigid)
            d["removed"] = list(r.removed)
            d.update(_public(r.extra))
            scans.append(d)
        sd: dict[str, Any] = {"reference": s.reference, "type": s.split, "scans": scans}
        if s.ambiguity or not s.extra.get("__no_ambiguity__"):
            sd["ambiguity"] = [[{"instance_source": p.instance_source,
                                 "instance_target": p.instance_target,
                                 **({"transform": matrix_to_json(p.transform)}
                                    if p.transform is not None else {}),
                                 **_public(p.extra)} for p in g] for g in s.ambiguity]
        sd.update(_public(s.extra))
        out.append(sd)
    return out


def read_scenes(path: Path) -> list[Scene]:
    """Read and parse ``3RScan.json``."""
    return parse_scenes(load_json(path), path)


# ---------------------------------------------------------------------------------------------
# objects.json (3DSSG)


@dataclass
class ObjectInfo:
    """One object of ``objects.json``; ids are strings in the file, ints here."""

    id: int
    global_id: int | None
    label: str
    ply_color: str | None = None
    attributes: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)


def parse_objects(data: Any, path: Path) -> dict[str, list[ObjectInfo]]:
    """Parse ``objects.json`` into scan id -> objects."""
    if not isinstance(data, dict) or not isinstance(data.get("scans"), list):
        raise DatasetError(path, "expected an object with a 'scans' list")
    out: dict[str, list[ObjectInfo]] = {}
    for si, s in enumerate(data["scans"]):
        where = f"scans[{si}]"
        if not isinstance(s, dict):
            raise DatasetError(path, f"{where}: expected an object")
        sid = _req(s, "scan", str, path, where)
        objs_raw = s.get("objects", [])
        if not isinstance(objs_raw, list):
            raise DatasetError(path, f"{where}.objects: expected a list")
        objs = []
        for oi, o in enumerate(objs_raw):
            w = f"{where}.objects[{oi}]"
            if not isinstance(o, dict):
                raise DatasetError(path, f"{w}: expected an object")
            oid = _int(_to_num(_req(o, "id", (str, int), path, w), path, f"{w}.id"), path, w)
            gid_raw = o.get("global_id")
            gid = None if gid_raw in (None, "") else _int(_to_num(gid_raw, path,
                                                                  f"{w}.global_id"), path, w)
            label = o.get("label", "")
            if not isinstance(label, str):
                raise DatasetError(path, f"{w}.label: expected a string")
            attrs = o.get("attributes", {})
            extra = {k: v for k, v in o.items()
                     if k not in ("id", "global_id", "label", "ply_color", "attributes")}
            objs.append(ObjectInfo(oid, gid, label, o.get("ply_color"),
                                   attrs if isinstance(attrs, dict) else {}, extra))
        out[sid] = objs
    return out


def _to_num(v: Any, path: Path, where: str) -> int:
    if isinstance(v, str):
        try:
            return int(v)
        except ValueError:
            raise DatasetError(path, f"{where}: {v!r} is not an integer") from None
    return v


def objects_to_json(objects: dict[str, list[ObjectInfo]]) -> dict:
    """The JSON-ready content of ``objects.json``."""
    return {"scans": [
        {"scan": sid, "objects": [
            {"id": str(o.id), "global_id": "" if o.global_id is None else str(o.global_id),
             "label": o.label, **({"ply_color": o.ply_color} if o.ply_color else {}),
             "attributes": o.attributes, **o.extra}
            for o in objs]}
        for sid, objs in objects.items()]}


# ---------------------------------------------------------------------------------------------
# splits/


def read_split_file(path: Path) -> list[str]:
    """One scan id per line; blank lines and ``#`` comments are skipped."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise DatasetError(path, "not UTF-8 text") from None
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]


def split_file_text(ids: list[str]) -> str:
    return "".join(f"{i}\n" for i in ids)


# ---------------------------------------------------------------------------------------------
# writers


def write_scenes(path: Path, scenes: list[Scene]) -> None:
    """Write ``3RScan.json`` atomically (a file that holds the same already is left as it
    is, so that the benchmark's stamps of it stay valid)."""
    write_json_atomic(path, scenes_to_json(scenes), indent=None, keep_unchanged=True)


def write_objects(path: Path, objects: dict[str, list[ObjectInfo]]) -> None:
    """Write ``objects.json`` atomically (left as it is where it holds the same)."""
    write_json_atomic(path, objects_to_json(objects), indent=None, keep_unchanged=True)


def write_splits(folder: Path, scenes: list[Scene]) -> None:
    """Write ``splits/train.txt``, ``val.txt`` and ``test.txt`` (reference ids; each left as
    it is where it holds the same)."""
    folder.mkdir(parents=True, exist_ok=True)
    for split, name in SPLIT_FILES.items():
        write_text_atomic(folder / name,
                          split_file_text([s.reference for s in scenes if s.split == split]),
                          keep_unchanged=True)
