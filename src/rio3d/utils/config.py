"""One way to turn the typed dataclass configs into plain JSON data and back.

:func:`config_to_dict` writes nested dataclasses as dictionaries, tuples as lists and paths as
strings; :func:`config_from_dict` reads that back into the dataclass, guided by its type
hints (nested configs, tuples of any shape, paths, optional fields). Every config that is
stored (a dataset's settings, a cache key, a checkpoint, a training run's identity) goes
through these two.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


def config_to_dict(cfg: Any) -> Any:
    """Plain JSON data of a config: dataclasses to dicts, tuples to lists, paths to text."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: config_to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, tuple | list):
        return [config_to_dict(x) for x in cfg]
    if isinstance(cfg, dict):
        return {k: config_to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, Path):
        return str(cfg)
    return cfg


def _convert(tp: Any, value: Any) -> Any:
    if value is None:
        return None
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if arg is type(None):
                continue
            return _convert(arg, value)
        return value
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        return config_from_dict(tp, value)
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], x) for x in value)
        if args:
            return tuple(_convert(a, x) for a, x in zip(args, value, strict=True))
        return tuple(value)
    if origin is list:
        (arg,) = typing.get_args(tp) or (Any,)
        return [_convert(arg, x) for x in value]
    if tp is Path:
        return Path(value)
    return value


def config_from_dict(cls: type[T], data: dict) -> T:
    """The config ``cls`` from the plain data :func:`config_to_dict` wrote.

    Raises:
        TypeError: ``data`` names a field that ``cls`` does not have.
    """
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise TypeError(f"{cls.__name__} has no field {', '.join(unknown)}")
    return cls(**{k: _convert(hints.get(k, Any), v) for k, v in data.items()})


def check_choice(owner: str, name: str, value: Any, choices: tuple) -> None:
    """Refuse a mode that is not one of ``choices``, naming the setting.

    Raises:
        UsageError: ``owner.name`` is not one of the choices.
    """
    if value not in choices:
        from rio3d.errors import UsageError

        raise UsageError(f"{owner}.{name} must be one of "
                         f"{', '.join(repr(c) for c in choices)}, not {value!r}")
