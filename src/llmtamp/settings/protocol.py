"""ProtocolSettings: every place where our LLM protocol may differ from the paper's, as one typed switch.

Each field is one behaviour of the LLM planners (or of the engine around them) that changes a quantity the
paper reports. The `paper` profile sets every switch to the paper's (or, where the paper is silent, the
reference code's) behaviour; the `llmtamp` profile sets our improved choices (profiles.py). docs/PROTOCOL.md
has one row per field: what the paper/reference does and where, what we do, and why.

Values are validated when the settings are built: an unknown field or a value of the wrong type or outside
the allowed choices raises ConfigError naming the key (`protocol.<field>`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import Any, Literal, get_args, get_type_hints

from llmtamp.errors import ConfigError, ProviderError, TokenLimitError

AnswerFormat = Literal["reference", "llmtamp"]
LlmFailure = Literal["raise_limit", "infeasible"]
IntegratedValues = Literal["llm_only", "llm_then_engineered"]
RefinementFeedback = Literal["none", "bilevel", "all"]
Balance = Literal["wall_clock", "work_units"]
QuotaError = Literal["token_limit", "error"]
ModelInvalid = Literal["invalid_abstraction", "timeout"]


@dataclass(frozen=True)
class ProtocolSettings:
    """The LLM protocol of one run (defaults: the `llmtamp` profile). See docs/PROTOCOL.md per field."""

    # --- PDDL and INTEGRATED dialog ------------------------------------------------------------------------
    max_rounds: int = 4  # answers per planning call (first + repairs); 0 = repair in the same chat until the deadline
    llm_failure: LlmFailure = "infeasible"  # a planning call without a valid plan: a proof (FD-like) or raise the limit
    never_give_up: bool = False  # system prompts tell the model to keep trying (the reference's wording)
    prompt_hints: bool = True  # our extra prompt text: failed-test/blocking-fact notes, sampler geometry hints
    relist_actions: bool = False  # invalid-action feedback repeats the whole list of valid instances (reference)
    answer_format: AnswerFormat = "llmtamp"  # headers and fields asked for (reference: Placements:, --Poses--: ...)
    # --- INTEGRATED ------------------------------------------------------------------------------------------
    integrated_values: IntegratedValues = "llm_then_engineered"  # who may bind a '#' value the LLM was asked for
    # --- refinement feedback -----------------------------------------------------------------------------------
    refinement_feedback: RefinementFeedback = "all"  # which bases tell the LLM why a plan could not be refined
    culprit_hint: bool = True  # add "first move the objects that are in the way" to that feedback
    # --- POSES -----------------------------------------------------------------------------------------------
    placements_per_request: int = 5  # Blocked/Packing placements asked per sampler request (reference: 50)
    imaging_per_request: int = 5  # Rovers imaging configurations per request (reference: 3)
    communication_per_request: int = 5  # Rovers communication configurations per request (reference: 25)
    # --- ADAPTIVE and providers --------------------------------------------------------------------------------
    adaptive_balance: Balance = "work_units"  # search/sample balance: deterministic work units or wall-clock time
    quota_error: QuotaError = "error"  # outcome of a provider quota (429) error that outlasted the retries
    # --- MODEL ------------------------------------------------------------------------------------------------
    model_invalid: ModelInvalid = "timeout"  # a run whose LLM never wrote a usable abstraction ends as ...
    model_conditional_effects: bool = True  # accept `when` effects in the LLM's domain (the paper: unsupported)
    model_action_notes: bool = True  # the MODEL prompt describes what each simulator action requires

    def __post_init__(self) -> None:
        hints = get_type_hints(type(self))
        for f in fields(self):
            _check(f.name, getattr(self, f.name), hints[f.name])
        for name in ("placements_per_request", "imaging_per_request", "communication_per_request"):
            if getattr(self, name) < 1:
                raise ConfigError(f"protocol.{name}: must be at least 1, got {getattr(self, name)}")
        if self.max_rounds < 0:
            raise ConfigError(f"protocol.max_rounds: must be 0 (until the deadline) or more, got {self.max_rounds}")

    def replace(self, **changes: Any) -> "ProtocolSettings":
        """A copy with `changes` applied (unknown names and bad values raise ConfigError)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ConfigError(f"protocol.{unknown[0]}: unknown protocol switch (known: {', '.join(names())})")
        return dataclasses.replace(self, **{k: coerce(k, v) for k, v in changes.items()})

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def is_token_limit(self, exc: BaseException) -> bool:
        """An emulated token limit, or (quota_error = token_limit, as the paper counted them) a provider's quota
        error that outlasted the retries."""
        if isinstance(exc, TokenLimitError):
            return True
        return isinstance(exc, ProviderError) and exc.kind == "rate_limit" and self.quota_error == "token_limit"

    def rounds_left(self, answers: int) -> bool:
        """True while a planning call may ask for another answer after `answers` answers."""
        return self.max_rounds == 0 or answers < self.max_rounds


def names() -> list[str]:
    return [f.name for f in fields(ProtocolSettings)]


def choices(name: str) -> tuple | None:
    """The allowed values of a Literal switch (None for bool/int switches)."""
    hint = get_type_hints(ProtocolSettings)[name]
    return get_args(hint) or None


def coerce(name: str, value: Any) -> Any:
    """A value given as text (`--set protocol.max_rounds=0`) turned into the switch's type."""
    hint = get_type_hints(ProtocolSettings).get(name)
    if hint is None:
        raise ConfigError(f"protocol.{name}: unknown protocol switch (known: {', '.join(names())})")
    if not isinstance(value, str) or get_args(hint):
        return value
    if hint is bool:
        low = value.strip().lower()
        if low in ("true", "1", "yes", "on"):
            return True
        if low in ("false", "0", "no", "off"):
            return False
        raise ConfigError(f"protocol.{name}: expected true or false, got {value!r}")
    if hint is int:
        try:
            return int(value.strip())
        except ValueError:
            raise ConfigError(f"protocol.{name}: expected an integer, got {value!r}") from None
    return value


def _check(name: str, value: Any, hint: Any) -> None:
    allowed = get_args(hint)
    if allowed:
        if value not in allowed:
            raise ConfigError(f"protocol.{name}: expected one of {', '.join(map(str, allowed))}, got {value!r}")
    elif hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"protocol.{name}: expected true or false, got {value!r}")
    elif hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"protocol.{name}: expected an integer, got {value!r}")


__all__ = ["ProtocolSettings", "choices", "coerce", "names"]
