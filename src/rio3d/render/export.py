"""Exporting re-localization results as coloured PLY files for any 3D viewer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from rio3d.dataset.colors import instance_color
from rio3d.geometry.transforms import apply_transform
from rio3d.render.results import instance_mesh


def _write(path: Path, v: np.ndarray, f: np.ndarray, color) -> None:
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    c = np.broadcast_to(np.asarray(color, float) / 255.0, v.shape)
    m.vertex_colors = o3d.utility.Vector3dVector(np.ascontiguousarray(c))
    tmp = path.with_name(f".{path.name}.tmp.ply")
    o3d.io.write_triangle_mesh(str(tmp), m, write_ascii=False)
    tmp.replace(path)


def export_pair(ds, reference: str, rescan: str, poses: dict[int, np.ndarray],
                out: str | Path) -> list[Path]:
    """Write ``rescan.ply`` (grey) and ``instance-<id>-<label>.ply`` (the reference object at
    its predicted pose, in its instance colour) into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = ds.scan(rescan).labels
    paths = [out / "rescan.ply"]
    _write(paths[0], res.vertices.astype(np.float64), res.faces, (200, 200, 200))
    ref = ds.scan(reference)
    labels = ref.instance_labels()
    for inst, T in sorted(poses.items()):
        v, f = instance_mesh(ref.labels, inst)
        if len(v) == 0:
            continue
        name = labels.get(inst, "object").replace(" ", "_").replace("/", "_")
        p = out / f"instance-{inst}-{name}.ply"
        _write(p, apply_transform(T, v), f, instance_color(inst))
        paths.append(p)
    return paths
