"""API keys reach the provider and nothing else: logs, exceptions, transcripts, cache, CLI output."""

from __future__ import annotations

import json
import logging
import os
import sqlite3
import subprocess
import sys
from pathlib import Path
from urllib.parse import quote, quote_plus

import pytest

from llmtamp import cli
from llmtamp.errors import ProviderError
from llmtamp.llm import ResponseCache, open_model
from llmtamp.llm.secrets import redact

SRC = str(Path(__file__).resolve().parents[2] / "src")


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


def _ask(url: str, *extra: str) -> list[str]:
    return ["llm", "ask", "--model", "openai:gpt-5-mini", "--base-url", url + "/v1", *extra, "hi"]


@pytest.mark.parametrize("value", ["sk-test-LEAKY\r\nX: 1", "K\r\nX: 1", "sk-test-LEAKY\tkey", "sk-test-LEAKY-\u00e9"])
def test_a_key_with_control_characters_is_refused_and_never_shown(fake_provider, keys, monkeypatch, capsys, value):
    """N1: the header library rejected such a key with its value escaped, which exact-match redaction missed."""
    monkeypatch.setenv("OPENAI_API_KEY", value)
    code = cli.main(_ask(fake_provider.url))
    err = capsys.readouterr().err
    assert code == 3 and err.startswith("provider error: auth: OPENAI_API_KEY is not a usable key") and err.count("\n") == 1
    assert "leaky" not in err.lower() and "X: 1" not in err and fake_provider.requests == []


@pytest.mark.parametrize("value", ["Qz7", "a", "Qz7x9w1"])
def test_a_short_key_is_refused_before_it_is_sent(fake_provider, keys, monkeypatch, capsys, value):
    """N19: keys under 4 characters were sent and never redacted; now any key under 8 is refused up front."""
    monkeypatch.setenv("OPENAI_API_KEY", value)
    fake_provider.then({"kind": "status", "code": 401, "body": {"error": {"message": f"bad key {value}", "code": None}}})
    code = cli.main(_ask(fake_provider.url))
    err = capsys.readouterr().err
    assert code == 3 and "OPENAI_API_KEY is not a usable key" in err and f"{len(value)} characters" in err
    assert fake_provider.requests == [] and f"bad key {value}" not in err


def test_a_key_reflected_in_another_case_or_escaped_is_redacted(fake_provider, keys, capsys):
    """N19: a server that upper-cases (or percent-encodes, or JSON-escapes) the key it echoes."""
    key = keys["openai"]
    echo = f"keys {key.upper()} / {key.lower()} / {quote(key)} are wrong"
    fake_provider.then({"kind": "status", "code": 401, "body": {"error": {"message": echo, "code": None}}})
    assert cli.main(_ask(fake_provider.url)) == 3
    err = capsys.readouterr().err
    assert err.count("[redacted]") == 3 and key.lower() not in err.lower()


def test_redact_covers_every_printed_form(monkeypatch):
    key = 'sk-te"st\\key/+=&ok'
    monkeypatch.setenv("OPENAI_API_KEY", key)
    forms = [key, repr(key), json.dumps(key), quote(key, safe=""), quote_plus(key), repr(key.encode()), key.upper(), key.swapcase()]
    for form in forms:
        assert redact(f"<{form}>").lower().count("[redacted]") == 1, form
        assert "te" not in redact(form).replace("[redacted]", "").lower(), form
    assert redact("no secret here") == "no secret here"


def test_redact_ignores_absent_values(monkeypatch):
    for name in ("OPENAI_API_KEY", "GEMINI_API_KEY", "GOOGLE_API_KEY"):
        monkeypatch.delenv(name, raising=False)
    assert redact("abc ab") == "abc ab"
    monkeypatch.setenv("GOOGLE_API_KEY", "sekrit-value")
    assert redact("x sekrit-value y SEKRIT-VALUE") == "x [redacted] y [redacted]"


@pytest.mark.timeout(120)
def test_verbose_logging_never_prints_a_key_a_server_echoes_in_its_headers(fake_provider, keys, tmp_path):
    """N2: with -v the HTTP library's debug log prints response headers; one echoes the key, one upper-cased."""
    key = keys["openai"]
    fake_provider.then({"kind": "status", "code": 400, "headers": {"X-Echo": key, "X-Upper": key.upper()},
                        "body": {"error": {"message": "no", "code": None}}})
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "PYTHONPATH": os.environ.get("PYTHONPATH", SRC),
           "OPENAI_API_KEY": key, "HOME": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-m", "llmtamp", "-v", *_ask(fake_provider.url)],
                          capture_output=True, text=True, env=env, timeout=100)
    assert proc.returncode == 3, proc.stderr
    assert "X-Echo" in proc.stderr or "x-echo" in proc.stderr.lower()  # the headers were logged
    assert key.lower() not in (proc.stdout + proc.stderr).lower()
