"""Every assignment of a run's outcome, in one place (DESIGN.md run record: solved, timeout, gave_up,
token_limit, invalid_plan, invalid_abstraction, error).

The run lifecycle (runs.py) classifies what the engine and the simulator returned and the typed exception
that ended a run; the harness (experiments/isolation.py) classifies what happened to the run process
(killed at the hard limit, died, could not start). Nothing else writes `RunRecord.outcome`.
"""

from __future__ import annotations

from typing import Any

from llmtamp.errors import GaveUpError, ProviderError, TokenLimitError
from llmtamp.records import RunRecord
from llmtamp.vocabulary import Outcome

MAX_ERROR_CHARS = 2000


def _set(record: RunRecord, outcome: Outcome, error: str = "") -> RunRecord:
    record.outcome = outcome.value
    record.error = error[:MAX_ERROR_CHARS]
    return record


def no_plan(record: RunRecord, reason: str) -> RunRecord:
    """The engine returned without a plan: its reason says whether the time ran out or it gave up."""
    return _set(record, Outcome.TIMEOUT if reason == "timeout" else Outcome.GAVE_UP)


def no_abstraction(record: RunRecord, as_timeout: bool) -> RunRecord:
    """MODEL: the LLM never wrote an abstraction the planner could use: invalid_abstraction, or timeout where
    `as_timeout` (protocol.model_invalid = timeout); the error says why either way."""
    return _set(record, Outcome.TIMEOUT if as_timeout else Outcome.INVALID_ABSTRACTION,
                "no usable abstraction before the deadline")


def replayed(record: RunRecord, valid: bool, message: str) -> RunRecord:
    """A plan replayed by the ground-truth simulator: solved only if the replay passed."""
    return _set(record, Outcome.SOLVED, "") if valid else _set(record, Outcome.INVALID_PLAN, message)


def ended_by(record: RunRecord, exc: BaseException, out_of_time: bool, quota_is_token_limit: bool = False) -> RunRecord:
    """A typed exception ended the run. A provider call cut off by the run's own deadline is a timeout;
    an emulated token limit is token_limit, and so is a provider quota error that outlasted the retries when
    `quota_is_token_limit` (protocol.quota_error = token_limit, as the paper counted them); anything else an
    error naming the exception. An LLM component that declined the task (GaveUpError) is gave_up."""
    if isinstance(exc, GaveUpError):
        return _set(record, Outcome.GAVE_UP, str(exc))
    if isinstance(exc, TokenLimitError):
        return _set(record, Outcome.TOKEN_LIMIT, str(exc))
    if isinstance(exc, ProviderError) and exc.kind == "rate_limit" and quota_is_token_limit:
        return _set(record, Outcome.TOKEN_LIMIT, f"ProviderError: {exc}")
    if isinstance(exc, ProviderError) and exc.kind == "timeout" and out_of_time:
        return _set(record, Outcome.TIMEOUT, f"ProviderError: {exc}")
    return _set(record, Outcome.ERROR, f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__)


def within_limit(record: RunRecord, time_limit_s: float) -> RunRecord:
    """A plan found after the time limit (inside the harness's grace, or in an unsupervised run) is a timeout."""
    if record.outcome == Outcome.SOLVED and record.run_time_s > time_limit_s:
        _set(record, Outcome.TIMEOUT, f"solved after the time limit ({record.run_time_s:.2f} s > {time_limit_s:g} s)")
    if record.outcome == Outcome.ERROR and not record.error:
        record.error = "unknown error"
    return record


def killed(record: RunRecord, elapsed_s: float, time_limit_s: float, grace_s: float) -> RunRecord:
    """The harness killed the run process at its hard limit (the record holds its last heartbeat's counters)."""
    record.run_time_s = elapsed_s
    return _set(record, Outcome.TIMEOUT,
                f"hard limit: killed after {elapsed_s:.2f} s (limit {time_limit_s:g} s + grace {grace_s:g} s)")


def failed(message: str, record: RunRecord | None = None, **fields: Any) -> RunRecord:
    """The run process died, raised, or could not start: an error with `message` (fields: e.g. run_time_s)."""
    record = record or RunRecord()
    for name, value in fields.items():
        setattr(record, name, value)
    return _set(record, Outcome.ERROR, message)
