"""Per-run table between Python values and PDDL object names (no global registries).

Real objects are named `v<n>` (or keep a readable name for plain identifier strings); optimistic objects,
which stand for stream outputs not computed yet, are named `#<letter><n>` after their output parameter when
they belong to one stream instance, and `#o<n>` when several instances share them (PDDLStream's shared level,
facts.py). One counter numbers both, so the names never clash.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

_IDENT = re.compile(r"[a-z][a-z0-9_\-]*\Z")
_RESERVED = re.compile(r"v\d+\Z")


@dataclass(frozen=True)
class OptimisticObject:
    name: str
    stream: str
    param: str  # the output parameter it stands for, e.g. "?p"
    shared: bool = False  # stands for that output of every instance agreeing on its key (`shared_optimistic`)

    def __repr__(self) -> str:
        return self.name


class ObjectTable:
    def __init__(self, constants: dict[str, Any] | None = None, constant_names: tuple[str, ...] = ()):
        self._by_key: dict[Any, str] = {}
        self.value_of: dict[str, Any] = {}
        self.optimistic: dict[str, OptimisticObject] = {}
        self._counter = 0
        self._opt_counter = 0
        self._shared: dict[Any, str] = {}
        self._opt_values: dict[str, Any] = {}  # optimistic name -> the value a custom opt_gen_fn gave it
        for name in constant_names:
            self.value_of[name] = name
            self._by_key[("str", name)] = name
        for name, value in (constants or {}).items():
            name = name.lower()
            self.value_of[name] = value
            self._by_key[self._key(value)] = name

    @staticmethod
    def _key(value: Any) -> tuple:
        if isinstance(value, str):
            return ("str", value.lower())
        try:
            hash(value)
        except TypeError:
            return ("id", id(value))
        if isinstance(value, float) and value != value:  # NaN never equals itself
            return ("id", id(value))
        return ("val", type(value).__name__, value)

    key_of = _key  # the key a value is interned by (also for values that name shared objects, facts.py)

    def name(self, value: Any) -> str:
        """The PDDL name of a real value, interning it on first sight."""
        key = self._key(value)
        name = self._by_key.get(key)
        if name is not None:
            return name
        if isinstance(value, str) and _IDENT.match(value.lower()) and not _RESERVED.match(value.lower()):
            name = value.lower()
            if name in self.value_of:
                name = None
        if not name:
            name = f"v{self._counter}"
            self._counter += 1
        self._by_key[key] = name
        self.value_of[name] = value
        return name

    def new_optimistic(self, stream: str, param: str, value: Any = None, has_value: bool = False) -> str:
        """A new optimistic object; `has_value`: it stands for `value`, what a custom opt_gen_fn gave (`value`)."""
        letter = param.lstrip("?")[:1] or "x"
        name = f"#{letter}{self._opt_counter}"
        self._opt_counter += 1
        self.optimistic[name] = OptimisticObject(name, stream, param)
        if has_value:
            self._opt_values[name] = value
        return name

    def shared_optimistic(self, key: Any, stream: str, param: str, value: Any = None, has_value: bool = False) -> str:
        """The shared optimistic object of `key` (e.g. stream, selected inputs, output), made on first sight."""
        name = self._shared.get(key)
        if name is None:
            name = self._shared[key] = f"#o{self._opt_counter}"
            self._opt_counter += 1
            self.optimistic[name] = OptimisticObject(name, stream, param, shared=True)
            if has_value:
                self._opt_values[name] = value
        return name

    def is_shared(self, name: str) -> bool:
        obj = self.optimistic.get(name)
        return obj is not None and obj.shared

    def is_optimistic(self, name: str) -> bool:
        return is_optimistic_name(name)

    def value(self, name: str) -> Any:
        """A real object's value; an optimistic one's custom opt_gen_fn value (what PDDLStream passes the
        opt_fns and opt_gen_fns of later instances on it), else its OptimisticObject."""
        if name in self.optimistic:
            return self._opt_values.get(name, self.optimistic[name])
        return self.value_of[name]


def is_optimistic_name(name: str) -> bool:
    """Whether `name` is an optimistic object's (see `ObjectTable.new_optimistic`)."""
    return name.startswith("#")
