"""The real openai SDK against the fake server: wire format, modes, errors and retries."""

from __future__ import annotations

import pytest

from llmtamp.errors import ProviderError, TokenLimitError
from llmtamp.llm import open_model


def _model(fake, retry, spec="openai:gpt-5-mini", **kw):
    return open_model(spec, base_url=fake.url + "/v1", retry=retry, **kw)


def test_direct_turns_resend_history_and_split_usage(fake_provider, keys, no_wait_retry):
    model = _model(fake_provider, no_wait_retry)
    chat = model.start_chat("You plan.", mode="direct", seed=7, max_output_tokens=50, role="pddl")
    first = chat.send("hello there")
    second = chat.send("and again")
    assert first.text == "echo: hello there" and second.text == "echo: and again"
    assert first.response_id.startswith("chatcmpl-") and first.finish_reason == "stop"
    assert first.usage.input == 4 and first.usage.thinking == 0 and first.usage.output == 3
    body = fake_provider.requests[1]["body"]
    assert [m["role"] for m in body["messages"]] == ["system", "user", "assistant", "user"]
    assert body["messages"][2]["content"] == "echo: hello there"
    assert body["reasoning_effort"] == "minimal" and body["seed"] == 7
    assert body["max_completion_tokens"] == 50 and "max_tokens" not in body
    assert model.ledger.counters()["tokens_pddl_input"] == first.usage.input + second.usage.input
    assert model.ledger.llm_calls == 2


def test_thinking_mode_reasoning_tokens_counted_apart(fake_provider, keys, no_wait_retry):
    model = _model(fake_provider, no_wait_retry, thinking_effort="high")
    reply = model.start_chat("s", mode="thinking", role="sampling").send("go")
    assert fake_provider.requests[0]["body"]["reasoning_effort"] == "high"
    assert reply.usage.thinking == 7 and reply.usage.output == 2
    assert model.ledger.counters()["tokens_sampling_thinking"] == 7


def test_compatible_server_model_gets_max_tokens_grammar_and_reasoning_text(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "ok", "text": "yes", "thoughts": "weighing it"}, {"kind": "ok", "text": "<think>hm</think>no"})
    model = _model(fake_provider, no_wait_retry, spec="openai:llama-3.2-1b")
    chat = model.start_chat("", mode="thinking", max_output_tokens=5, grammar='root ::= "yes" | "no"')
    reply = chat.send("q")
    body = fake_provider.requests[0]["body"]
    assert body["max_tokens"] == 5 and "reasoning_effort" not in body and body["grammar"].startswith("root")
    assert [m["role"] for m in body["messages"]] == ["user"]  # an empty system prompt is not sent
    assert (reply.text, reply.thoughts) == ("yes", "weighing it")
    second = chat.send("q2")
    assert (second.text, second.thoughts) == ("no", "hm")


def test_json_schema_becomes_response_format(fake_provider, keys, no_wait_retry):
    schema = {"type": "object", "properties": {"plan": {"type": "array"}}}
    _model(fake_provider, no_wait_retry).start_chat("s", json_schema=schema).send("x")
    fmt = fake_provider.requests[0]["body"]["response_format"]
    assert fmt["type"] == "json_schema" and fmt["json_schema"]["schema"] == schema


def test_429_honours_retry_after_and_counts_quota_wait(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "status", "code": 429, "headers": {"Retry-After": "3"}})
    model = _model(fake_provider, no_wait_retry)
    reply = model.start_chat("s").send("x")
    assert reply.text == "echo: x" and reply.attempts == 2
    assert 3.0 <= no_wait_retry.slept[0] <= 3.0 * (1 + no_wait_retry.jitter)
    assert reply.quota_wait_s == no_wait_retry.slept[0] == model.ledger.quota_wait_s


def test_429_without_header_backs_off_exponentially_then_gives_up(fake_provider, keys, no_wait_retry):
    fake_provider.then(*[{"kind": "status", "code": 429}] * 4)
    model = _model(fake_provider, no_wait_retry)
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "rate_limit" and err.value.status == 429
    assert len(fake_provider.requests) == 4 and len(no_wait_retry.slept) == 3
    assert no_wait_retry.slept[0] < no_wait_retry.slept[1] < no_wait_retry.slept[2]
    assert model.ledger.quota_wait_s == pytest.approx(sum(no_wait_retry.slept))
    assert model.ledger.llm_calls == 0


def test_500_retried_then_succeeds_and_persistent_500_is_classified(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "status", "code": 500})
    chat = _model(fake_provider, no_wait_retry).start_chat("s")
    assert chat.send("x").attempts == 2
    fake_provider.then(*[{"kind": "status", "code": 503}] * 3)
    with pytest.raises(ProviderError) as err:
        chat.send("y")
    assert err.value.kind == "server" and err.value.status == 503
    assert chat.transcript()["turns"][-1]["error"].startswith("ProviderError: server")


@pytest.mark.parametrize(("step", "kind"), [({"kind": "malformed"}, "bad_response"), ({"kind": "truncated"}, "network")])
def test_garbled_answers_are_retried_then_classified(fake_provider, keys, no_wait_retry, step, kind):
    fake_provider.then(step, step, step)
    with pytest.raises(ProviderError) as err:
        _model(fake_provider, no_wait_retry).start_chat("s").send("x")
    assert err.value.kind == kind and len(fake_provider.requests) == 3


def test_garbled_answer_once_then_recovers(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "truncated"})
    assert _model(fake_provider, no_wait_retry).start_chat("s").send("x").text == "echo: x"


def test_slow_answer_past_timeout(fake_provider, keys, no_wait_retry):
    no_wait_retry.transient_retries = 0
    fake_provider.then({"kind": "slow", "delay": 1.5})
    with pytest.raises(ProviderError) as err:
        _model(fake_provider, no_wait_retry, timeout_s=0.3).start_chat("s").send("x")
    assert err.value.kind == "timeout"


def test_auth_and_bad_request_are_not_retried(fake_provider, keys, no_wait_retry):
    fake_provider.then({"kind": "status", "code": 401}, {"kind": "status", "code": 404})
    chat = _model(fake_provider, no_wait_retry).start_chat("s")
    with pytest.raises(ProviderError) as err:
        chat.send("x")
    assert err.value.kind == "auth"
    with pytest.raises(ProviderError) as err:
        chat.send("x")
    assert err.value.kind == "bad_request" and len(fake_provider.requests) == 2 and not no_wait_retry.slept


def test_provider_context_length_error_is_a_token_limit(fake_provider, keys, no_wait_retry):
    body = {"error": {"message": "too long", "type": "invalid_request_error", "code": "context_length_exceeded"}}
    fake_provider.then({"kind": "status", "code": 400, "body": body})
    with pytest.raises(TokenLimitError):
        _model(fake_provider, no_wait_retry).start_chat("s").send("x")


def test_missing_key_without_base_url_is_an_auth_error(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(ProviderError) as err:
        open_model("openai:gpt-5-mini")
    assert err.value.kind == "auth" and "OPENAI_API_KEY" in str(err.value)


def test_base_url_from_environment(fake_provider, keys, no_wait_retry, monkeypatch):
    monkeypatch.setenv("OPENAI_BASE_URL", fake_provider.url + "/v1")
    assert open_model("openai:gpt-5-mini", retry=no_wait_retry).start_chat("s").send("env").text == "echo: env"
