"""The two named profiles: `paper` (the paper's protocol, the reference code where the paper is silent) and
`llmtamp` (our improved set, the defaults of ProtocolSettings).

A profile is a set of dotted settings (`protocol.<switch>`, `engine.<parameter>`) applied over the defaults;
a run's own overrides (`--set`, a sweep's `[settings]`) come on top. docs/PROTOCOL.md explains every value.
"""

from __future__ import annotations

from typing import Any

from llmtamp.errors import ConfigError
from llmtamp.settings.protocol import ProtocolSettings

PAPER: dict[str, Any] = {
    "protocol.max_rounds": 0,  # repair in the same chat until the deadline (plan_streams.py: while not is_timeout_fn())
    "protocol.llm_failure": "raise_limit",  # FAILED, not INFEASIBLE: the complexity limit rises (focused.py)
    "protocol.never_give_up": True,
    "protocol.prompt_hints": False,
    "protocol.relist_actions": True,
    "protocol.answer_format": "reference",
    "protocol.integrated_values": "llm_only",
    "protocol.refinement_feedback": "bilevel",
    "protocol.culprit_hint": False,
    "protocol.placements_per_request": 50,
    "protocol.imaging_per_request": 3,
    "protocol.communication_per_request": 25,
    "protocol.adaptive_balance": "wall_clock",
    "protocol.quota_error": "token_limit",
    "protocol.model_invalid": "invalid_abstraction",
    "protocol.model_conditional_effects": False,
    "protocol.model_action_notes": False,
}
LLMTAMP: dict[str, Any] = {}  # the defaults

PROFILES: dict[str, dict[str, Any]] = {"paper": PAPER, "llmtamp": LLMTAMP}
DEFAULT_PROFILE = "llmtamp"


def profile_values(profile: str) -> dict[str, Any]:
    """The dotted settings of `profile` (ConfigError naming the profile if unknown)."""
    try:
        return dict(PROFILES[profile])
    except KeyError:
        raise ConfigError(f"profile: unknown profile {profile!r} (known: {', '.join(PROFILES)})") from None


def protocol_settings(profile: str = DEFAULT_PROFILE, overrides: dict[str, Any] | None = None) -> ProtocolSettings:
    """The ProtocolSettings of `profile` with dotted `overrides` (only `protocol.*` keys are read here)."""
    values = {**profile_values(profile), **(overrides or {})}
    changes = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("protocol.")}
    return ProtocolSettings().replace(**changes)


def protocol_of(options: dict[str, Any]) -> ProtocolSettings:
    """A run's protocol from its options: a ready ProtocolSettings under "protocol", else the "profile" (default
    llmtamp) with the dotted "settings" overrides."""
    given = options.get("protocol")
    if isinstance(given, ProtocolSettings):
        return given
    if given is not None:
        raise ConfigError(f"options['protocol'] must be ProtocolSettings, got {type(given).__name__}")
    return protocol_settings(options.get("profile", DEFAULT_PROFILE), options.get("settings"))


__all__ = ["DEFAULT_PROFILE", "PROFILES", "profile_values", "protocol_of", "protocol_settings"]
