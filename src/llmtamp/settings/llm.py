"""LLM settings: how a run's model is opened (cache, token protocol, retries) and how its components ask it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from llmtamp.settings.convert import require
from llmtamp.vocabulary import CacheMode, LlmClock, TokenProtocol


@dataclass(frozen=True)
class LlmSettings:
    # answers per planning call: the first plus three repairs; 0: until the deadline (paper). MODEL design: this
    # many refusals in a row end the run as gave_up
    max_rounds: int = 4
    # None: hosted models unbounded (as in the reference), in-process models local_max_output_tokens (their
    # calls cannot be interrupted at the time limit)
    max_output_tokens: int | None = None
    local_max_output_tokens: int = 512
    cache_mode: CacheMode = CacheMode.OFF  # record/replay cache (needs the run's cache_path)
    token_protocol: TokenProtocol = TokenProtocol.PAPER
    rate_limit_retries: int = 6  # retries of a provider rate-limit answer
    transient_retries: int = 3  # retries of a server or network failure
    retry_base_delay_s: float = 1.0  # exponential backoff: base * 2**attempt ...
    retry_max_delay_s: float = 60.0  # ... capped here
    # real: an answer takes the time it takes. virtual: a simulated (`sim:`) model's answer is not waited; its
    # drawn latency is added to the run's clock (time limit, deadlines, ADAPTIVE's balance, LLM time; engine time
    # still as measured), so a 300 s run of a model that "thinks" 250 s takes seconds. An LLM planner with any
    # other model under virtual is a ConfigError (a real model's time cannot be skipped); planners without an LLM
    # run on the wall clock whatever this says (the record's `clock` says which clock a run ran on)
    clock: LlmClock = LlmClock.REAL
    # a folder of prompt templates (NAME.txt, llm_planners/prompts/ lists them) replacing ours where it has one;
    # None: the package's own set
    prompts: str | None = None

    def __post_init__(self) -> None:
        require(self.max_rounds >= 0, "llm.max_rounds", "must be >= 0 (0: repair until the deadline)")
        require(self.max_output_tokens is None or self.max_output_tokens >= 1, "llm.max_output_tokens",
                "must be >= 1 or none")
        require(self.local_max_output_tokens >= 1, "llm.local_max_output_tokens", "must be >= 1")
        require(self.rate_limit_retries >= 0, "llm.rate_limit_retries", "must be >= 0")
        require(self.transient_retries >= 0, "llm.transient_retries", "must be >= 0")
        require(self.retry_base_delay_s >= 0, "llm.retry_base_delay_s", "must be >= 0")
        require(self.retry_max_delay_s >= self.retry_base_delay_s, "llm.retry_max_delay_s",
                "must be >= llm.retry_base_delay_s")
        require(self.prompts is None or Path(self.prompts).is_dir(), "llm.prompts",
                f"must be a folder of prompt templates ({self.prompts!r} is not one)")

    def output_tokens_for(self, provider: str) -> int | None:
        """The output-token bound of a call on `provider` (see max_output_tokens)."""
        if self.max_output_tokens is not None:
            return self.max_output_tokens
        return self.local_max_output_tokens if provider == "local" else None
