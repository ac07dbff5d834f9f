"""Every closed vocabulary of the project, defined once as a string enum.

The members are `str` subclasses, so they compare equal to (and serialise as) their plain names: records,
TOML files and CLI flags keep using strings, while code that builds or checks them uses the enum.
"""

from __future__ import annotations

from enum import StrEnum


class Base(StrEnum):
    """The PDDLStream algorithm under a planner."""

    ADAPTIVE = "adaptive"
    BILEVEL = "bilevel"
    FOCUSED = "focused"
    INCREMENTAL = "incremental"


class Component(StrEnum):
    """Which planner component an LLM replaces (NONE: an engineered planner)."""

    NONE = "none"
    PDDL = "pddl"
    POSES = "poses"
    PDDL_POSES = "pddl+poses"
    INTEGRATED = "integrated"
    MODEL = "model"


class Mode(StrEnum):
    """How an LLM is asked: DIRECT answers, or THINKING (reasoning tokens first)."""

    DIRECT = "direct"
    THINKING = "thinking"


class Role(StrEnum):
    """What an LLM call is for; tokens are counted per role in the run record."""

    PDDL = "pddl"
    SAMPLING = "sampling"
    INTEGRATED = "integrated"
    MODEL = "model"


class CacheMode(StrEnum):
    """LLM record/replay cache: off, record (write), replay (read only, miss = error), auto (read, then write)."""

    OFF = "off"
    RECORD = "record"
    REPLAY = "replay"
    AUTO = "auto"


class TokenProtocol(StrEnum):
    """What an emulated provider token limit does: PAPER ends the run as token_limit, PATIENT waits it out."""

    PAPER = "paper"
    PATIENT = "patient"


class LlmClock(StrEnum):
    """What a run's clock counts of an LLM answer: REAL, the time it took; VIRTUAL, the latency a simulated model
    drew, added without waiting it (llmtamp.timebase)."""

    REAL = "real"
    VIRTUAL = "virtual"


class Outcome(StrEnum):
    """How a run ended (DESIGN.md run record)."""

    SOLVED = "solved"
    TIMEOUT = "timeout"
    GAVE_UP = "gave_up"
    TOKEN_LIMIT = "token_limit"
    INVALID_PLAN = "invalid_plan"
    INVALID_ABSTRACTION = "invalid_abstraction"  # MODEL: no usable abstraction before the deadline (paper protocol)
    ERROR = "error"


def names(vocabulary: type[StrEnum]) -> tuple[str, ...]:
    """The plain names of a vocabulary, in declaration order (for messages and CLI choices)."""
    return tuple(member.value for member in vocabulary)
