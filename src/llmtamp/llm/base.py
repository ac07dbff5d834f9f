"""The engine every backend shares: chats, caching, emulated limits, retries, accounting, transcripts.

A backend subclasses `EngineModel` and supplies two things: `settings(options)`, the provider-level
generation settings a chat's options map to (they become part of the cache key), and
`complete(request)`, one attempt at answering a full request. Everything else (history, record/
replay, token limits, the shared rate limiter, retries, the ledger, transcripts, secret scrubbing)
happens here, identically for all providers.
"""

from __future__ import annotations

import abc
import dataclasses
import logging
import re
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any, Callable, Protocol

from llmtamp import timebase
from llmtamp.errors import ConfigError, ProviderError, TokenLimitError
from llmtamp.llm.accounting import TokenLedger
from llmtamp.llm.cache import ResponseCache
from llmtamp.llm.limits import ProviderLimits, TokenWindow
from llmtamp.llm.retry import RetryOutcome, RetryPolicy, TransientError
from llmtamp.llm.secrets import install_log_filter, redact
from llmtamp.llm.transcripts import save_transcript
from llmtamp.llm.types import MODES, ROLES, ChatOptions, Completion, Reply, Request, estimate_tokens

log = logging.getLogger(__name__)

_THINK = re.compile(r"^\s*<think>(.*?)</think>\s*", re.DOTALL)


def split_thoughts(text: str) -> tuple[str, str]:
    """(thoughts, answer) for models that inline their reasoning as a leading <think>...</think>."""
    m = _THINK.match(text)
    if not m:
        return "", text
    return m.group(1).strip(), text[m.end():]


class RateLimiter(Protocol):
    """What the engine needs from a shared limiter (see llmtamp.llm.ratelimit.SharedTokenBucket)."""

    def acquire(self, tokens: int, timeout_s: float | None = None) -> float: ...

    def settle(self, delta_tokens: int) -> None: ...


