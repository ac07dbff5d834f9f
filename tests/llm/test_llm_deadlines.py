"""A run's deadline bounds its LLM calls: hanging servers, huge or unreadable Retry-After values, rate-limit
waits. The provider is the real SDK against a hostile local server (loopback, bounded sleeps)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from llmtamp.errors import ProviderError
from llmtamp.llm import RetryPolicy, open_model
from llmtamp.llm.retry import parse_retry_after

SRC = str(Path(__file__).resolve().parents[2] / "src")


@pytest.mark.parametrize("spec", ["openai:gpt-5-mini", "gemini:gemini-2.5-flash"])
@pytest.mark.timeout(60)
def test_a_hanging_provider_ends_at_the_deadline(fake_provider, keys, spec):
    fake_provider.then(*[{"kind": "slow", "delay": 30}] * 3)
    url = fake_provider.url + ("/v1" if spec.startswith("openai") else "")
    model = open_model(spec, base_url=url, timeout_s=300)
    model.deadline = time.monotonic() + 2.0
    chat = model.start_chat("s")
    started = time.monotonic()
    with pytest.raises(ProviderError) as err:
        chat.send("are you there?")
    assert err.value.kind == "timeout"
    assert time.monotonic() - started < 10  # the 300 s client timeout was cut to the time left
    assert chat.turns[-1]["user"] == "are you there?"


@pytest.mark.parametrize("spec", ["openai:gpt-5-mini", "gemini:gemini-2.5-flash"])
@pytest.mark.parametrize("kind", ["drip", "drip_headers"])
@pytest.mark.timeout(60)
def test_a_server_that_drips_its_answer_ends_at_the_deadline(fake_provider, keys, spec, kind):
    """Each read gets a byte in time, so the SDK's per-read timeout never fires: the exchange's budget must."""
    fake_provider.then(*[{"kind": kind}] * 3)
    url = fake_provider.url + ("/v1" if spec.startswith("openai") else "")
    model = open_model(spec, base_url=url, timeout_s=300)
    model.deadline = time.monotonic() + 2.0
    started = time.monotonic()
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("are you there?")
    assert err.value.kind == "timeout"
    assert time.monotonic() - started < 10  # a drip lasts 60 s


@pytest.mark.parametrize("spec", ["openai:gpt-5-mini", "gemini:gemini-2.5-flash"])
@pytest.mark.timeout(60)
def test_an_endless_body_is_cut_at_the_size_cap_and_classified(fake_provider, keys, no_wait_retry, spec):
    fake_provider.then(*[{"kind": "endless"}] * 3)
    url = fake_provider.url + ("/v1" if spec.startswith("openai") else "")
    model = open_model(spec, base_url=url, timeout_s=300, retry=no_wait_retry)
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "bad_response" and "body over" in str(err.value)
    assert len(fake_provider.requests) == 3  # retried as a bad answer, then given up


@pytest.mark.parametrize("headers", [{"Retry-After": "100000000"}, {"retry-after-ms": "1e15"}])
@pytest.mark.timeout(30)
def test_a_huge_retry_after_fails_at_once_classified(fake_provider, keys, headers):
    fake_provider.then({"kind": "status", "code": 429, "headers": headers})
    slept: list[float] = []
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=RetryPolicy(sleep=slept.append))
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "rate_limit" and "cap" in str(err.value) and slept == []


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e400", "soon", "Wed, 99 Foo 2026 99:99:99 GMT"])
def test_unreadable_retry_after_values_fall_back_to_backoff(fake_provider, keys, no_wait_retry, value):
    fake_provider.then({"kind": "status", "code": 429, "headers": {"retry-after-ms": value, "Retry-After": value}})
    reply = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry).start_chat("s").send("x")
    assert reply.text == "echo: x" and len(no_wait_retry.slept) == 1 and no_wait_retry.slept[0] < 2


def test_parse_retry_after_is_total():
    assert parse_retry_after("3") == 3.0 and parse_retry_after("1500", scale=0.001) == 1.5
    for bad in ("inf", "nan", "1e400", "", None, "x", "Mon, 32 Jan 99999 00:00:00 GMT"):
        assert parse_retry_after(bad) is None


@pytest.mark.timeout(30)
def test_a_retry_wait_past_the_deadline_ends_the_call_as_timeout(fake_provider, keys):
    fake_provider.then({"kind": "status", "code": 503, "headers": {"Retry-After": "20"}})
    slept: list[float] = []
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=RetryPolicy(sleep=slept.append))
    model.deadline = time.monotonic() + 5.0
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "timeout" and slept == []


def test_no_call_starts_after_the_deadline(fake_provider, keys, no_wait_retry):
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry)
    model.deadline = time.monotonic() - 1
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "timeout" and fake_provider.requests == []


@pytest.mark.timeout(60)
def test_rate_limiter_wait_stops_at_the_deadline(tmp_path, fake_provider, keys, no_wait_retry):
    from llmtamp.llm.ratelimit import SharedTokenBucket

    bucket = SharedTokenBucket(tmp_path / "b.sqlite", "openai", 60)  # one token a second
    bucket.settle(1000)  # deep in debt: minutes to wait
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry, rate_limiter=bucket)
    model.deadline = time.monotonic() + 1.0
    started = time.monotonic()
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "timeout" and time.monotonic() - started < 10


@pytest.mark.timeout(400)
def test_solve_against_a_provider_that_never_answers_ends_as_timeout(tmp_path, fake_provider, keys):
    # each answer would take 300 s: a request not cut to the run's 10 s would keep the command for minutes, so the
    # bound below (10 s plus a start-up that a loaded machine stretches to tens of seconds) tells the two apart
    fake_provider.then(*[{"kind": "slow", "delay": 300}] * 5)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": SRC, "OPENAI_API_KEY": keys["openai"],
           "OPENAI_BASE_URL": fake_provider.url + "/v1", "HOME": str(tmp_path)}
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "llmtamp.cli", "solve", "blocked", "--planner", "adaptive-direct-pddl",
                           "--model", "openai:gpt-5-mini", "--time-limit", "10", "--out", str(tmp_path / "out"), "--json"],
                          capture_output=True, text=True, env=env, timeout=350)
    elapsed = time.monotonic() - started
    assert elapsed < 120, f"solve ran {elapsed:.1f} s for a 10 s limit"
    row = json.loads(proc.stdout)
    assert row["outcome"] == "timeout", row["error"]
    assert row["run_time_s"] <= 40  # a run not cut at its limit would record the 300 s answer
    (transcript,) = (tmp_path / "out" / "transcripts").glob("*.json")
    turns = json.loads(transcript.read_text())["turns"]
    assert turns and "timeout" in turns[-1]["error"] and "Give a plan" in turns[-1]["user"]
