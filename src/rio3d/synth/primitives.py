"""Triangle-mesh primitives from which the parametric furniture models are built.

Every primitive returns ``(vertices (N, 3) float64, faces (F, 3) int64)`` with outward
facing triangles. Curved primitives take a segment count; the models use enough segments
that a rotationally symmetric part differs from its turned copy by millimetres only.
"""

from __future__ import annotations

import numpy as np

Geometry = tuple[np.ndarray, np.ndarray]


def box(size, centre=(0.0, 0.0, 0.0)) -> Geometry:
    """An axis-aligned box of full side lengths ``size`` centred at ``centre``."""
    h = np.asarray(size, dtype=np.float64) / 2
    c = np.asarray(centre, dtype=np.float64)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return c + corners * h, faces


def box_from_bounds(lo, hi) -> Geometry:
    """An axis-aligned box between two corners."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    return box(hi - lo, (lo + hi) / 2)


def frustum(r_bottom: float, r_top: float, height: float, centre_bottom=(0.0, 0.0, 0.0),
            segments: int = 48, cap_bottom: bool = True, cap_top: bool = True) -> Geometry:
    """A truncated cone (a cylinder when the radii are equal) about +z."""
    a = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    c = np.asarray(centre_bottom, dtype=np.float64)
    bottom = c + ring * r_bottom
    top = c + ring * r_top + [0, 0, height]
    verts = [bottom, top]
    faces = []
    i = np.arange(segments)
    j = (i + 1) % segments
    faces.append(np.stack([i, j, segments + j], axis=1))
    faces.append(np.stack([i, segments + j, segments + i], axis=1))
    n = 2 * segments
    if cap_bottom:
        verts.append(c[None])
        faces.append(np.stack([np.full(segments, n), j, i], axis=1))
        n += 1
    if cap_top:
        verts.append((c + [0, 0, height])[None])
        faces.append(np.stack([np.full(segments, n), segments + i, segments + j], axis=1))
    return np.concatenate(verts), np.concatenate(faces).astype(np.int64)


def cylinder(radius: float, height: float, centre_bottom=(0.0, 0.0, 0.0),
             segments: int = 48) -> Geometry:
    """A closed cylinder about +z standing on ``centre_bottom``."""
    return frustum(radius, radius, height, centre_bottom, segments)


def rod(p0, p1, radius: float, segments: int = 12) -> Geometry:
    """A closed cylinder between two points (legs, bars, poles)."""
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    v, f = cylinder(radius, L, segments=segments)
    z = d / L
    x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return v @ R.T + p0, f


def superellipsoid(radii, centre=(0.0, 0.0, 0.0), e_vertical: float = 1.0,
                   e_horizontal: float = 1.0, rings: int = 16, segments: int = 32) -> Geometry:
    """A superquadric blob: ``e = 1`` gives an ellipsoid, small ``e`` a rounded box.

    ``e_horizontal`` shapes the footprint (1: an ellipse, about 0.2: a rounded rectangle),
    ``e_vertical`` the side profile (pillows, cushions, bean bags, foliage).
    """
    rx, ry, rz = (float(r) for r in radii)
    eta = np.linspace(-np.pi / 2, np.pi / 2, rings + 1)[1:-1]
    omega = 2 * np.pi * np.arange(segments) / segments

    def spow(x, e):
        return np.sign(x) * np.abs(x) ** e

    ce, se = spow(np.cos(eta), e_vertical), spow(np.sin(eta), e_vertical)
    cw, sw = spow(np.cos(omega), e_horizontal), spow(np.sin(omega), e_horizontal)
    X = rx * ce[:, None] * cw[None, :]
    Y = ry * ce[:, None] * sw[None, :]
    Z = rz * np.repeat(se[:, None], segments, axis=1)
    body = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    verts = np.concatenate([body, [[0, 0, -rz], [0, 0, rz]]]) + np.asarray(centre, float)
    nr = rings - 1
    faces = []
    for r in range(nr - 1):
        i = r * segments + np.arange(segments)
        j = r * segments + (np.arange(segments) + 1) % segments
        faces.append(np.stack([i, j, j + segments], axis=1))
        faces.append(np.stack([i, j + segments, i + segments], axis=1))
    south, north = nr * segments, nr * segments + 1
    i = np.arange(segments)
    j = (i + 1) % segments
    faces.append(np.stack([np.full(segments, south), j, i], axis=1))
    top = (nr - 1) * segments
    faces.append(np.stack([np.full(segments, north), top + i, top + j], axis=1))
    return verts, np.concatenate(faces).astype(np.int64)


def wavy_panel(width: float, height: float, depth: float, waves: float, phase: float,
               centre_bottom=(0.0, 0.0, 0.0), columns: int = 48, rows: int = 8) -> Geometry:
    """A thin vertical panel folded in sine waves along x (curtains): a closed slab."""
    xs = np.linspace(-width / 2, width / 2, columns)
    zs = np.linspace(0, height, rows)
    off = depth * np.sin(2 * np.pi * waves * (xs / width) + phase)
    X, Z = np.meshgrid(xs, zs)
    Y = np.broadcast_to(off, X.shape)
    t = 0.01
    front = np.stack([X, Y - t, Z], axis=-1).reshape(-1, 3)
    back = np.stack([X, Y + t, Z], axis=-1).reshape(-1, 3)
    v = np.concatenate([front, back]) + np.asarray(centre_bottom, float)
    n = columns * rows
    faces = []
    for r in range(rows - 1):
        for side, flip in ((0, False), (n, True)):
            i = side + r * columns + np.arange(columns - 1)
            a = np.stack([i, i + 1, i + columns + 1], axis=1)
            b = np.stack([i, i + columns + 1, i + columns], axis=1)
            if flip:
                a, b = a[:, ::-1], b[:, ::-1]
            faces += [a, b]
    # close the rim (top, bottom, sides) so the slab is a closed surface
    def strip(idx):
        idx = np.asarray(idx)
        return [np.stack([idx[:-1], idx[1:], idx[1:] + n], 1),
                np.stack([idx[:-1], idx[1:] + n, idx[:-1] + n], 1)]
    faces += strip(np.arange(columns)[::-1])
    faces += strip((rows - 1) * columns + np.arange(columns))
    faces += strip(np.arange(rows) * columns)
    faces += strip((np.arange(rows) * columns + columns - 1)[::-1])
    return v, np.concatenate(faces).astype(np.int64)


def merge(parts: list[Geometry]) -> Geometry:
    """Concatenate meshes into one."""
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def transform_geometry(g: Geometry, R: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> Geometry:
    v, f = g
    if R is not None:
        v = v @ np.asarray(R).T
    return v + np.asarray(t, dtype=np.float64), f


def triangle_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                axis=1)


def sample_surface(v: np.ndarray, f: np.ndarray, n: int, rng: np.random.Generator
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points uniformly on the surface, and the triangle each lies on."""
    area = triangle_areas(v, f)
    tri = rng.choice(len(f), size=n, p=area / area.sum())
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    a, b, c = v[f[tri, 0]], v[f[tri, 1]], v[f[tri, 2]]
    pts = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return pts, tri
