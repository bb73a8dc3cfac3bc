"""Shared fixtures: a hand-made toy dataset whose every answer is known."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from rio3d.dataset.meta import (
    AmbiguityPair,
    Rescan,
    RigidEntry,
    Scene,
    write_scenes,
    write_splits,
)
from rio3d.dataset.obj import Mesh, write_obj
from rio3d.dataset.ply import LabelledMesh, write_labels_ply
from rio3d.dataset.semseg import OrientedBox, SegGroup, SemSeg, write_semseg
from rio3d.geometry.rotations import rotation_z
from rio3d.geometry.symmetry import Symmetry
from rio3d.geometry.transforms import apply_transform, invert_transform, make_transform


def box_mesh(centre, size) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of an axis-aligned box."""
    c = np.asarray(centre, float)
    h = np.asarray(size, float) / 2
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    v = c + corners * h
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def about_centre(R: np.ndarray, c: np.ndarray, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A motion turning by R about the point c, then shifting."""
    return make_transform(R, c - R @ c + np.asarray(shift))


@dataclass
class Toy:
    root: Path
    ref: str
    rescan: str
    M: np.ndarray  # rescan -> reference
    centres: dict[int, np.ndarray]
    motions: dict[int, np.ndarray]  # in reference coordinates
    T: dict[int, np.ndarray]  # ground-truth reference -> rescan transforms
    amb: np.ndarray  # maps instance 2 onto 3 (reference coordinates)


def write_scan(folder: Path, scan_id: str, parts: list[tuple[int, str, np.ndarray, np.ndarray]]
               ) -> None:
    verts, faces, oid, groups = [], [], [], []
    off = 0
    for inst, label, v, f in parts:
        verts.append(v)
        faces.append(f + off)
        oid.append(np.full(len(v), inst))
        off += len(v)
        groups.append(SegGroup(inst, inst, label, [inst], OrientedBox.from_points(v)))
    V = np.concatenate(verts)
    F = np.concatenate(faces)
    O = np.concatenate(oid)
    folder.mkdir(parents=True, exist_ok=True)
    colors = np.full((len(V), 3), 200, np.uint8)
    write_obj(folder / "mesh.refined.v2.obj", Mesh(V, F, colors))
    n = len(V)
    write_labels_ply(folder / "labels.instances.annotated.v2.ply",
                     LabelledMesh(V.astype(np.float32), colors, F, O, O.copy(),
                                  np.full(n, 5), np.full(n, 4), np.full(n, 5)))
    write_semseg(folder / "semseg.v2.json", SemSeg(scan_id, groups))


def build_toy(root: Path) -> Toy:
    """A scene far from the origin: 1 chair moved and turned 90 deg, 2 pillow moved,
    3 pillow (twin of 2) unmoved, 4 box removed, 5 table (C4) turned by 90 deg."""
    ref, res = "ref-0000", "rescan-0000"
    centres = {1: np.array([5.0, 4.0, 0.5]), 2: np.array([6.0, 3.0, 0.2]),
               3: np.array([6.5, 3.0, 0.2]), 4: np.array([4.0, 5.0, 0.3]),
               5: np.array([7.0, 5.0, 0.4])}
    sizes = {1: (0.5, 0.4, 1.0), 2: (0.4, 0.3, 0.15), 3: (0.4, 0.3, 0.15), 4: (0.3, 0.3, 0.3),
             5: (0.8, 0.8, 0.8)}
    labels = {1: "chair", 2: "pillow", 3: "pillow", 4: "box", 5: "table"}
    M = make_transform(rotation_z(np.radians(30)), [1.0, 2.0, 0.0])
    Minv = invert_transform(M)
    motions = {1: about_centre(rotation_z(np.radians(90)), centres[1], (0.5, 0.0, 0.0)),
               2: about_centre(np.eye(3), centres[2], (0.0, -1.0, 0.0)),
               3: np.eye(4),
               5: about_centre(rotation_z(np.radians(90)), centres[5])}
    T = {i: Minv @ m for i, m in motions.items()}
    ref_parts, res_parts = [], []
    for i, c in centres.items():
        v, f = box_mesh(c, sizes[i])
        ref_parts.append((i, labels[i], v, f))
        if i in T:
            res_parts.append((i, labels[i], apply_transform(T[i], v), f))
    write_scan(root / ref, ref, ref_parts)
    write_scan(root / res, res, res_parts)
    amb = make_transform(translation=centres[3] - centres[2])
    scene = Scene(ref, "test", [Rescan(res, M, [
        RigidEntry(1, 1, Symmetry.NONE, T[1]),
        RigidEntry(2, 2, Symmetry.NONE, T[2]),
        RigidEntry(5, 5, Symmetry.C4, T[5]),
    ], nonrigid=[], removed=[4])], ambiguity=[[AmbiguityPair(2, 3, amb)]])
    write_scenes(root / "3RScan.json", [scene])
    write_splits(root / "splits", [scene])
    return Toy(root, ref, res, M, centres, motions, T, amb)


@pytest.fixture(autouse=True, scope="session")
def _own_user_cache(tmp_path_factory):
    """The tests' own user cache: models installed by a user (``rio3d train --install``)
    must not change what the tests load, and the tests must not install into the user's."""
    import os

    old = os.environ.get("RIO3D_CACHE")
    os.environ["RIO3D_CACHE"] = str(tmp_path_factory.mktemp("user-cache"))
    yield
    if old is None:
        os.environ.pop("RIO3D_CACHE", None)
    else:
        os.environ["RIO3D_CACHE"] = old


@pytest.fixture(autouse=True)
def _thread_variables_as_they_were():
    """Each test starts with the thread-count variables of the session (``OMP_NUM_THREADS``,
    ``MKL_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``): code run in-process may set them
    (``--threads``), and workers spawned by a later test would inherit them."""
    from rio3d.utils.threads import kept_thread_variables

    with kept_thread_variables():
        yield


@pytest.fixture
def toy(tmp_path: Path) -> Toy:
    return build_toy(tmp_path / "toy")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """A small synthetic dataset (tiny preset, two test scenes, one rescan each, no frames),
    generated once per test session."""
    from rio3d.synth.config import SynthConfig
    from rio3d.synth.generate import generate_dataset

    root = tmp_path_factory.mktemp("tiny-dataset") / "ds"
    cfg = SynthConfig.preset_config("tiny", scenes=2, seed=11, rescans=1)
    cfg.sequence = False
    cfg.split = (0.0, 0.0, 1.0)
    generate_dataset(root, cfg, progress=False)
    return root


def run_killed(args: list[str], ready, timeout: float = 300.0) -> None:
    """Run ``python -m rio3d.cli.main ARGS`` (or ``python ARGS`` when ``args[0]`` is ``-c``)
    and SIGKILL it, with any worker it started, as soon as ``ready()`` is true; fail when it
    ends by itself first, since the test then proves nothing."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, *args] if args[0] == "-c" else [sys.executable, "-m",
                                                           "rio3d.cli.main", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, cwd=Path(__file__).resolve().parent.parent)
    start = time.monotonic()
    try:
        while not ready():
            if proc.poll() is not None:
                raise AssertionError("the run ended before it could be killed: "
                                     + proc.stderr.read().decode()[-2000:])
            if time.monotonic() - start > timeout:
                raise AssertionError("the run never reached the point to kill it at")
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
