"""Counts describing a dataset's metadata (``rio3d info``)."""

from __future__ import annotations

from typing import Any

from rio3d.dataset.meta import SPLITS
from rio3d.dataset.root import Dataset
from rio3d.geometry.symmetry import Symmetry


def dataset_info(ds: Dataset) -> dict[str, Any]:
    """Scene, scan and change counts of a dataset, from ``3RScan.json`` alone.

    Symmetry counts cover the rigid entries that carry a symmetry label (the bare ids of a
    stripped test split carry none).
    """
    splits = {s: 0 for s in SPLITS}
    sym = {Symmetry(c).short_name: 0 for c in range(4)}
    rescans = with_t = rigid = rigid_t = removed = nonrigid = groups = 0
    for sc in ds.scenes:
        splits[sc.split] += 1
        groups += len(sc.ambiguity)
        for r in sc.scans:
            rescans += 1
            with_t += r.transform is not None
            removed += len(r.removed)
            nonrigid += len(r.nonrigid)
            for e in r.rigid:
                rigid += 1
                rigid_t += e.transform is not None
                if not e.extra.get("__bare__") and not e.extra.get("__no_symmetry__"):
                    sym[e.symmetry.short_name] += 1
    return {
        "scenes": len(ds.scenes),
        "splits": splits,
        "scans": len(ds.scenes) + rescans,
        "rescans": rescans,
        "rescans_with_transform": with_t,
        "rigid": rigid,
        "rigid_with_transform": rigid_t,
        "removed": removed,
        "nonrigid": nonrigid,
        "symmetry": sym,
        "ambiguity_groups": groups,
    }


def format_info(info: dict[str, Any], root: str) -> str:
    """A human-readable table of :func:`dataset_info`."""
    s = info["splits"]
    sym = info["symmetry"]
    rows = [
        ("dataset", root),
        ("scenes", f"{info['scenes']} (train {s['train']}, validation {s['validation']}, "
                   f"test {s['test']})"),
        ("scans", f"{info['scans']} ({info['rescans']} rescans, "
                  f"{info['rescans_with_transform']} with a transform)"),
        ("rigid changes", f"{info['rigid']} ({info['rigid_with_transform']} with a transform)"),
        ("removed", str(info["removed"])),
        ("non-rigid", str(info["nonrigid"])),
        ("symmetry", ", ".join(f"{k} {v}" for k, v in sym.items())),
        ("ambiguity groups", str(info["ambiguity_groups"])),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)
