"""Record/replay: byte-identical answers, original latency and usage, misses, errors never stored."""

from __future__ import annotations

import sqlite3

import pytest

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.llm import ResponseCache, ScriptedModel, open_model
from llmtamp.llm.types import Request


def _conversation(model):
    chat = model.start_chat("You are exact.", mode="thinking", seed=11, max_output_tokens=30, role="sampling")
    return [chat.send(t) for t in ("first ünïcode ✓", "second")], chat


def test_record_then_replay_is_byte_identical(fake_provider, keys, no_wait_retry, tmp_path):
    path = tmp_path / "llm.sqlite"
    fake_provider.then({"kind": "ok", "text": "α\u00a0plan\r\n(move a b)\n", "thoughts": "t1"})
    recorder = open_model("gemini:gemini-2.5-flash", base_url=fake_provider.url, retry=no_wait_retry, cache=ResponseCache(path, "record"))
    recorded, _ = _conversation(recorder)
    assert len(ResponseCache(path, "auto")) == 2
    url = fake_provider.url
    fake_provider.close()  # the replay must not need the provider at all
    replayer = open_model("gemini:gemini-2.5-flash", base_url=url, retry=no_wait_retry, cache=ResponseCache(path, "replay"))
    replayed, chat = _conversation(replayer)
    for a, b in zip(recorded, replayed, strict=True):
        assert a.text.encode() == b.text.encode() and a.thoughts == b.thoughts
        assert (a.usage, a.latency_s, a.response_id, a.finish_reason) == (b.usage, b.latency_s, b.response_id, b.finish_reason)
        assert b.cached and not a.cached
    assert replayer.ledger.counters() == recorder.ledger.counters()
    assert replayer.ledger.llm_time_s == pytest.approx(recorder.ledger.llm_time_s)
    assert replayer.ledger.cached_calls == 2 and chat.transcript()["turns"][0]["cached"]


def test_replay_miss_is_a_classified_error(tmp_path):
    path = tmp_path / "c.sqlite"
    ScriptedModel(["a"], cache=ResponseCache(path, "record")).start_chat("s").send("q")
    model = ScriptedModel(["b"], cache=ResponseCache(path, "replay"))
    assert model.start_chat("s").send("q").text == "a"
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("another question")
    assert err.value.kind == "cache_miss"
    with pytest.raises(ConfigError):
        ResponseCache(tmp_path / "absent.sqlite", "replay")


def test_auto_mode_calls_once_and_errors_are_never_cached(fake_provider, keys, no_wait_retry, tmp_path):
    cache = ResponseCache(tmp_path / "a.sqlite", "auto")
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry, cache=cache)
    fake_provider.then(*[{"kind": "status", "code": 500}] * 3)
    with pytest.raises(ProviderError):
        model.start_chat("s", seed=1).send("q")
    assert len(cache) == 0
    first = model.start_chat("s", seed=1).send("q")
    second = model.start_chat("s", seed=1).send("q")
    assert len(cache) == 1 and len(fake_provider.requests) == 4
    assert not first.cached and second.cached and second.text == first.text


def test_key_covers_everything_that_changes_an_answer():
    base = Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q"),))
    variants = [
        Request("gemini", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q"),)),
        Request("openai", "gpt-5", "direct", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q"),)),
        Request("openai", "gpt-5-mini", "thinking", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q"),)),
        Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "medium"}, 1, "sys", (("user", "q"),)),
        Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 2, "sys", (("user", "q"),)),
        Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 1, "sys2", (("user", "q"),)),
        Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q "),)),
    ]
    keys = {base.key()} | {v.key() for v in variants}
    assert len(keys) == 1 + len(variants)
    same = Request("openai", "gpt-5-mini", "direct", {"reasoning_effort": "minimal"}, 1, "sys", (("user", "q"),))
    assert same.key() == base.key() and len(base.key()) == 64


def test_bad_cache_file_and_mode(tmp_path):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    with pytest.raises(ConfigError):
        ResponseCache(junk, "auto")
    with pytest.raises(ConfigError):
        ResponseCache(tmp_path / "x.sqlite", "sometimes")


def test_cache_rows_hold_no_key(fake_provider, keys, no_wait_retry, tmp_path):
    path = tmp_path / "k.sqlite"
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry, cache=ResponseCache(path, "record"))
    model.start_chat("s").send("q")
    rows = sqlite3.connect(path).execute("SELECT * FROM responses").fetchall()
    assert rows and keys["openai"] not in repr(rows)


def test_replay_reports_the_recorded_quota_wait(fake_provider, keys, no_wait_retry, tmp_path):
    path = tmp_path / "q.sqlite"
    fake_provider.then({"kind": "status", "code": 429, "headers": {"Retry-After": "2"}})
    spec, url = "openai:gpt-5-mini", fake_provider.url + "/v1"
    recorder = open_model(spec, base_url=url, retry=no_wait_retry, cache=ResponseCache(path, "record"))
    live = recorder.start_chat("s").send("q")
    replayer = open_model(spec, base_url=url, retry=no_wait_retry, cache=ResponseCache(path, "replay"))
    again = replayer.start_chat("s").send("q")
    assert live.quota_wait_s >= 2.0 and again.quota_wait_s == live.quota_wait_s
    assert replayer.ledger.quota_wait_s == recorder.ledger.quota_wait_s
