"""Method names as the command line and the benchmark spell them, and what each one runs.

A method is one descriptor (``fpfh``, ``shot``, ``rio``...), the correspondence-free search
(``search``, :mod:`rio3d.pose.search`), or a combination joined by ``+`` (``fpfh+rio``,
``fpfh+search``): each descriptor is matched and searched on its own, the search adds its
hypotheses, and the verifier chooses among all of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from rio3d.descriptors import make_descriptor, method_parts
from rio3d.descriptors.base import Descriptor
from rio3d.pose.search import SearchConfig

SEARCH = "search"
"""The name of the correspondence-free search, alone or in a combination."""


def method_components(name: str, weights: Mapping[str, str | Path] | None = None,
                      learned_evaluation: str = "auto", device: str = "cpu",
                      precision: str = "fp32", fpfh_voxel: float | None = None
                      ) -> tuple[list[Descriptor], SearchConfig | None]:
    """The descriptors of a method (the learned ones with ``weights`` over their installed
    or shipped ones, evaluated per ``patch`` or ``dense``, see
    :class:`~rio3d.descriptors.learned.LearnedDescriptor`, on ``device``, in ``precision``;
    FPFH on its cloud of ``fpfh_voxel``, see :class:`~rio3d.descriptors.fpfh.FPFH`) and
    the search's settings, or None where it has no search.

    Raises:
        UsageError: an unknown name, or a malformed combination.
    """
    parts = method_parts(name)
    descriptors = [make_descriptor(p, weights, learned_evaluation, device=device,
                                   precision=precision,
                                   **({"voxel": fpfh_voxel} if p == "fpfh" else {}))
                   for p in parts if p != SEARCH]
    return descriptors, (SearchConfig() if SEARCH in parts else None)
