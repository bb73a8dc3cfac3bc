"""Which weights a learned method loads: --weights, then the user cache's installed model,
then the shipped one; installing writes only to the user cache."""

import hashlib

import pytest

from rio3d.descriptors.weights import (
    parse_weights_options,
    resolve_weights,
    shipped_weights,
    weights_record,
)
from rio3d.errors import UsageError
from rio3d.utils.cache import installed_model_path, user_cache


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RIO3D_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_precedence_override_then_installed_then_shipped(cache, tmp_path):
    assert user_cache() == cache
    w = resolve_weights("rio")
    assert w.source == "shipped" and w.path == shipped_weights("rio")
    installed = installed_model_path("rio")
    installed.parent.mkdir(parents=True)
    installed.write_bytes(shipped_weights("rio-static").read_bytes())
    w = resolve_weights("rio")
    assert w.source == "installed" and w.path == installed
    other = tmp_path / "mine.pt"
    other.write_bytes(b"x")
    w = resolve_weights("rio", {"rio": other})
    assert w.source == "--weights" and w.path == other
    rec = weights_record("rio", {"rio": other})
    assert rec["sha256"] == hashlib.sha256(b"x").hexdigest()
    assert weights_record("fpfh") is None
    assert resolve_weights("rio-60").source == "shipped"  # others keep theirs


@pytest.mark.parametrize("item, match", [
    ("rio", "METHOD=PATH"), ("=x", "METHOD=PATH"), ("sift=x", "not a learned method"),
    ("rio=/no/such/file.pt", "not a file")])
def test_bad_weights_options(item, match):
    with pytest.raises(UsageError, match=match):
        parse_weights_options([item])


def test_a_method_named_twice(tmp_path):
    f = tmp_path / "w.pt"
    f.write_bytes(b"x")
    with pytest.raises(UsageError, match="twice"):
        parse_weights_options([f"rio={f}", f"rio={f}"])
    assert parse_weights_options([f"rio={f}"]) == {"rio": f}
    assert parse_weights_options(None) == {}


def test_install_writes_to_the_user_cache_not_the_package(cache, tmp_path):
    from rio3d.models.train import TrainConfig, install_model

    shipped = {m: shipped_weights(m).read_bytes() for m in ("rio", "rio-static")}
    model = tmp_path / "model.pt"
    model.write_bytes(b"trained")
    dest = install_model(model, TrainConfig(root=tmp_path, model="rio", stage="static"))
    assert dest == cache / "models" / "rio-static.pt" and dest.read_bytes() == b"trained"
    dest = install_model(model, TrainConfig(root=tmp_path, model="rio", stage="dynamic"))
    assert dest == cache / "models" / "rio.pt"
    assert {m: shipped_weights(m).read_bytes() for m in shipped} == shipped
    assert resolve_weights("rio").source == "installed"
