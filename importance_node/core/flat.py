"""Dotted-key flattening of nested frozen dataclasses (used by the estimator config)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeAlias

FlatValue: TypeAlias = bool | int | float | str | list[str]


def flatten(obj: Any, prefix: str) -> dict[str, FlatValue]:
    out: dict[str, FlatValue] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = prefix + f.name
        if dataclasses.is_dataclass(value):
            out.update(flatten(value, key + "."))
        elif isinstance(value, tuple):
            out[key] = list(value)
        else:
            out[key] = value
    return out


def coerce(key: str, value: Any, default: FlatValue) -> FlatValue:
    """Check ``value`` against the type of ``default``; ints are accepted for floats."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{key} must be a bool, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{key} must be an int, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{key} must be a number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ValueError(f"{key} must be a string, got {value!r}")
        return value
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{key} must be a list of strings, got {value!r}")
    return list(value)


def build(cls: type[Any], flat: Mapping[str, FlatValue], prefix: str) -> Any:
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        key = prefix + f.name
        if key in flat:
            value = flat[key]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
        else:
            sub_type = type(getattr(cls(), f.name)) if prefix == "" else None
            if sub_type is None or not dataclasses.is_dataclass(sub_type):
                raise ValueError(f"missing configuration key {key}")
            kwargs[f.name] = build(sub_type, flat, key + ".")
    return cls(**kwargs)
