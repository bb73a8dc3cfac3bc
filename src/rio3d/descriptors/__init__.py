"""Local descriptors behind one interface (:class:`Descriptor`): FPFH, SHOT and the learned
TSDF-patch networks. :func:`make_descriptor` builds one by name."""

from collections.abc import Mapping
from pathlib import Path

from rio3d.descriptors.base import Descriptor
from rio3d.descriptors.fpfh import FPFH
from rio3d.descriptors.shot import SHOT
from rio3d.errors import UsageError


def make_descriptor(name: str, weights: Mapping[str, str | Path] | None = None,
                    learned_evaluation: str = "auto", device: str = "cpu",
                    precision: str = "fp32", **kwargs) -> Descriptor:
    """A descriptor by method name: ``fpfh``, ``shot``, or a learned one (``rio``,
    ``rio-static``, ``rio-60``, ``rio-120``, ``3dmatch``), which loads ``weights[name]`` when
    given, else its installed or shipped weights (:mod:`rio3d.descriptors.weights`), and is
    evaluated as ``learned_evaluation`` says (``auto``, ``patch`` or ``dense``, see
    :class:`~rio3d.descriptors.learned.LearnedDescriptor`; the hand-crafted ones ignore
    it), on ``device`` (``cpu``, ``cuda`` or ``auto``) in ``precision`` (``fp32`` or
    ``bf16``; the hand-crafted ones always run on the CPU in double precision)."""
    if name == "fpfh":
        return FPFH(**kwargs)
    if name == "shot":
        return SHOT(**kwargs)
    from rio3d.descriptors.weights import LEARNED_METHODS

    if name in LEARNED_METHODS:
        from rio3d.descriptors.learned import LearnedDescriptor

        checkpoint = (weights or {}).get(name)
        return LearnedDescriptor.load(name, checkpoint, evaluation=learned_evaluation,
                                      device=device, precision=precision, **kwargs)
    raise UsageError(f"unknown method {name!r}")


def method_parts(name: str) -> list[str]:
    """The descriptors of a method name: ``fpfh`` is one, ``fpfh+shot+rio`` a combination
    of three (each described, matched and searched on its own; the verification chooses
    among all their hypotheses, see :class:`~rio3d.pose.relocalize.Relocalizer`)."""
    parts = [p.strip() for p in name.split("+")]
    if not all(parts) or len(set(parts)) != len(parts):
        raise UsageError(f"method {name!r}: a combination joins distinct descriptor names "
                         "with '+'")
    return parts


def make_descriptors(name: str, weights: Mapping[str, str | Path] | None = None
                     ) -> list[Descriptor]:
    """The descriptors of a method name (see :func:`method_parts`), the learned ones with
    ``weights`` as in :func:`make_descriptor`."""
    return [make_descriptor(p, weights) for p in method_parts(name)]


__all__ = ["FPFH", "SHOT", "Descriptor", "make_descriptor", "make_descriptors",
           "method_parts"]
