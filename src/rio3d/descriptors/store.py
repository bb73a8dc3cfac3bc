"""Features computed once and kept on disk: the same (scan content, descriptor, settings,
weights, points) is never described twice, across runs and across pose-stage settings.

A feature file is named by the SHA-256 of everything its values depend on:

- the package version, and the nearest-neighbour search's implementation
  (:data:`~rio3d.geometry.nearest.NEAREST_IMPLEMENTATION`: where two points lie exactly as
  near, another one may name the other, and a volume's voxel or a keypoint's cloud point
  then differs);
- the descriptor's :meth:`identity` (its name and settings; for a learned one also the
  SHA-256 of its weights, its evaluation, batch size and device);
- the scan's content: the bytes of its vertices, faces and given normals, the geometry
  settings and the region its volumes cover (:meth:`SceneGeometry.content_digest`);
- the bytes of the described points.

Any change to one of them gives another name, so a stale file is never read; the files are
written atomically, so a killed run leaves none half-written. The values are the float32
features themselves, byte for byte what the descriptor returns. A descriptor without an
``identity`` method, or a scan whose volumes are fused from its RGB-D sequence (whose files
the digest does not read), is described every time.

A learned descriptor's features of patches turned about the vertical (``--learned-turns``)
are kept the same way, one file for all the turns of a set of points, in
``<folder>/<method>-turned/``, their list of turns part of the name.

Other results that many runs share (the change masks of a pair of scans) are kept the same
way by :meth:`FeatureStore.arrays`: named arrays in one ``.npz`` file, named by the SHA-256
of the package version, the nearest-neighbour search's implementation, their kind, their
settings and the bytes of every input array.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rio3d.geometry.nearest import NEAREST_IMPLEMENTATION
from rio3d.utils.io import atomic_open
from rio3d.volumes.scene import SceneGeometry


def feature_key(descriptor, scene: SceneGeometry, points: np.ndarray,
                variant: object = None) -> str | None:
    """The SHA-256 of everything a descriptor's features of ``points`` depend on (see the
    module docstring), or None where that cannot be known (no ``identity``, or volumes
    fused from a sequence). ``variant`` (anything JSON can write) names another kind of
    features of the same points, such as their turned patches' (None: the descriptor's
    own)."""
    from rio3d import __version__

    identity = getattr(descriptor, "identity", None)
    scan = scene.content_digest()
    if identity is None or scan is None:
        return None
    p = np.ascontiguousarray(points, dtype=np.float64)
    head = [__version__, NEAREST_IMPLEMENTATION, identity(), scan, list(p.shape)]
    if variant is not None:
        head.append(variant)
    h = hashlib.sha256(json.dumps(head, sort_keys=True).encode())
    h.update(p.tobytes())
    return h.hexdigest()


class FeatureStore:
    """A folder of feature files (see the module docstring).

    Attributes:
        folder: where the files are kept (``<folder>/<method>/<ab>/<digest>.npy``).
        hits, misses: features read from the folder and computed, in this process.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.hits = 0
        self.misses = 0

    def key(self, descriptor, scene: SceneGeometry, points: np.ndarray,
            variant: object = None) -> str | None:
        """The digest that names these features (:func:`feature_key`), or None where they
        cannot be cached."""
        return feature_key(descriptor, scene, points, variant)

    def path(self, name: str, key: str) -> Path:
        return self.folder / name / key[:2] / f"{key}.npy"

    def features(self, descriptor, scene: SceneGeometry, points: np.ndarray,
                 compute: Callable[[], np.ndarray]) -> tuple[np.ndarray, bool]:
        """The features of ``points``: read from the folder when it has them, else
        ``compute()`` and kept. Returns ``(features, was_read)``."""
        key = self.key(descriptor, scene, points)
        if key is None:
            self.misses += 1
            return compute(), False
        path = self.path(descriptor.name, key)

        def load() -> np.ndarray | None:
            feats = np.load(path, allow_pickle=False)
            return feats if feats.shape[0] == len(points) else None

        def save(f, feats: np.ndarray) -> None:
            np.save(f, np.ascontiguousarray(feats), allow_pickle=False)

        return self._read_or_compute(path, load, save, compute)

    def turned_features(self, descriptor, scene: SceneGeometry, points: np.ndarray,
                        quarter_turns: Sequence[int],
                        compute: Callable[[], list[np.ndarray]]
                        ) -> tuple[list[np.ndarray], bool]:
        """The features of ``points`` with their patches turned by each of
        ``quarter_turns`` (:meth:`~rio3d.descriptors.learned.LearnedDescriptor.compute_turned`),
        one array per turn: read from the folder when it has them, else ``compute()`` and
        kept, all turns in one file (``<folder>/<method>-turned/``). Returns
        ``(features, was_read)``."""
        qs = [int(q) for q in quarter_turns]
        key = self.key(descriptor, scene, points, {"quarter_turns": qs})
        if key is None:
            self.misses += 1
            return compute(), False
        path = self.path(f"{descriptor.name}-turned", key)

        def load() -> list[np.ndarray] | None:
            feats = np.load(path, allow_pickle=False)
            if feats.ndim != 3 or feats.shape[:2] != (len(qs), len(points)):
                return None
            return list(feats)

        def save(f, feats: list[np.ndarray]) -> None:
            np.save(f, np.ascontiguousarray(np.stack(feats)), allow_pickle=False)

        return self._read_or_compute(path, load, save, compute)

    def _read_or_compute(self, path: Path, load: Callable[[], object | None],
                         save: Callable, compute: Callable[[], object]) -> tuple[object, bool]:
        """``load()`` where ``path`` is a readable file (None from it: not usable), else
        ``compute()``, written to ``path`` atomically by ``save(file, value)``; with whether
        it was read. Counts the hits and misses."""
        if path.is_file():
            try:
                found = load()
                if found is not None:
                    self.hits += 1
                    return found, True
            except (OSError, ValueError, KeyError):
                pass  # unreadable: computed again and replaced
        value = compute()
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(path, "wb") as f:
            save(f, value)
        self.misses += 1
        return value, False

    def arrays(self, kind: str, settings: object, inputs: Sequence[np.ndarray | None],
               compute: Callable[[], dict[str, np.ndarray]]
               ) -> tuple[dict[str, np.ndarray], bool]:
        """Named arrays that depend only on ``settings`` (anything JSON can write) and the
        ``inputs`` arrays: read from ``<folder>/<kind>/`` when there, else ``compute()`` and
        kept. Returns ``(arrays, was_read)``."""
        from rio3d import __version__
        from rio3d.utils.digest import array_digest

        head = json.dumps([__version__, NEAREST_IMPLEMENTATION, kind, settings],
                          sort_keys=True).encode()
        key = array_digest(np.frombuffer(head, np.uint8), *inputs)
        path = self.folder / kind / key[:2] / f"{key}.npz"

        def load() -> dict[str, np.ndarray]:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}

        def save(f, found: dict[str, np.ndarray]) -> None:
            np.savez(f, **{k: np.asarray(v) for k, v in found.items()})

        return self._read_or_compute(path, load, save, compute)