class EngineModel(abc.ABC):
    """Base of all backends; implements the ChatModel protocol (backends supply the two abstract hooks)."""

    provider = ""
    # The run's end on timebase.monotonic(), set by the run: no call starts after it, no retry waits past it,
    # HTTP timeouts are cut to the time left and in-process models stop evaluating at it. None: no deadline.
    deadline: float | None = None
    # The run's clock (llm.clock), set by the run: "virtual" only for a simulated model, whose backend then adds
    # each answer's drawn latency to the time base instead of waiting it (timebase.py); a replayed answer adds
    # its recorded latency the same way.
    clock: str = "real"
    # Where every chat rewrites its transcript after each message (set by the run), so a killed run keeps them.
    transcript_dir: Path | None = None

    def __init__(
        self,
        model: str,
        *,
        cache: ResponseCache | None = None,
        limits: ProviderLimits | None = None,
        protocol: str = "paper",
        rate_limiter: RateLimiter | None = None,
        ledger: TokenLedger | None = None,
        retry: RetryPolicy | None = None,
        clock: Callable[[], float] = timebase.monotonic,
    ):
        self.model = model
        self.spec = f"{self.provider}:{model}"
        self.cache = cache
        self.limits = limits if limits is not None else ProviderLimits.for_model(self.provider, model)
        self.window = TokenWindow(self.limits, protocol, clock)
        self.rate_limiter = rate_limiter
        self.ledger = ledger if ledger is not None else TokenLedger()
        self.retry = retry if retry is not None else RetryPolicy()
        self.chats: list[EngineChat] = []
        self._asked: Counter[str] = Counter()  # request key -> how often it was asked (Request.repeat)
        self._asked_lock = threading.Lock()
        install_log_filter()

    # --- backend hooks -------------------------------------------------------------------------
    @abc.abstractmethod
    def settings(self, options: ChatOptions) -> dict[str, Any]:
        """Provider-level generation settings for a chat's options (part of the cache key)."""

    @abc.abstractmethod
    def complete(self, request: Request) -> Completion:
        """One attempt; raise TransientError to be retried, ProviderError/TokenLimitError to stop."""

    # --- ChatModel protocol --------------------------------------------------------------------
    def start_chat(
        self,
        system: str,
        *,
        mode: str = "direct",
        seed: int | None = None,
        max_output_tokens: int | None = None,
        json_schema: dict[str, Any] | None = None,
        grammar: str | None = None,
        role: str = "pddl",
    ) -> "EngineChat":
        if not isinstance(system, str):
            raise ConfigError("system prompt must be a string")
        if mode not in MODES:
            raise ConfigError(f"mode must be one of {MODES}, not {mode!r}")
        if role not in ROLES:
            raise ConfigError(f"role must be one of {ROLES}, not {role!r}")
        if json_schema is not None and grammar is not None:
            raise ConfigError("give a JSON schema or a grammar, not both")
        if max_output_tokens is not None and max_output_tokens < 1:
            raise ConfigError(f"max_output_tokens must be positive, not {max_output_tokens}")
        options = ChatOptions(mode, seed, max_output_tokens, json_schema, grammar, role)
        chat = EngineChat(self, system, options, self.settings(options))
        self.chats.append(chat)
        return chat

    def save_transcripts(self, directory: str | Path) -> list[Path]:
        """Write every chat of this model as chat_<n>_<role>.json/.txt; returns the paths."""
        paths: list[Path] = []
        for chat in self.chats:
            paths.extend(chat.save(directory, chat.name()))
        return paths

    def close(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        """Release provider clients and loaded weights (the ledger and transcripts stay readable)."""

    # --- engine ---------------------------------------------------------------------------------
    def request_timeout(self, timeout_s: float) -> float:
        """A backend's per-request timeout cut to the run's time left; ProviderError `timeout` when none is left."""
        if self.deadline is None:
            return timeout_s
        left = self.deadline - timebase.monotonic()
        if left <= 0:
            raise ProviderError("timeout", "the run's time is up; no request sent")
        return min(timeout_s, left)

    def _attempt(self, request: Request) -> Completion:
        try:
            return self.complete(request)
        except TransientError:
            raise  # RetryPolicy redacts what it reports
        except ProviderError as exc:
            prefix = f"{exc.kind}: "
            text = str(exc)[len(prefix):] if str(exc).startswith(prefix) else str(exc)
            raise ProviderError(exc.kind, redact(text), exc.status) from None
        except TokenLimitError as exc:
            raise TokenLimitError(redact(str(exc))) from None
        except ConfigError as exc:
            raise ConfigError(redact(str(exc))) from None
        except Exception as exc:  # nothing a provider returns may crash a sweep
            raise ProviderError("unexpected", redact(f"{type(exc).__name__}: {exc}")) from None

    def _acquire(self, tokens: int) -> float:
        """Wait for the shared rate limiter, at most until the run's deadline."""
        left = None if self.deadline is None else max(0.0, self.deadline - timebase.monotonic())
        if self.rate_limiter is None:
            return 0.0
        try:
            return self.rate_limiter.acquire(tokens, timeout_s=left)
        except TimeoutError as exc:
            raise ProviderError("timeout", f"the run's time ran out waiting for the rate limit ({exc})") from None

    @property
    def simulated(self) -> bool:
        """A model of the simulated LLM (llmtamp.sim, behind the `openai:` backend): its answer is a pure function
        of the request, so a request asked again must say so (`_numbered`) to get a fresh draw."""
        return self.model.startswith("sim:")

    def _numbered(self, request: Request) -> Request:
        """`request` with its repeat: how many times this model asked the same request before (a sampler asking
        again, a planner re-asking a refused prompt; a call that failed counts too), so that a simulated model
        draws a fresh answer for each, the same ones on every replay of the run's seed, and a cache keeps each."""
        if not self.simulated:  # a real model answers afresh anyway, and an `auto` cache reuses its first answer
            return request
        key = request.key()
        with self._asked_lock:
            repeat = self._asked[key]
            self._asked[key] += 1
        return dataclasses.replace(request, repeat=repeat) if repeat else request

    def answer(self, request: Request, role: str) -> Reply:
        """Answer a request through the cache, limiter, retries and emulated limits; account it."""
        request = self._numbered(request)
        cache = self.cache if self.cache is not None and self.cache.mode != "off" else None
        hit = cache.get(request) if cache is not None else None
        if cache is not None and cache.mode == "replay" and hit is None:
            raise ProviderError("cache_miss", f"no recorded answer for request {request.key()[:16]} ({self.spec})")
        sent_at = self.window.now()
        start = time.perf_counter()
        quota_wait = 0.0
        attempts = 0
        if hit is not None:
            completion, latency, quota_wait = hit
            wall = time.perf_counter() - start
            if self.clock == "virtual":  # the run's time passes as it did when recorded (the window reads it too)
                timebase.advance(latency - wall)
                self.window.advance(quota_wait)
            else:
                self.window.advance(latency + quota_wait - wall)  # emulated time passes as it did when recorded
        else:
            self.request_timeout(0.0)  # raises once the run's time is up
            reserved = estimate_tokens(request.text_chars())
            if self.rate_limiter is not None:
                quota_wait += self._acquire(reserved)
            outcome = RetryOutcome()
            try:
                completion = self.retry.run(lambda: self._attempt(request), outcome, self.deadline)
            except BaseException:
                if self.rate_limiter is not None:
                    self.rate_limiter.settle(-reserved)
                self.ledger.add_quota_wait(quota_wait + outcome.quota_wait_s)
                raise
            attempts = outcome.attempts
            quota_wait += outcome.quota_wait_s
            wall = time.perf_counter() - start
            latency = outcome.latency_s
            if self.rate_limiter is not None:
                self.rate_limiter.settle(completion.usage.input - reserved)
            if cache is not None and cache.writes:
                cache.put(request, completion, latency, quota_wait)
        self.ledger.add_quota_wait(quota_wait)
        emulated_wait = self.window.admit(completion.usage.input, sent_at)  # may raise TokenLimitError
        self.ledger.add_quota_wait(emulated_wait)
        self.ledger.add(self.spec, role, completion.usage, latency, wall, hit is not None)
        return Reply(  # a key a server reflects never reaches planners, results or output (replays match: the cache is redacted)
            text=redact(completion.text),
            thoughts=redact(completion.thoughts),
            usage=completion.usage,
            latency_s=latency,
            finish_reason=completion.finish_reason,
            response_id=completion.response_id,
            cached=hit is not None,
            quota_wait_s=quota_wait + emulated_wait,
            attempts=attempts,
        )


class EngineChat:
    """A conversation with one model; keeps the history it resends and a transcript of every turn."""

    def __init__(self, model: EngineModel, system: str, options: ChatOptions, settings: dict[str, Any]):
        self.model = model
        self.system = system
        self.options = options
        self.settings = settings
        self.messages: tuple[tuple[str, str], ...] = ()
        self.turns: list[dict[str, Any]] = []

    def request(self, user_text: str) -> Request:
        return Request(
            provider=self.model.provider,
            model=self.model.model,
            mode=self.options.mode,
            settings=self.settings,
            seed=self.options.seed,
            system=self.system,
            messages=self.messages + (("user", user_text),),
        )

    def send(self, user_text: str) -> Reply:
        """Send one user turn; the answer joins the history only when the call succeeded."""
        if not isinstance(user_text, str):
            raise ConfigError("user text must be a string")
        request = self.request(user_text)
        turn: dict[str, Any] = {"user": user_text, "pending": True}  # on disk before the call: a kill keeps the prompt
        self.turns.append(turn)
        self._persist()
        try:
            reply = self.model.answer(request, self.options.role)
        except (ProviderError, TokenLimitError) as exc:
            self.turns[-1] = {"user": user_text, "error": redact(f"{type(exc).__name__}: {exc}")}
            self._persist()
            raise
        except BaseException:
            self.turns[-1] = {"user": user_text, "error": "interrupted"}
            self._persist()
            raise
        self.messages = request.messages + (("assistant", reply.text),)
        self.turns[-1] = (
            {
                "user": user_text,
                "text": reply.text,
                "thoughts": reply.thoughts,
                "usage": reply.usage.to_dict(),
                "latency_s": reply.latency_s,
                "finish_reason": reply.finish_reason,
                "response_id": reply.response_id,
                "cached": reply.cached,
                "quota_wait_s": reply.quota_wait_s,
                "attempts": reply.attempts,
            }
        )
        self._persist()
        return reply

    def name(self) -> str:
        """File name of this chat's transcript: chat_<n>_<role> (n: its place among the model's chats)."""
        return f"chat_{self.model.chats.index(self):03d}_{self.options.role}"

    def _persist(self) -> None:
        directory = self.model.transcript_dir
        if directory is None:
            return
        try:
            self.save(directory, self.name())
        except OSError as exc:  # evidence is a convenience; the run goes on
            log.warning("could not write the transcript of %s: %s", self.name(), exc)

    def transcript(self) -> dict[str, Any]:
        o = self.options
        return {
            "model": self.model.spec,
            "provider": self.model.provider,
            "mode": o.mode,
            "role": o.role,
            "seed": o.seed,
            "options": {"max_output_tokens": o.max_output_tokens, "json_schema": o.json_schema, "grammar": o.grammar},
            "settings": self.settings,
            "system": self.system,
            "turns": [dict(t) for t in self.turns],
        }

    def save(self, directory: str | Path, name: str) -> tuple[Path, Path]:
        """Write this chat as `<name>.json` and `<name>.txt` into `directory`."""
        return save_transcript(self.transcript(), directory, name)
