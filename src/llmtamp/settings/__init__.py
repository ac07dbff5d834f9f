"""Typed run settings: one frozen RunSettings per run, built from a named profile plus overrides.

Keys are dotted, `section.field` (`engine.search_sample_ratio`, `llm.max_rounds`, `protocol.<switch>`); a bare
field name is accepted where it names one field only. Values may be strings (`--set llm.max_rounds=3`) and
are converted to the field's type; an unknown key, a bad value or an unknown profile is a ConfigError that
names it and the allowed values. The record stores `profile` and `as_flat_dict()`; `from_flat_dict` reads
them back.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import typing
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from llmtamp.errors import ConfigError, did_you_mean
from llmtamp.settings.convert import convert, describe, to_json
from llmtamp.settings.engine import EngineSettings
from llmtamp.settings.llm import LlmSettings
from llmtamp.settings.profiles import DEFAULT_PROFILE, PROFILES
from llmtamp.settings.protocol import ProtocolSettings

SECTIONS: dict[str, type] = {"engine": EngineSettings, "llm": LlmSettings, "protocol": ProtocolSettings}


@dataclass(frozen=True)
class RunSettings:
    profile: str = DEFAULT_PROFILE
    engine: EngineSettings = field(default_factory=EngineSettings)
    llm: LlmSettings = field(default_factory=LlmSettings)
    protocol: ProtocolSettings = field(default_factory=ProtocolSettings)

    def as_flat_dict(self) -> dict[str, Any]:
        """Dotted key -> JSON-able value, for every field of every section (the profile is stored apart)."""
        return {
            f"{name}.{f.name}": to_json(getattr(getattr(self, name), f.name))
            for name in SECTIONS
            for f in dataclasses.fields(getattr(self, name))
        }

    @classmethod
    def from_flat_dict(cls, flat: Mapping[str, Any], profile: str = DEFAULT_PROFILE) -> "RunSettings":
        """The settings `as_flat_dict` wrote (keys it lacks take their defaults, not the profile's)."""
        return _build(profile, dict(flat))

    def replace(self, overrides: Mapping[str, Any]) -> "RunSettings":
        """These settings with `overrides` (dotted keys, as make_settings) applied on top. Only the overridden
        fields are converted (each solve with keyword options comes here); the others are kept as they are."""
        hints = _hints()
        changed: dict[str, dict[str, Any]] = {}
        for key, value in resolve_keys(overrides).items():
            name, fname = key.split(".", 1)
            changed.setdefault(name, {})[fname] = convert(key, value, hints[key])
        return dataclasses.replace(self, **{name: dataclasses.replace(getattr(self, name), **fields)
                                            for name, fields in changed.items()})


def make_settings(profile: str = DEFAULT_PROFILE, overrides: Mapping[str, Any] | None = None) -> RunSettings:
    """The profile's values, then `overrides` (dotted or unique bare keys, or nested tables as TOML gives them)."""
    if profile not in PROFILES:
        raise ConfigError(f"unknown profile {profile!r} (profiles: {', '.join(PROFILES)})")
    values = resolve_keys(PROFILES[profile])
    values.update(resolve_keys(overrides or {}))
    return _build(profile, values)


def known_keys() -> list[str]:
    """Every dotted setting key, with its allowed values (for --help and error messages)."""
    return [f"{key} ({describe(hint)})" for key, hint in _hints().items()]


class _Hints(Mapping[str, Any]):
    """Dotted key -> type hint, each resolved on first use. The keys come from the sections' fields; a hint is
    its field's annotation evaluated in its section's module, as typing.get_type_hints does for all of them,
    which cost a process's first solve with keyword overrides 3-7 ms (54 annotations) where it converts one or
    two."""

    def __init__(self) -> None:
        self._fields = {f"{name}.{f.name}": (section, f.name)
                        for name, section in SECTIONS.items() for f in dataclasses.fields(section)}
        self._resolved: dict[str, Any] = {}

    def __getitem__(self, key: str) -> Any:
        if key not in self._resolved:
            section, fname = self._fields[key]
            self._resolved[key] = typing.get_type_hints(
                _Annotation(section.__annotations__[fname]), vars(sys.modules[section.__module__]))["value"]
        return self._resolved[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._fields)

    def __len__(self) -> int:
        return len(self._fields)

    def __contains__(self, key: object) -> bool:
        return key in self._fields


class _Annotation:
    """One annotation for typing.get_type_hints to evaluate, as it would on the section's class."""

    def __init__(self, annotation: Any) -> None:
        self.__annotations__ = {"value": annotation}


@functools.cache
def _hints() -> Mapping[str, Any]:
    """The settings' type hints by dotted key (SECTIONS is constant: one mapping per process)."""
    return _Hints()


def resolve_keys(values: Mapping[str, Any]) -> dict[str, Any]:
    """Overrides with dotted keys only (for merging two sets of them): flatten nested tables ({'llm': {'max_rounds': 3}}) and resolve bare names to dotted keys."""
    hints = _hints()
    out: dict[str, Any] = {}
    for key, value in _flatten(values):
        if key not in hints:
            matches = [k for k in hints if k.split(".", 1)[1] == key]
            if len(matches) != 1:
                reason = f"ambiguous (one of {', '.join(matches)})" if matches else _unknown_hint(key, hints)
                raise ConfigError(f"unknown setting {key!r} ({reason})")
            key = matches[0]
        out[key] = value
    return out


def _unknown_hint(key: str, hints: Mapping[str, Any]) -> str:
    """The close keys (dotted or bare field names) and where the whole list is, not all of it (40-odd keys)."""
    if "." in key:  # a dotted key: the field names of its own section (a shared `engine.` prefix is no likeness)
        section, field = key.split(".", 1)
        fields = {k.split(".", 1)[1]: k for k in hints if k.split(".", 1)[0] == section}
        if fields:
            guess = did_you_mean(field, fields).strip(" ()").removeprefix("did you mean ").rstrip("?")
            close = f"did you mean {fields[guess]}?" if guess in fields else ""
        else:  # the section itself is mistyped
            close = did_you_mean(key, hints).strip(" ()")
    else:  # a bare field name
        close = did_you_mean(key, {k.split(".", 1)[1] for k in hints}).strip(" ()")
    return (close + " " if close else "") + f"`llmtamp solve --help` lists all {len(hints)}"


def _flatten(values: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    items: list[tuple[str, Any]] = []
    for key, value in values.items():
        if not isinstance(key, str):
            raise ConfigError(f"setting keys must be strings, got {key!r}")
        if isinstance(value, Mapping):
            items += _flatten(value, f"{prefix}{key}.")
        else:
            items.append((prefix + key, value))
    return items


def _build(profile: str, values: dict[str, Any]) -> RunSettings:
    hints = _hints()
    unknown = sorted(set(values) - set(hints))
    if unknown:
        raise ConfigError(f"unknown setting {unknown[0]!r} ({_unknown_hint(unknown[0], hints)})")
    sections = {}
    for name, section in SECTIONS.items():
        kwargs = {
            key.split(".", 1)[1]: convert(key, value, hints[key])
            for key, value in values.items()
            if key.split(".", 1)[0] == name
        }
        sections[name] = section(**kwargs)
    return RunSettings(profile=profile, **sections)
