"""Value types shared by every backend: usage, replies, chat options and the canonical request.

The canonical request is what the record/replay cache hashes, so it holds everything that can change
an answer (provider, model, mode, generation settings, seed, full message list) and nothing that
cannot (endpoint address, API key, timeouts).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from llmtamp.vocabulary import Mode, Role, names

if TYPE_CHECKING:
    from llmtamp.llm.accounting import TokenLedger

MODES = names(Mode)
ROLES = names(Role)


@dataclass(frozen=True)
class Usage:
    """Tokens of one call, split the way the paper counts them (thinking apart from output)."""

    input: int = 0
    thinking: int = 0
    output: int = 0

    def __add__(self, other: "Usage") -> "Usage":
        return Usage(self.input + other.input, self.thinking + other.thinking, self.output + other.output)

    @property
    def total(self) -> int:
        return self.input + self.thinking + self.output

    def to_dict(self) -> dict[str, int]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Usage":
        return cls(int(data.get("input", 0)), int(data.get("thinking", 0)), int(data.get("output", 0)))


@dataclass(frozen=True)
class Completion:
    """What a backend returns for one request, before the engine adds timing and cache facts."""

    text: str
    thoughts: str = ""
    usage: Usage = field(default_factory=Usage)
    finish_reason: str = "stop"
    response_id: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "thoughts": self.thoughts,
            "usage": self.usage.to_dict(),
            "finish_reason": self.finish_reason,
            "response_id": self.response_id,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Completion":
        return cls(
            text=data["text"],
            thoughts=data.get("thoughts", ""),
            usage=Usage.from_dict(data.get("usage", {})),
            finish_reason=data.get("finish_reason", "stop"),
            response_id=data.get("response_id", ""),
        )


@dataclass(frozen=True)
class Reply:
    """One answer as a planner sees it; latency_s and usage are the original ones even when replayed."""

    text: str
    thoughts: str
    usage: Usage
    latency_s: float
    finish_reason: str
    response_id: str
    cached: bool = False
    quota_wait_s: float = 0.0
    attempts: int = 1


@dataclass(frozen=True)
class ChatOptions:
    """Per-chat generation options (DESIGN: mode, seed, max output tokens, JSON schema or grammar)."""

    mode: str = "direct"
    seed: int | None = None
    max_output_tokens: int | None = None
    json_schema: dict[str, Any] | None = None
    grammar: str | None = None
    role: str = "pddl"


@dataclass(frozen=True)
class Request:
    """A fully specified call: the backend's settings plus the whole conversation so far."""

    provider: str
    model: str
    mode: str
    settings: dict[str, Any]
    seed: int | None
    system: str
    messages: tuple[tuple[str, str], ...]  # (role, content) with role "user" | "assistant"
    # how many times the run asked this same request before (EngineModel numbers them): a simulated model's answer
    # draws on it, and the cache keeps one answer per repeat; 0 leaves the key as it was before repeats counted
    repeat: int = 0

    def canonical(self) -> str:
        body: dict[str, Any] = {
            "provider": self.provider,
            "model": self.model,
            "mode": self.mode,
            "settings": self.settings,
            "seed": self.seed,
            "system": self.system,
            "messages": [{"role": r, "content": c} for r, c in self.messages],
        }
        if self.repeat:
            body["repeat"] = self.repeat
        return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)

    def key(self) -> str:
        return hashlib.sha256(self.canonical().encode("utf-8")).hexdigest()

    def text_chars(self) -> int:
        return len(self.system) + sum(len(c) for _, c in self.messages)


def estimate_tokens(text_chars: int) -> int:
    """Rough token count (4 characters a token) used where no tokenizer is at hand: rate-limit
    reservations before a call and the scripted backend's usage."""
    return (text_chars + 3) // 4


@runtime_checkable
class Chat(Protocol):
    """One conversation: a system prompt, then user turns answered in order."""

    def send(self, user_text: str) -> Reply: ...

    def transcript(self) -> dict[str, Any]: ...

    def save(self, directory: str | Path, name: str) -> tuple[Path, Path]: ...


@runtime_checkable
class ChatModel(Protocol):
    """A model behind one provider; every chat it starts shares its ledger, cache and limits.

    `deadline` (timebase.monotonic(), None: none) is the run's end: in-process models stop generating there,
    hosted ones ignore it (their requests have timeouts). `clock` is the run's llm.clock ("virtual": a simulated
    model's latency is added to the time base, not waited). `close()` releases connections or the loaded model.
    """

    spec: str
    provider: str
    ledger: "TokenLedger"
    deadline: float | None
    clock: str
    transcript_dir: Path | None  # where chats rewrite their transcripts after each message (None: nowhere)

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
    ) -> Chat: ...

    def save_transcripts(self, directory: str | Path) -> list[Path]: ...

    def close(self) -> None: ...
