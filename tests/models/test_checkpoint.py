"""Checkpoints open safely: tensors and plain data only; anything else is refused unopened."""

from pathlib import Path

import pytest
import torch

from rio3d.descriptors.weights import LEARNED_METHODS, shipped_weights
from rio3d.errors import RioError
from rio3d.models.checkpoint import load_checkpoint, load_state


class Planted:
    """Unpickling this would create a file (the kind of thing a hostile checkpoint does)."""

    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self):
        return (Path.touch, (self.target,))


def test_a_checkpoint_that_would_run_code_is_refused(tmp_path):
    marker = tmp_path / "planted"
    path = tmp_path / "evil.pt"
    torch.save({"config": {}, "state_dict": {}, "extra": Planted(marker)}, path)
    assert not marker.exists()
    with pytest.raises(RioError, match="refused"):
        load_checkpoint(path)
    with pytest.raises(RioError, match="refused"):
        load_state(path)
    assert not marker.exists()


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(RioError, match="not found"):
        load_checkpoint(tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(RioError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(RioError, match="not a rio3d checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(RioError, match="folder"):
        load_checkpoint(tmp_path)


def test_shipped_weights_load_safely():
    for m in LEARNED_METHODS:
        p = shipped_weights(m)
        if p is not None:
            net, cfg, ck = load_checkpoint(p)
            assert "meta" in ck and not net.training and cfg.feature_dim > 0
