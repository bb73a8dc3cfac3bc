"""Where the learned descriptors and training run: ``cpu``, ``cuda`` or ``auto``.

``cpu`` is the default everywhere, and the only one whose results are byte-identical from run
to run and for any number of threads (the reliability tests check it). ``cuda`` runs the
networks on the first GPU and refuses to start without one; ``auto`` takes a GPU when PyTorch
sees one, else the CPU. Everything around the networks (volumes, patches, matching, RANSAC)
stays on the CPU.
"""

from __future__ import annotations

from rio3d.errors import UsageError

DEVICES = ("cpu", "cuda", "auto")
"""The names ``--device`` takes."""


def resolve_device(name: str):
    """The ``torch.device`` a device name stands for.

    Raises:
        UsageError: an unknown name, or ``cuda`` where PyTorch sees no GPU.
    """
    import torch

    if name not in DEVICES:
        raise UsageError(f"device must be one of {', '.join(DEVICES)}, not {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise UsageError("--device cuda: PyTorch sees no GPU here (this build or machine has "
                         "none); use --device cpu or auto")
    return torch.device(name)


def device_of(module) -> object:
    """The device of a module's first parameter (the CPU for one without parameters)."""
    import torch

    for p in module.parameters():
        return p.device
    return torch.device("cpu")
