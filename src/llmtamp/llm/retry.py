"""Retrying provider calls: 429 with exponential backoff and jitter that honours Retry-After; 5xx,
network, timeout and garbled answers a bounded number of times; then a classified ProviderError.

Backends turn SDK exceptions into `TransientError` (worth another try) or `ProviderError` (not);
the SDKs' own retry loops are switched off so every provider follows this one policy. A Retry-After
longer than `max_retry_after_s` (an infinite one included) is not waited for: the call fails at once,
classified; unreadable values (garbage, nan) fall back to backoff; with a run deadline no wait goes past it
(the call fails as `timeout`).
"""

from __future__ import annotations

import email.utils
import logging
import math
import random
import time
from dataclasses import dataclass, field
from typing import Callable, TypeVar

from llmtamp import timebase
from llmtamp.errors import ProviderError
from llmtamp.llm.secrets import redact

log = logging.getLogger(__name__)
T = TypeVar("T")


class TransientError(Exception):
    """A failure that another attempt may cure: kind is rate_limit, server, network, timeout or bad_response."""

    def __init__(self, kind: str, message: str, status: int | None = None, retry_after: float | None = None):
        self.kind = kind
        self.status = status
        self.retry_after = retry_after
        super().__init__(message)


def parse_retry_after(value: str | None, now: float | None = None, scale: float = 1.0) -> float | None:
    """Seconds to wait from a Retry-After header (delta-seconds or HTTP date, RFC 9110), or None for
    anything unreadable (garbage, nan). `scale` converts other units (retry-after-ms: 0.001). An infinite
    value is kept (`inf`): it is a request never to retry, which the retry cap refuses at once."""
    if not value:
        return None
    value = str(value).strip()
    try:
        seconds = float(value) * scale
    except ValueError:
        seconds = None
    if seconds is not None:
        return None if math.isnan(seconds) else max(0.0, seconds)
    if scale != 1.0:
        return None
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, OverflowError, IndexError):
        return None
    return max(0.0, when.timestamp() - (time.time() if now is None else now))


@dataclass
class RetryOutcome:
    attempts: int = 0
    call_s: float = 0.0  # time inside the attempts themselves
    quota_wait_s: float = 0.0  # backoff spent on rate limits (reported apart from LLM time)
    backoff_s: float = 0.0  # backoff spent on other transient failures (part of LLM time)

    @property
    def latency_s(self) -> float:
        """LLM time of the call: the attempts plus non-quota backoff."""
        return self.call_s + self.backoff_s


@dataclass
class RetryPolicy:
    """How often and how long to retry. `sleep` and `rng` are injectable so tests need not wait."""

    rate_limit_retries: int = 6
    transient_retries: int = 3
    base_delay_s: float = 1.0
    max_delay_s: float = 60.0
    # a server asking for a longer wait than this is not waited for: the call fails at once, classified
    max_retry_after_s: float = 300.0
    jitter: float = 0.25  # each delay is stretched by a random factor in [1, 1 + jitter]
    sleep: Callable[[float], None] = time.sleep
    rng: random.Random = field(default_factory=random.Random)

    def delay(self, attempt: int, retry_after: float | None) -> float:
        """Backoff before retry number `attempt` (0-based); never shorter than the server asked."""
        backoff = min(self.max_delay_s, self.base_delay_s * (2**attempt)) * (1.0 + self.jitter * self.rng.random())
        if retry_after is not None:
            return max(retry_after, min(backoff, retry_after * (1.0 + self.jitter)))
        return backoff

    def run(self, call: Callable[[], T], outcome: RetryOutcome, deadline: float | None = None) -> T:
        """Call until success or the budget for the failure's kind is spent; fills `outcome`.

        `deadline` (timebase.monotonic()) is the run's end: no wait goes past it; the call then fails as `timeout`.
        """
        rate_failures = other_failures = 0
        while True:
            outcome.attempts += 1
            failure: TransientError | None = None
            started = timebase.perf_counter()
            try:
                result = call()
            except TransientError as exc:
                failure = exc
            finally:
                outcome.call_s += timebase.perf_counter() - started
            if failure is None:
                return result
            limited = failure.kind == "rate_limit"
            tries = rate_failures if limited else other_failures
            budget = self.rate_limit_retries if limited else self.transient_retries
            if tries >= budget:
                raise ProviderError(
                    failure.kind, redact(f"{failure} (gave up after {outcome.attempts} attempts)"), failure.status
                ) from None
            if failure.retry_after is not None and failure.retry_after > self.max_retry_after_s:
                raise ProviderError(failure.kind, redact(
                    f"{failure} (the server asks to retry after {failure.retry_after:.0f} s, over the "
                    f"{self.max_retry_after_s:g} s cap)"), failure.status) from None
            wait = self.delay(tries, failure.retry_after)
            if deadline is not None and timebase.monotonic() + wait >= deadline:
                raise ProviderError("timeout", redact(
                    f"{failure} ({failure.kind}; no time left for a retry in {wait:.1f} s before the run's deadline)"),
                    failure.status) from None
            # info, not warning: a retry is the policy at work, and the call's outcome is reported once (a command's
            # one error line on stderr stays one line); -v shows each
            log.info("provider %s (attempt %d), retrying in %.2fs: %s", failure.kind, outcome.attempts, wait, redact(str(failure)))
            self.sleep(wait)
            if limited:
                rate_failures += 1
                outcome.quota_wait_s += wait
            else:
                other_failures += 1
                outcome.backoff_s += wait
