"""One exception hierarchy for the whole project, so callers can catch by kind."""

from __future__ import annotations

import difflib
from typing import Iterable


class LlmTampError(Exception):
    """Base of every error llmtamp raises on purpose."""


class ParseError(LlmTampError):
    """Malformed PDDL, stream file, config or answer; carries a file:line:col location."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None, col: int | None = None):
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        super().__init__(self.located())

    def located(self) -> str:
        where = ":".join(str(p) for p in (self.file or "<string>", self.line, self.col) if p is not None)
        return f"{where}: {self.message}" if self.line is not None else f"{self.file or '<string>'}: {self.message}"


class ValidationError(LlmTampError):
    """A model that parsed but breaks a semantic rule (undeclared predicate, bad stream signature, ...)."""


class PlanningError(LlmTampError):
    """A planner or algorithm could not run (not: could not find a plan)."""


class ConfigError(LlmTampError):
    """A bad sweep spec, option or CLI argument; names the offending key or value."""


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """" (did you mean X?)" for the choice closest to a mistyped `word` (difflib), or "" when none is close:
    the tail of a ConfigError that names one bad key or name out of many."""
    close = difflib.get_close_matches(word.strip().lower(), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


class StoreError(LlmTampError):
    """A results store that cannot be read or written (corrupt, full disk, read-only medium); names the file."""


class RunEndingError(LlmTampError):
    """An error that ends the whole run wherever it is raised (the engine never treats it as a failed stream
    call); the run lifecycle turns it into the record's outcome (outcomes.ended_by)."""


class ProviderError(RunEndingError):
    """A classified LLM provider failure (rate_limit, server, network, timeout, auth, bad_response, ...)."""

    def __init__(self, kind: str, message: str, status: int | None = None):
        self.kind = kind
        self.status = status
        super().__init__(f"{kind}: {message}")


class GaveUpError(RunEndingError):
    """An LLM component declined the task for good (MODEL: `llm.max_rounds` refusals in a row): the run ends as
    gave_up, with this message as its error."""


class TokenLimitError(RunEndingError):
    """An emulated provider token limit was hit under the paper protocol: the run ends as token_limit."""
