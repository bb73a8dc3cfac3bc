"""Reading the checkpoints that training writes, safely.

Checkpoints are loaded with ``torch.load(..., weights_only=True)``: only tensors and plain
data (dicts, lists, numbers, strings) are accepted, so a checkpoint from elsewhere cannot run
code when it is opened. One that needs more is refused with a one-line error.
"""

from __future__ import annotations

from pathlib import Path

import torch

from rio3d.errors import RioError
from rio3d.models.networks import NetConfig, build_network
from rio3d.utils.config import config_from_dict


def load_state(path: str | Path) -> dict:
    """The content of a checkpoint file (tensors and plain data only).

    Raises:
        RioError: a missing file, an unreadable one, or one holding other objects (which are
            never built: their code does not run).
    """
    import pickle

    path = Path(path)
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise RioError(f"{path}: checkpoint not found") from None
    except IsADirectoryError:
        raise RioError(f"{path}: is a folder, expected a checkpoint file") from None
    except pickle.UnpicklingError as exc:
        if "global" not in str(exc).lower():  # no forbidden object: not a pickle at all
            raise RioError(f"{path}: not a readable checkpoint (UnpicklingError)") from None
        raise RioError(f"{path}: refused: the checkpoint holds objects other than tensors and "
                       "plain data, and opening it could run code") from None
    except Exception as exc:  # torch raises zip and runtime errors alike
        raise RioError(f"{path}: not a readable checkpoint ({type(exc).__name__})") from None
    if not isinstance(ck, dict):
        raise RioError(f"{path}: not a rio3d checkpoint")
    return ck


def load_checkpoint(path: str | Path) -> tuple[torch.nn.Module, NetConfig, dict]:
    """A network from a checkpoint written by training (``{"config", "state_dict", ...}``).

    Raises:
        RioError: see :func:`load_state`; or a file that is no rio3d checkpoint.
    """
    path = Path(path)
    ck = load_state(path)
    if "config" not in ck or "state_dict" not in ck:
        raise RioError(f"{path}: not a rio3d checkpoint")
    cfg = config_from_dict(NetConfig, dict(ck["config"]))
    net = build_network(cfg)
    net.load_state_dict(ck["state_dict"])
    net.eval()
    return net, cfg, ck
