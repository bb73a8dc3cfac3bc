"""The correspondence-free search: its FFT scores equal the direct sum, it finds a moved and
turned object in a constructed room, and its settings are checked."""

import numpy as np
import pytest

from rio3d.errors import UsageError
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.transforms import apply_transform, make_transform
from rio3d.pose.search import RescanField, SearchConfig, search_hypotheses, search_poses
from rio3d.pose.verify import VerifyConfig, hypothesis_scores


def plane(origin, u, v, n, step, rng):
    """Points on a rectangle ``origin + a u + b v`` with the normal ``n``, jittered."""
    a = np.arange(0, np.linalg.norm(u), step)
    b = np.arange(0, np.linalg.norm(v), step)
    A, B = np.meshgrid(a, b, indexing="ij")
    uu, vv = np.asarray(u) / np.linalg.norm(u), np.asarray(v) / np.linalg.norm(v)
    p = np.asarray(origin) + A.reshape(-1, 1) * uu + B.reshape(-1, 1) * vv
    p += rng.normal(0, 0.002, p.shape)
    return p, np.tile(np.asarray(n, float), (len(p), 1))


def l_shape(rng, step=0.02):
    """An L-shaped object (no rotational symmetry): two boxes' outward faces, 0.9 x 0.6 m."""
    pts, nrm = [], []
    for lo, hi in (([0, 0, 0], [0.9, 0.3, 0.5]), ([0, 0.3, 0], [0.3, 0.6, 0.5])):
        lo, hi = np.array(lo, float), np.array(hi, float)
        d = hi - lo
        for ax in range(3):
            for side in (0, 1):
                o = lo.copy()
                o[ax] = hi[ax] if side else lo[ax]
                u = np.zeros(3)
                v = np.zeros(3)
                a1, a2 = [k for k in range(3) if k != ax]
                u[a1], v[a2] = d[a1], d[a2]
                n = np.zeros(3)
                n[ax] = 1 if side else -1
                if ax == 2 and not side:
                    continue  # the bottom rests on the floor, unseen
                p, q = plane(o, u, v, n, step, rng)
                pts.append(p)
                nrm.append(q)
    return np.concatenate(pts), np.concatenate(nrm)


def room(rng, obj, obj_n):
    """A 5 x 4 m room (floor and two walls, normals inwards) holding the object."""
    parts = [plane([0, 0, 0], [5, 0, 0], [0, 4, 0], [0, 0, 1], 0.03, rng),
             plane([0, 0, 0], [5, 0, 0], [0, 0, 2.5], [0, 1, 0], 0.03, rng),
             plane([0, 0, 0], [0, 4, 0], [0, 0, 2.5], [1, 0, 0], 0.03, rng), (obj, obj_n)]
    return np.concatenate([p for p, _ in parts]), np.concatenate([n for _, n in parts])


@pytest.fixture
def scene():
    rng = np.random.default_rng(0)
    obj, obj_n = l_shape(rng)
    obj = obj + [0.5, 0.5, 0.0]  # where it stood in the reference
    c = obj.mean(axis=0)
    R = rotation_z(np.radians(70))
    truth = make_transform(R, c - R @ c + [2.2, 1.4, 0.0])
    pts, nrm = room(rng, apply_transform(truth, obj), obj_n @ R.T)
    return obj, obj_n, pts, nrm, truth


def test_fft_scores_equal_the_direct_sum(scene):
    """The score the FFT gives a coarse pose is the object's splat weights times the field,
    summed directly at that pose."""
    obj, _, pts, nrm, _ = scene
    cfg = SearchConfig()
    field = RescanField(pts, nrm, cfg)
    for T, score in search_poses(obj, field, cfg)[:5]:
        u = (apply_transform(T, obj) - field.origin) / field.voxel
        i0 = np.floor(u).astype(int)
        f = u - i0
        direct = 0.0
        for d in np.ndindex(2, 2, 2):
            w = np.prod(np.where(np.array(d), f, 1 - f), axis=1)
            j = i0 + np.array(d)
            inside = np.all((j >= 0) & (j < np.array(field.shape)), axis=1)
            direct += float((w[inside] * field.field[tuple(j[inside].T)]).sum())
        assert score == pytest.approx(direct / len(obj), abs=2e-4)


