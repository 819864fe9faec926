"""Validated construction of the core's config dataclasses from plain mappings.

YAML files, ROS parameters and tests all pass dicts; this module turns them into
frozen dataclasses and turns every mistake (typo'd key, missing key, wrong type,
value out of range) into a :class:`ConfigError` that names the field.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, TypeVar

from .errors import ConfigError

__all__ = ["require", "require_finite", "from_mapping", "build"]

T = TypeVar("T")


def require(condition: bool, field: str, reason: str) -> None:
    """Raise :class:`ConfigError` for ``field`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(field, reason)


def require_finite(value: float, field: str, *, positive: bool = False, nonneg: bool = False) -> None:
    """Check that a number is finite and, optionally, > 0 or >= 0."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ConfigError(field, f"must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise ConfigError(field, f"must be > 0, got {value!r}")
    if nonneg and not value >= 0:
        raise ConfigError(field, f"must be >= 0, got {value!r}")


def _coerce(value: Any, annotation: Any, field: str) -> Any:
    """Convert YAML/ROS scalars to the dataclass field's declared type."""
    ann = str(annotation)
    if ann in ("float", "<class 'float'>"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(field, f"must be a number, got {value!r}")
        return float(value)
    if ann in ("int", "<class 'int'>"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(field, f"must be an integer, got {value!r}")
        return value
    if ann in ("bool", "<class 'bool'>"):
        if not isinstance(value, bool):
            raise ConfigError(field, f"must be true or false, got {value!r}")
        return value
    if ann in ("str", "<class 'str'>"):
        if not isinstance(value, str):
            raise ConfigError(field, f"must be a string, got {value!r}")
        return value
    if ann.startswith("tuple[float"):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(field, f"must be a list of numbers, got {value!r}")
        return tuple(_coerce(v, "float", f"{field}[{i}]") for i, v in enumerate(value))
    return value


def from_mapping(cls: type[T], mapping: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build dataclass ``cls`` from ``mapping``; unknown keys and bad values raise ConfigError.

    Fields absent from ``mapping`` take the dataclass default; a field without a
    default is required.
    """
    mapping = dict(mapping or {})
    if not isinstance(mapping, dict):
        raise ConfigError(prefix or cls.__name__, f"must be a mapping, got {mapping!r}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        near = ", ".join(sorted(fields))
        raise ConfigError(_join(prefix, unknown[0]), f"unknown key (known keys: {near})")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name in mapping:
            kwargs[name] = _coerce(mapping[name], f.type, _join(prefix, name))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(_join(prefix, name), "required key is missing")
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise ConfigError(_join(prefix, err.field), err.reason) from None


def build(registry: Mapping[str, type], spec: Mapping[str, Any], what: str) -> Any:
    """Build one of several dataclasses chosen by ``spec["type"]``."""
    if not isinstance(spec, Mapping):
        raise ConfigError(what, f"must be a mapping with a 'type' key, got {spec!r}")
    spec = dict(spec)
    kind = spec.pop("type", None)
    if kind not in registry:
        raise ConfigError(f"{what}.type", f"unknown {what} type {kind!r} (choose from {', '.join(registry)})")
    return from_mapping(registry[kind], spec, prefix=what)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name
