"""The simulator's error model, read from the model name, and its per-request random stream.

A simulated model is named `sim:` plus comma-separated `key=value` settings (or `sim:ideal` for none), or
`sim:NAME[@DOMAIN[/PLANNER]]` for a model calibrated from a real one's answers (calibration.py, e.g.
`sim:gemini-2.5-flash`), whose rates are the table's per component, mode and domain:

- `p_invalid`: an answer's plan uses an action instance that is not in the list;
- `p_precondition`: the plan breaks a precondition (a step is dropped where that breaks the next one);
- `p_refuse`: the answer refuses (no plan / `none` / `--Cannot--:`);
- `p_format`: the answer is malformed (unreadable plan lines or numbers, a missing section);
- `p_goal`: the plan stops short of the goal (its last step is dropped);
- `p_omit_values`: an INTEGRATED answer gives its plan without a values section (the reference's reader left
  such values to the engineered sampler);
- `p_conflict`: an INTEGRATED answer's placements pass every local check but cannot be refined together: one
  block's value is another block's (both on one surface), or the spot where another block stands while it is
  placed (the reference's accepted answers did this, `calibration.py`); drawn only for answers that give values;
- `p_collide`: a proposed continuous value collides (a placement on another block's spot or over an edge,
  a rover position inside an obstacle);
- `latency`: seconds each answer takes (a real wait on the server), THINKING answers take `thinking_latency`
  times as long;
- `thinking_factor`: THINKING multiplies every probability by this (default 0.5: fewer errors);
- `thinking_tokens`: reasoning tokens a THINKING answer writes per answer line (default 40).

Every value must be a finite number within its bounds (`BOUNDS`; probabilities in [0, 1], `latency` at most
3600 s, `thinking_latency` and `thinking_factor` at most 100, `thinking_tokens` a whole number at most
10,000), and each key may appear once: anything else is a ConfigError naming the key.

Each answer draws its random numbers from a generator seeded by SHA-256 of (the request's seed, the model
name, the whole conversation, and the request's repeat: how often the run asked that same request before, which
the client sends as `sim_repeat`), so the same run seed replays the same answers exactly whatever else runs
beside it, a repaired conversation (different history) draws fresh numbers, and so does a request asked again
(a refused prompt is not refused forever). A first ask (repeat 0) draws as before repeats counted.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, fields, replace
from typing import Any, TypeGuard

from llmtamp.errors import ConfigError
from llmtamp.sim import calibration
from llmtamp.sim.calibration import CALIBRATIONS
from llmtamp.sim.seeding import keyed_random

PROBABILITIES = ("p_invalid", "p_precondition", "p_refuse", "p_format", "p_collide", "p_goal", "p_omit_values",
                 "p_conflict")
PREFIX = "sim:"
# (low, high) of each non-probability setting: an answer must stay computable and its wait sleepable
BOUNDS = {"latency": (0.0, 3600.0), "thinking_factor": (0.0, 100.0), "thinking_latency": (0.0, 100.0),
          "thinking_tokens": (0, 10_000)}


@dataclass(frozen=True)
class ErrorModel:
    p_invalid: float = 0.0
    p_precondition: float = 0.0
    p_refuse: float = 0.0
    p_format: float = 0.0
    p_collide: float = 0.0
    p_goal: float = 0.0
    p_omit_values: float = 0.0
    p_conflict: float = 0.0
    latency: float = 0.0
    thinking_factor: float = 0.5
    thinking_latency: float = 2.0
    thinking_tokens: int = 40
    calibration: str = ""  # `NAME@DOMAIN` of a calibrated model: `calibration.calibrated` fills the rates per answer

    @classmethod
    def parse(cls, name: str) -> "ErrorModel":
        """`sim:p_invalid=0.1,latency=0.5` (or the part after `sim:`) -> ErrorModel; ConfigError naming the bad key."""
        body = name[len(PREFIX):] if name.startswith(PREFIX) else name
        body = body.strip()
        if body in ("", "ideal"):
            return cls()
        if "=" not in body and "," not in body and calibration.parse_name(body) is not None:
            try:
                calibration.check(body)
            except ConfigError as exc:
                raise ConfigError(f"simulated model {name!r}: {exc}") from None
            return cls(calibration=body)
        known = {f.name: f.type for f in fields(cls) if f.name != "calibration"}
        values: dict[str, Any] = {}  # keyword arguments: thinking_tokens an int, the rest floats
        for item in body.split(","):
            key, sep, raw = item.partition("=")
            key = key.strip()
            if not sep or key not in known:
                raise ConfigError(
                    f"simulated model {name!r}: {item.strip()!r} is not KEY=VALUE with KEY one of {', '.join(known)}"
                    f" (or the whole name a calibration NAME[@DOMAIN[/PLANNER]], NAME one of {', '.join(CALIBRATIONS)})"
                )
            if key in values:
                raise ConfigError(f"simulated model {name!r}: {key} is given twice")
            values[key] = _value(name, key, raw)
        return cls(**values)

    def rates(self, mode: str) -> dict[str, float]:
        """The probabilities for one answer mode (THINKING scaled by thinking_factor)."""
        scale = self.thinking_factor if mode == "thinking" else 1.0
        return {p: min(1.0, getattr(self, p) * scale) for p in PROBABILITIES}

    def delay(self, mode: str) -> float:
        return self.latency * (self.thinking_latency if mode == "thinking" else 1.0)


def _value(name: str, key: str, raw: str) -> float | int:
    """One setting's value, checked: finite and within [0, 1] (probabilities) or its BOUNDS."""
    whole = key == "thinking_tokens"
    try:
        value: float | int = int(raw) if whole else float(raw)
    except ValueError:
        kind = "a whole number" if whole else "a number"
        raise ConfigError(f"simulated model {name!r}: {key}={raw.strip()!r} is not {kind}") from None
    low, high = (0.0, 1.0) if key in PROBABILITIES else BOUNDS.get(key, (0.0, math.inf))
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(f"simulated model {name!r}: {key} must be a finite number in [{low:g}, {high:g}], not {raw.strip()}")
    return value


