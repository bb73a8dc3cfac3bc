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


PRECISIONS = ("fp32", "bf16")
"""The number formats the learned networks run in (``--learned-precision``)."""


def check_precision(name: str, device) -> None:
    """Refuse a precision the device cannot run fast: ``bf16`` needs a GPU or a CPU with
    bfloat16 arithmetic (AVX512-BF16 or AMX), without which PyTorch emulates it, slower than
    ``fp32``.

    Raises:
        UsageError: an unknown name, or ``bf16`` on a CPU without bfloat16 arithmetic.
    """
    import torch

    if name not in PRECISIONS:
        raise UsageError(f"precision must be one of {', '.join(PRECISIONS)}, not {name!r}")
    if name == "bf16" and torch.device(device).type == "cpu" and not cpu_has_bf16():
        raise UsageError("--learned-precision bf16: this CPU has no bfloat16 arithmetic "
                         "(AVX512-BF16 or AMX), so it would run slower than fp32; use fp32")


def cpu_has_bf16() -> bool:
    """Whether PyTorch's CPU kernels (oneDNN) have native bfloat16 arithmetic here."""
    import torch

    try:
        return bool(torch.backends.mkldnn.is_available()
                    and torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def dtype_of(precision: str):
    """The ``torch.dtype`` of a precision name."""
    import torch

    return torch.bfloat16 if precision == "bf16" else torch.float32
