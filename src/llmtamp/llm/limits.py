"""Emulated provider token limits, so a study follows the paper's protocol on any backend.

The paper ran Gemini under 1,000,000 input tokens per minute and GPT-5 mini under 272,000 input
tokens per prompt. `ProviderLimits.for_model` gives those defaults; any model can be given others.
A call is judged on the input tokens the provider reported for it (exact, and the same on replay):

* per prompt: more input tokens than allowed ends the run (TokenLimitError) in either protocol,
  since waiting cannot shrink a prompt;
* per minute: the call's tokens plus those of the calls sent in the preceding window must fit.
  Protocol "paper" raises TokenLimitError (the run ends as `token_limit`); protocol "patient" waits
  for the window to drain. The wait is emulated, not slept: it is added to the emulated clock and
  reported as quota wait, so it never eats into the run's time budget and replays stay fast.

Time for the window is the `Clock` (monotonic by default) plus an offset the engine moves forward
when a reply comes from the cache (by its original latency) and when a patient wait is emulated.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

from llmtamp.errors import ConfigError, TokenLimitError
from llmtamp.vocabulary import TokenProtocol, names

PROTOCOLS = names(TokenProtocol)


@dataclass(frozen=True)
class ProviderLimits:
    """Emulated limits of one model; None means unlimited."""

    input_tokens_per_minute: int | None = None
    input_tokens_per_prompt: int | None = None
    window_s: float = 60.0

    @classmethod
    def for_model(cls, provider: str, model: str) -> "ProviderLimits":
        """The paper's limits for its three models (and their families); none for anything else."""
        if provider == "gemini":
            return cls(input_tokens_per_minute=1_000_000)
        if provider == "openai" and model.startswith("gpt-5-mini"):
            return cls(input_tokens_per_prompt=272_000)
        return cls()

    def unlimited(self) -> bool:
        return self.input_tokens_per_minute is None and self.input_tokens_per_prompt is None


class TokenWindow:
    """Sliding-window accounting of input tokens on an emulated clock."""

    def __init__(self, limits: ProviderLimits, protocol: str = "paper", clock: Callable[[], float] = time.monotonic):
        if protocol not in PROTOCOLS:
            raise ConfigError(f"token protocol must be one of {PROTOCOLS}, not {protocol!r}")
        self.limits = limits
        self.protocol = protocol
        self._clock = clock
        self._offset = 0.0
        self._sent: deque[tuple[float, int]] = deque()
        self._lock = threading.Lock()

    def now(self) -> float:
        return self._clock() + self._offset

    def advance(self, seconds: float) -> None:
        """Move the emulated clock forward (cached replies stand for their original latency)."""
        with self._lock:
            self._offset += max(0.0, seconds)

    def _used(self, at: float) -> int:
        horizon = at - self.limits.window_s
        while self._sent and self._sent[0][0] <= horizon:
            self._sent.popleft()
        return sum(n for _, n in self._sent)

    def admit(self, input_tokens: int, sent_at: float) -> float:
        """Account a call sent at emulated time `sent_at`; returns the emulated quota wait (patient)
        or raises TokenLimitError (paper, or any protocol when no wait could make it fit)."""
        per_prompt = self.limits.input_tokens_per_prompt
        if per_prompt is not None and input_tokens > per_prompt:
            raise TokenLimitError(f"prompt of {input_tokens} input tokens exceeds the {per_prompt} per-prompt limit")
        per_minute = self.limits.input_tokens_per_minute
        if per_minute is None:
            return 0.0
        if input_tokens > per_minute:
            raise TokenLimitError(f"prompt of {input_tokens} input tokens exceeds the {per_minute} per-minute limit")
        with self._lock:
            return self._admit_per_minute(input_tokens, sent_at, per_minute)

    def _admit_per_minute(self, input_tokens: int, sent_at: float, per_minute: int) -> float:
        used = self._used(sent_at)
        wait = 0.0
        if used + input_tokens > per_minute:
            if self.protocol == "paper":
                raise TokenLimitError(
                    f"{used} + {input_tokens} input tokens within {self.limits.window_s:g}s exceed the {per_minute} per-minute limit"
                )
            # patient: the earliest time at which enough of the window has drained
            need = used + input_tokens - per_minute
            for t, n in self._sent:
                need -= n
                if need <= 0:
                    wait = t + self.limits.window_s - sent_at
                    break
            self._offset += wait
            self._used(sent_at + wait)
        self._sent.append((sent_at + wait, input_tokens))
        return wait