def test_the_search_finds_a_moved_and_turned_object(scene):
    obj, obj_n, pts, nrm, truth = scene
    cfg = SearchConfig()
    hyps = search_hypotheses(obj, RescanField(pts, nrm, cfg), pts, nrm, cfg)
    assert 1 <= len(hyps) <= cfg.candidates
    s = hypothesis_scores(np.stack(hyps), obj, obj_n, pts, nrm, 0.03, VerifyConfig("free-space"))
    best = hyps[int(np.argmax(s))]
    c = obj.mean(axis=0)
    assert np.linalg.norm(apply_transform(best, c[None]) - apply_transform(truth, c[None])) \
        < 0.03
    R = best[:3, :3].T @ truth[:3, :3]
    assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 3
    # and the same answer every time
    again = search_hypotheses(obj, RescanField(pts, nrm, cfg), pts, nrm, cfg)
    assert all(np.array_equal(a, b) for a, b in zip(hyps, again, strict=True))


@pytest.mark.parametrize("change", [{"voxel": 0}, {"yaw_step": -5}, {"candidates": 0},
                                    {"free_weight": -1}, {"icp_distances": (0.1, 0.0)}])
def test_settings_are_checked(change):
    with pytest.raises(UsageError, match="SearchConfig"):
        SearchConfig(**change)


def test_the_search_replaces_a_descriptor_pose_only_by_the_margin(scene):
    """In a combination, the verifier keeps the descriptor's pose unless the search's scores
    higher by the margin: with matches that all point 0.6 m off, the search's pose wins at
    margin 0 and loses at margin 2 (beyond any score difference)."""
    from rio3d.pose.relocalize import Relocalizer, RelocalizerConfig
    from rio3d.volumes.scene import SceneGeometry

    obj, _, pts, _, truth = scene
    G_ref, G_res = SceneGeometry(obj), SceneGeometry(pts)
    c = obj.mean(axis=0)

    def off(T):
        return float(np.linalg.norm(apply_transform(T, c[None]) - apply_transform(truth,
                                                                                  c[None])))

    cfg = RelocalizerConfig(refine="none")
    alone = Relocalizer([], cfg, search=SearchConfig()).estimate_pose(G_ref, obj, [], G_res)
    assert off(alone.transform) < 0.03 and alone.inliers == 0
    wrong = make_transform(translation=[0.6, 0.0, 0.0]) @ truth
    src = obj[::7]
    matches = [(src, apply_transform(wrong, src))]
    for margin, search_wins in ((0.0, True), (2.0, False)):
        reloc = Relocalizer([], cfg, search=SearchConfig(margin=margin))
        pose = reloc.estimate_pose(G_ref, obj, matches, G_res)
        assert (off(pose.transform) < 0.03) is search_wins
        assert (pose.inliers == 0) is search_wins


def test_a_surface_mask_keeps_only_allowed_surface_in_the_field():
    """Two floor patches; masking one out leaves it no surface value, while the free space
    in front of it stays (every point saw the space it looks into)."""
    rng = np.random.default_rng(0)
    a, an = plane([0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], 0.02, rng)
    b, bn = plane([2, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], 0.02, rng)
    pts, nrm = np.r_[a, b], np.r_[an, bn]
    cfg = SearchConfig()
    full = RescanField(pts, nrm, cfg)
    masked = RescanField(pts, nrm, cfg, surface=np.r_[np.ones(len(a), bool),
                                                      np.zeros(len(b), bool)])

    def at(field, p):
        i = field._index(np.asarray([p], float))[0]
        return field.field[tuple(i)]

    for f in (full, masked):
        assert at(f, [0.5, 0.5, 0]) > 0.5 and at(f, [2.5, 0.5, 0.3]) < 0
    assert at(full, [2.5, 0.5, 0]) > 0.5 and at(masked, [2.5, 0.5, 0]) <= 0
