"""API keys reach the provider and nothing else: logs, exceptions, transcripts, cache, CLI output."""

from __future__ import annotations

import logging
import sqlite3

import pytest

from llmtamp import cli
from llmtamp.errors import ProviderError
from llmtamp.llm import ResponseCache, open_model
from llmtamp.llm.secrets import redact


def test_keys_never_leak(fake_provider, keys, no_wait_retry, tmp_path, caplog, capsys):
    caplog.set_level(logging.DEBUG)  # every library's debug logging, SDKs and HTTP client included
    secrets = list(keys.values())
    # a hostile server echoes the key back in its error messages
    echo = {"error": {"message": f"Incorrect API key provided: {keys['openai']}", "type": "invalid_request_error", "code": "invalid_api_key"}}
    gecho = {"error": {"code": 429, "message": f"quota for key {keys['gemini']} exhausted", "status": "RESOURCE_EXHAUSTED"}}
    cache = ResponseCache(tmp_path / "c.sqlite", "record")
    errors: list[BaseException] = []

    oa = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry, cache=cache)
    chat = oa.start_chat("system", mode="thinking", role="pddl")
    chat.send("hello")
    fake_provider.then({"kind": "status", "code": 401, "body": echo})
    with pytest.raises(ProviderError) as err:
        chat.send("again")
    errors.append(err.value)

    gm = open_model("gemini:gemini-2.5-flash", base_url=fake_provider.url, retry=no_wait_retry, cache=cache)
    gchat = gm.start_chat("system", mode="thinking", role="sampling")
    gchat.send("hello")
    fake_provider.then(*[{"kind": "status", "code": 429, "body": gecho}] * 4)
    with pytest.raises(ProviderError) as err:
        gchat.send("again")
    errors.append(err.value)

    # the keys did go to the provider, in headers
    sent = [r["headers"] for r in fake_provider.requests]
    assert any(h.get("authorization") == f"Bearer {keys['openai']}" for h in sent)
    assert any(h.get("x-goog-api-key") == keys["gemini"] for h in sent)

    oa.save_transcripts(tmp_path / "t")
    gm.save_transcripts(tmp_path / "t")
    code = cli.main(["llm", "ask", "--model", "openai:gpt-5-mini", "--base-url", fake_provider.url + "/v1", "--json", "hi"])
    fake_provider.then({"kind": "status", "code": 401, "body": echo})
    bad_code = cli.main(["llm", "ask", "--model", "openai:gpt-5-mini", "--base-url", fake_provider.url + "/v1", "hi"])
    out = capsys.readouterr()
    assert (code, bad_code) == (0, 3)

    haystacks = {
        "logs": "\n".join(r.getMessage() for r in caplog.records),
        "exceptions": "\n".join(f"{e}\n{e!r}\n{e.args}" for e in errors),
        "transcripts": "\n".join(p.read_text() for p in (tmp_path / "t").iterdir()),
        "cache": repr(sqlite3.connect(cache.path).execute("SELECT * FROM responses").fetchall()),
        "cli": out.out + out.err,
        "replies": repr([chat.transcript(), gchat.transcript(), oa.ledger.summary()]),
    }
    assert caplog.records and "[redacted]" in haystacks["exceptions"]
    for where, text in haystacks.items():
        for secret in secrets:
            assert secret not in text, f"key leaked into {where}"


def test_redact_ignores_short_and_absent_values(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "ab")
    monkeypatch.delenv("GEMINI_API_KEY", raising=False)
    monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
    assert redact("abc ab") == "abc ab"
    monkeypatch.setenv("GOOGLE_API_KEY", "sekrit-value")
    assert redact("x sekrit-value y") == "x [redacted] y"
