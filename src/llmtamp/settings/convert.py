"""Typed conversion of setting values (from TOML, JSON or `--set name=value` strings) with errors naming the key."""

from __future__ import annotations

import math
import types
import typing
from enum import Enum
from typing import Any

from llmtamp.errors import ConfigError

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")
_NONE = ("none", "null")


def require(condition: bool, key: str, message: str) -> None:
    """Raise a ConfigError naming `key` unless `condition` holds (for dataclass __post_init__ checks)."""
    if not condition:
        raise ConfigError(f"setting {key!r}: {message}")


def describe(hint: Any) -> str:
    """The allowed values of a type, for error messages."""
    args = typing.get_args(hint)
    if _is_optional(hint):
        return f"{describe(next(a for a in args if a is not type(None)))} or none"
    if typing.get_origin(hint) is tuple:
        return f"a comma-separated list of {describe(args[0])}"
    if isinstance(hint, type) and issubclass(hint, Enum):
        return "one of " + ", ".join(str(m.value) for m in hint)
    return {bool: "true or false", int: "an integer", float: "a number or inf", str: "a string"}.get(hint, str(hint))


def convert(key: str, value: Any, hint: Any) -> Any:
    """`value` as type `hint`; a string is parsed. ConfigError naming `key` and the allowed values if it does not fit."""
    try:
        return _convert(value, hint)
    except (TypeError, ValueError):
        raise ConfigError(f"setting {key!r}: expected {describe(hint)}, got {value!r}") from None


def to_json(value: Any) -> Any:
    """A setting value as JSON (enums by name, tuples as lists, infinities as the strings 'inf'/'-inf')."""
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, tuple):
        return [to_json(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def _is_optional(hint: Any) -> bool:
    return typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint)


def _convert(value: Any, hint: Any) -> Any:
    if _is_optional(hint):
        if value is None or (isinstance(value, str) and value.strip().lower() in _NONE):
            return None
        return _convert(value, next(a for a in typing.get_args(hint) if a is not type(None)))
    if typing.get_origin(hint) is tuple:
        if isinstance(value, str):
            items = [part.strip() for part in value.split(",")] if value.strip() else []
        elif isinstance(value, (list, tuple)):
            items = list(value)
        elif isinstance(value, (set, frozenset)):  # PDDLStream's replan_actions={'pick'}: in a fixed order
            items = sorted(value, key=str)
        else:
            raise TypeError(value)
        return tuple(_convert(v, typing.get_args(hint)[0]) for v in items)
    if isinstance(hint, type) and issubclass(hint, Enum):
        return hint(value.strip().lower() if isinstance(value, str) else value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
            return value.strip().lower() in _TRUE
        raise ValueError(value)
    if hint is int:
        if isinstance(value, bool) or isinstance(value, float):
            raise TypeError(value)
        return int(value.strip()) if isinstance(value, str) else _exact(value, int)
    if hint is float:
        if isinstance(value, bool):
            raise TypeError(value)
        result = float(value.strip()) if isinstance(value, str) else float(_exact(value, (int, float)))
        if math.isnan(result):
            raise ValueError(value)
        return result
    if hint is str:
        return _exact(value, str)
    raise TypeError(f"unsupported setting type {hint!r}")


def _exact(value: Any, kinds: type | tuple[type, ...]) -> Any:
    if not isinstance(value, kinds):
        raise TypeError(value)
    return value
