"""Reading the checkpoints that training writes."""

from __future__ import annotations

from pathlib import Path

import torch

from rio3d.errors import RioError
from rio3d.models.networks import NetConfig, build_network
from rio3d.utils.config import config_from_dict


def load_checkpoint(path: str | Path) -> tuple[torch.nn.Module, NetConfig, dict]:
    """A network from a checkpoint written by training (``{"config", "state_dict", ...}``)."""
    path = Path(path)
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise RioError(f"{path}: checkpoint not found") from None
    except Exception as exc:  # torch raises pickling, zip and runtime errors alike
        raise RioError(f"{path}: not a readable checkpoint ({type(exc).__name__})") from None
    if not isinstance(ck, dict) or "config" not in ck or "state_dict" not in ck:
        raise RioError(f"{path}: not a rio3d checkpoint")
    cfg = config_from_dict(NetConfig, dict(ck["config"]))
    net = build_network(cfg)
    net.load_state_dict(ck["state_dict"])
    net.eval()
    return net, cfg, ck
