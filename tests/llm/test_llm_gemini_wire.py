"""The real google-genai SDK against the fake server: thinking settings, thoughts, errors, retries."""

from __future__ import annotations

import pytest

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.llm import open_model
from llmtamp.llm.gemini_chat import thinking_settings


def _camel(config: dict) -> dict:
    """Proto JSON accepts snake_case and lowerCamelCase field names; compare in one spelling."""
    return {"".join(w.capitalize() if i else w for i, w in enumerate(k.split("_"))): v for k, v in config.items()}


def _model(fake, retry, spec="gemini:gemini-2.5-flash", **kw):
    return open_model(spec, base_url=fake.url, retry=retry, **kw)


def test_direct_mode_budget_zero_and_history(fake_provider, keys, no_wait_retry):
    chat = _model(fake_provider, no_wait_retry).start_chat("Be brief.", mode="direct", seed=3, max_output_tokens=40)
    first = chat.send("one two")
    second = chat.send("three")
    assert (first.text, first.thoughts, first.finish_reason) == ("echo: one two", "", "stop")
    assert first.usage.input == 4 and first.usage.output == 3 and first.response_id.startswith("gem-")
    req = fake_provider.requests[1]
    assert req["path"].endswith("/models/gemini-2.5-flash:generateContent")
    body = req["body"]
    assert [c["role"] for c in body["contents"]] == ["user", "model", "user"]
    assert body["systemInstruction"]["parts"][0]["text"] == "Be brief."
    gen = body["generationConfig"]
    assert _camel(gen["thinkingConfig"]) == {"thinkingBudget": 0, "includeThoughts": False}
    assert gen["seed"] == 3 and gen["maxOutputTokens"] == 40
    assert second.text == "echo: three"


def test_thinking_mode_keeps_thoughts_apart(fake_provider, keys, no_wait_retry):
    model = _model(fake_provider, no_wait_retry)
    reply = model.start_chat("s", mode="thinking", role="integrated").send("solve")
    gen = fake_provider.requests[0]["body"]["generationConfig"]
    assert _camel(gen["thinkingConfig"]) == {"includeThoughts": True}
    assert reply.thoughts == "I considered the question." and reply.text == "echo: solve"
    assert reply.usage.thinking == 4
    assert model.ledger.counters()["tokens_integrated_thinking"] == 4


def test_gemini_3_uses_thinking_levels(fake_provider, keys, no_wait_retry):
    model = _model(fake_provider, no_wait_retry, spec="gemini:gemini-3-flash-preview")
    model.start_chat("s", mode="direct").send("a")
    model.start_chat("s", mode="thinking").send("b")
    levels = [_camel(r["body"]["generationConfig"]["thinkingConfig"]) for r in fake_provider.requests]
    assert levels[0] == {"thinkingLevel": "MINIMAL"}
    assert levels[1] == {"thinkingLevel": "HIGH", "includeThoughts": True}
    assert thinking_settings("gemini-3-pro-preview", "direct") == {"thinking_level": "low"}
    assert thinking_settings("gemini-2.0-flash", "thinking") is None


def test_json_schema_and_no_grammar(fake_provider, keys, no_wait_retry):
    model = _model(fake_provider, no_wait_retry)
    schema = {"type": "object", "properties": {"x": {"type": "number"}}}
    model.start_chat("s", json_schema=schema).send("q")
    gen = fake_provider.requests[0]["body"]["generationConfig"]
    assert gen["responseMimeType"] == "application/json" and gen["responseJsonSchema"] == schema
    with pytest.raises(ConfigError):
        model.start_chat("s", grammar='root ::= "a"')


def test_resource_exhausted_honours_retry_info(fake_provider, keys, no_wait_retry):
    body = {
        "error": {
            "code": 429,
            "message": "Resource has been exhausted",
            "status": "RESOURCE_EXHAUSTED",
            "details": [{"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": "2s"}],
        }
    }
    fake_provider.then({"kind": "status", "code": 429, "body": body}, {"kind": "status", "code": 429, "headers": {"Retry-After": "4"}})
    model = _model(fake_provider, no_wait_retry)
    reply = model.start_chat("s").send("x")
    assert reply.attempts == 3 and reply.text == "echo: x"
    assert no_wait_retry.slept[0] >= 2.0 and no_wait_retry.slept[1] >= 4.0
    assert model.ledger.quota_wait_s == pytest.approx(sum(no_wait_retry.slept))


def test_server_errors_and_garbage_are_classified(fake_provider, keys, no_wait_retry):
    chat = _model(fake_provider, no_wait_retry).start_chat("s")
    fake_provider.then({"kind": "status", "code": 500})
    assert chat.send("a").attempts == 2
    fake_provider.then(*[{"kind": "malformed"}] * 3)
    with pytest.raises(ProviderError) as err:
        chat.send("b")
    assert err.value.kind == "bad_response"
    fake_provider.then(*[{"kind": "truncated"}] * 3)
    with pytest.raises(ProviderError) as err:
        chat.send("c")
    assert err.value.kind == "network"
    fake_provider.then({"kind": "status", "code": 403})
    with pytest.raises(ProviderError) as err:
        chat.send("d")
    assert err.value.kind == "auth"
    assert chat.send("e").text == "echo: e"  # failed turns never entered the history
    assert [c["role"] for c in fake_provider.requests[-1]["body"]["contents"]] == ["user", "model", "user"]


def test_slow_answer_past_timeout(fake_provider, keys, no_wait_retry):
    no_wait_retry.transient_retries = 0
    fake_provider.then({"kind": "slow", "delay": 1.5})
    with pytest.raises(ProviderError) as err:
        _model(fake_provider, no_wait_retry, timeout_s=0.3).start_chat("s").send("x")
    assert err.value.kind == "timeout"


def test_blocked_prompt_is_an_empty_answer_not_a_crash(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "blocked"})
    reply = _model(fake_provider, no_wait_retry).start_chat("s").send("x")
    assert reply.text == "" and reply.finish_reason == "blocked:safety" and reply.usage.input == 3


def test_google_api_key_is_accepted(fake_provider, monkeypatch, no_wait_retry):
    monkeypatch.delenv("GEMINI_API_KEY", raising=False)
    monkeypatch.setenv("GOOGLE_API_KEY", "AIza-other-key-1234")
    _model(fake_provider, no_wait_retry).start_chat("s").send("x")
    assert fake_provider.requests[0]["headers"]["x-goog-api-key"] == "AIza-other-key-1234"
