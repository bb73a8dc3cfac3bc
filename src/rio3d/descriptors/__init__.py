"""Local descriptors behind one interface (:class:`Descriptor`): FPFH, SHOT and the learned
TSDF-patch networks. :func:`make_descriptor` builds one by name."""

from rio3d.descriptors.base import Descriptor
from rio3d.descriptors.fpfh import FPFH
from rio3d.descriptors.shot import SHOT
from rio3d.errors import UsageError


def make_descriptor(name: str, **kwargs) -> Descriptor:
    """A descriptor by method name: ``fpfh``, ``shot``, or a learned one (``rio``, ``rio-60``,
    ``rio-120``, ``3dmatch``, loading the shipped weights unless ``checkpoint`` is given)."""
    if name == "fpfh":
        return FPFH(**kwargs)
    if name == "shot":
        return SHOT(**kwargs)
    from rio3d.descriptors.learned import LEARNED_METHODS, LearnedDescriptor

    if name in LEARNED_METHODS:
        return LearnedDescriptor.load(name, **kwargs)
    raise UsageError(f"unknown method {name!r}")


__all__ = ["FPFH", "SHOT", "Descriptor", "make_descriptor"]