def is_sim(model: object) -> TypeGuard[str]:
    return isinstance(model, str) and model.startswith(PREFIX)


def request_rng(seed: int | None, model: str, messages: list[dict], repeat: int = 0) -> random.Random:
    """The random stream of one answer: a pure function of seed, model name, conversation and repeat."""
    return keyed_random([seed, model, messages] + ([repeat] if repeat else []))


def bind(model: str, domain: str, base: str | None = None, planner: str | None = None) -> str:
    """`sim:NAME` -> `sim:NAME@DOMAIN/PLANNER` for a run of `planner` (of `base`) on `domain`: the base picks the
    refusal rate (calibration.py `_refusal`), the whole planner name the run's latency level (`run_level`); any
    other model name unchanged."""
    if not model.startswith(PREFIX):
        return model
    parsed = calibration.parse_name(model[len(PREFIX):])
    if parsed is None or parsed.domain is not None:
        return model
    calibration.table_domain(parsed.calibration, domain)  # a domain the calibration cannot answer fails before the run starts
    if base not in ("adaptive", "bilevel"):
        return f"{PREFIX}{parsed.calibration}@{domain}"
    tail = planner if planner and planner.startswith(f"{base}-") else base
    return f"{PREFIX}{parsed.calibration}@{domain}/{tail}"


def calibrated(em: ErrorModel, component: str, mode: str) -> ErrorModel:
    """`em` with the cell's rates when it names a calibration (else `em` itself); the rates are the mode's own,
    so THINKING does not scale them again, and the latency is the run's level (`calibration.draw`), not fixed."""
    if not em.calibration:
        return em
    c = calibration.resolve(em.calibration, component, mode)
    rates: dict[str, Any] = dict(c.rates) if c else {p: 0.0 for p in PROBABILITIES}
    return replace(em, **rates, thinking_factor=1.0, latency=0.0)
