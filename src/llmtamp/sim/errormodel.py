"""The simulator's error model, read from the model name, and its per-request random stream.

A simulated model is named `sim:` plus comma-separated `key=value` settings (or `sim:ideal` for none):

- `p_invalid`: an answer's plan uses an action instance that is not in the list;
- `p_precondition`: the plan breaks a precondition (a step is dropped where that breaks the next one);
- `p_refuse`: the answer refuses (no plan / `none` / `--Cannot--:`);
- `p_format`: the answer is malformed (unreadable plan lines or numbers, a missing section);
- `p_goal`: the plan stops short of the goal (its last step is dropped);
- `p_omit_values`: an INTEGRATED answer gives its plan without a values section (the reference's reader left
  such values to the engineered sampler);
- `p_collide`: a proposed continuous value collides (a placement on another block's spot or over an edge,
  a rover position inside an obstacle);
- `latency`: seconds each answer takes (a real wait on the server), THINKING answers take `thinking_latency`
  times as long;
- `thinking_factor`: THINKING multiplies every probability by this (default 0.5: fewer errors);
- `thinking_tokens`: reasoning tokens a THINKING answer writes per answer line (default 40).

Each answer draws its random numbers from a generator seeded by SHA-256 of (the request's seed, the model
name, the whole conversation), so the same run seed replays the same answers exactly whatever else runs
beside it, and a repaired conversation (different history) draws fresh numbers.
"""

from __future__ import annotations

import hashlib
import json
import random
from dataclasses import dataclass, fields
from typing import Any, TypeGuard

from llmtamp.errors import ConfigError

PROBABILITIES = ("p_invalid", "p_precondition", "p_refuse", "p_format", "p_collide", "p_goal", "p_omit_values")
PREFIX = "sim:"


@dataclass(frozen=True)
class ErrorModel:
    p_invalid: float = 0.0
    p_precondition: float = 0.0
    p_refuse: float = 0.0
    p_format: float = 0.0
    p_collide: float = 0.0
    p_goal: float = 0.0
    p_omit_values: float = 0.0
    latency: float = 0.0
    thinking_factor: float = 0.5
    thinking_latency: float = 2.0
    thinking_tokens: int = 40

    @classmethod
    def parse(cls, name: str) -> "ErrorModel":
        """`sim:p_invalid=0.1,latency=0.5` (or the part after `sim:`) -> ErrorModel; ConfigError naming the bad key."""
        body = name[len(PREFIX):] if name.startswith(PREFIX) else name
        body = body.strip()
        if body in ("", "ideal"):
            return cls()
        known = {f.name: f.type for f in fields(cls)}
        values: dict[str, Any] = {}  # keyword arguments: thinking_tokens an int, the rest floats
        for item in body.split(","):
            key, sep, raw = item.partition("=")
            key = key.strip()
            if not sep or key not in known:
                raise ConfigError(
                    f"simulated model {name!r}: {item.strip()!r} is not KEY=VALUE with KEY one of {', '.join(known)}"
                )
            try:
                value = int(raw) if key == "thinking_tokens" else float(raw)
            except ValueError:
                raise ConfigError(f"simulated model {name!r}: {key}={raw.strip()!r} is not a number") from None
            if key in PROBABILITIES and not 0.0 <= value <= 1.0:
                raise ConfigError(f"simulated model {name!r}: {key} must lie in [0, 1], not {value}")
            if value < 0:
                raise ConfigError(f"simulated model {name!r}: {key} must not be negative")
            values[key] = value
        return cls(**values)

    def rates(self, mode: str) -> dict[str, float]:
        """The probabilities for one answer mode (THINKING scaled by thinking_factor)."""
        scale = self.thinking_factor if mode == "thinking" else 1.0
        return {p: min(1.0, getattr(self, p) * scale) for p in PROBABILITIES}

    def delay(self, mode: str) -> float:
        return self.latency * (self.thinking_latency if mode == "thinking" else 1.0)


def is_sim(model: object) -> TypeGuard[str]:
    return isinstance(model, str) and model.startswith(PREFIX)


def request_rng(seed: int | None, model: str, messages: list[dict]) -> random.Random:
    """The random stream of one answer: a pure function of seed, model name and conversation."""
    body = json.dumps([seed, model, messages], sort_keys=True, ensure_ascii=False)
    return random.Random(int.from_bytes(hashlib.sha256(body.encode("utf-8")).digest()[:8], "big"))
