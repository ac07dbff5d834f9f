"""Emulated provider limits: paper protocol ends the run, patient protocol reports a quota wait."""

from __future__ import annotations

import pytest

from llmtamp.errors import ConfigError, TokenLimitError
from llmtamp.llm import ProviderLimits, ScriptedModel
from llmtamp.llm.limits import TokenWindow


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


WORDS = "x" * 400  # 100 estimated input tokens per call (plus the system prompt)


def _model(protocol, clock, **limits):
    return ScriptedModel(lambda r, s, m: "ok", limits=ProviderLimits(**limits), protocol=protocol, clock=clock)


def test_paper_protocol_ends_at_the_call_that_overruns_the_minute():
    clock = Clock()
    model = _model("paper", clock, input_tokens_per_minute=250)
    a, b = model.start_chat(""), model.start_chat("")
    a.send(WORDS)
    clock.t += 10
    b.send(WORDS)
    clock.t += 10
    with pytest.raises(TokenLimitError):
        a.send(WORDS)  # 100 + 100 + (100 + history) within 60 s
    assert model.ledger.llm_calls == 2
    clock.t += 61
    assert b.send(WORDS).text == "ok"  # the window has drained


def test_patient_protocol_waits_on_the_emulated_clock():
    clock = Clock()
    model = _model("patient", clock, input_tokens_per_minute=250)
    chat = model.start_chat("")
    chat.send(WORDS)  # at t=1000
    clock.t += 20
    chat.send("y" * 200)  # 50 + 101 history: 151 + 100 = 251 > 250 -> waits for the first to leave
    reply_wait = model.ledger.quota_wait_s
    assert reply_wait == pytest.approx(40.0)
    assert chat.transcript()["turns"][1]["quota_wait_s"] == pytest.approx(40.0)
    assert model.ledger.llm_calls == 2


def test_per_prompt_limit_applies_in_both_protocols():
    for protocol in ("paper", "patient"):
        model = _model(protocol, Clock(), input_tokens_per_prompt=150)
        chat = model.start_chat("")
        chat.send(WORDS)
        with pytest.raises(TokenLimitError):
            chat.send(WORDS)  # history makes the second prompt 200+ tokens
        assert "error" in chat.transcript()["turns"][-1]


def test_a_prompt_larger_than_the_minute_never_fits():
    with pytest.raises(TokenLimitError):
        _model("patient", Clock(), input_tokens_per_minute=50).start_chat("").send(WORDS)


def test_paper_defaults():
    assert ProviderLimits.for_model("gemini", "gemini-2.5-flash").input_tokens_per_minute == 1_000_000
    assert ProviderLimits.for_model("gemini", "gemini-3-flash-preview").input_tokens_per_minute == 1_000_000
    assert ProviderLimits.for_model("openai", "gpt-5-mini").input_tokens_per_prompt == 272_000
    assert ProviderLimits.for_model("local", "smollm2-135m").unlimited()
    with pytest.raises(ConfigError):
        TokenWindow(ProviderLimits(), "eager")


def test_replay_advances_the_emulated_clock_by_recorded_latency(tmp_path):
    window = TokenWindow(ProviderLimits(input_tokens_per_minute=100), "paper", clock=lambda: 0.0)
    window.admit(60, window.now())
    window.advance(61.0)  # a cached reply that took 61 s when recorded
    assert window.admit(60, window.now()) == 0.0
