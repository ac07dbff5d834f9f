"""A run's deadline bounds its LLM calls: hanging servers, huge or unreadable Retry-After values, rate-limit
waits. The provider is the real SDK against a hostile local server (loopback, bounded sleeps)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from llmtamp import cli
from llmtamp.errors import ProviderError
from llmtamp.llm import RetryPolicy, open_model
from llmtamp.llm.retry import parse_retry_after

SRC = str(Path(__file__).resolve().parents[2] / "src")
RUN_GRACE_S = 0.5  # README: a run's LLM calls end within this of its limit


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


@pytest.mark.parametrize("headers", [{"Retry-After": "100000000"}, {"retry-after-ms": "1e15"}, {"retry-after-ms": "inf"},
                                     {"Retry-After": "inf"}, {"retry-after-ms": "1e400"}])
@pytest.mark.timeout(30)
def test_a_huge_retry_after_fails_at_once_classified(fake_provider, keys, headers):
    fake_provider.then({"kind": "status", "code": 429, "headers": headers})
    slept: list[float] = []
    model = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=RetryPolicy(sleep=slept.append))
    with pytest.raises(ProviderError) as err:
        model.start_chat("s").send("x")
    assert err.value.kind == "rate_limit" and "cap" in str(err.value) and slept == []


@pytest.mark.parametrize("value", ["-inf", "nan", "soon", "Wed, 99 Foo 2026 99:99:99 GMT"])
def test_unreadable_retry_after_values_fall_back_to_backoff(fake_provider, keys, no_wait_retry, value):
    fake_provider.then({"kind": "status", "code": 429, "headers": {"retry-after-ms": value, "Retry-After": value}})
    reply = open_model("openai:gpt-5-mini", base_url=fake_provider.url + "/v1", retry=no_wait_retry).start_chat("s").send("x")
    assert reply.text == "echo: x" and len(no_wait_retry.slept) == 1 and no_wait_retry.slept[0] < 2


def test_parse_retry_after_is_total():
    assert parse_retry_after("3") == 3.0 and parse_retry_after("1500", scale=0.001) == 1.5
    for bad in ("nan", "", None, "x", "Mon, 32 Jan 99999 00:00:00 GMT"):
        assert parse_retry_after(bad) is None
    assert parse_retry_after("inf") == parse_retry_after("1e400") == math.inf  # never: over any cap
    assert parse_retry_after("-inf") == 0.0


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


@pytest.mark.timeout(250)
@pytest.mark.parametrize("kind", ["slow", "drip"])
def test_solve_against_a_provider_that_never_answers_ends_as_timeout(tmp_path, fake_provider, keys, kind):
    """The run ends at its limit plus RUN_GRACE_S whether the server is silent or drips its body (N20: a drip
    run ended its process at 15.8 s; its run took 10.0 s, the rest is start-up and exit, outside the limit)."""
    fake_provider.then(*[{"kind": kind, "delay": 600}] * 5)  # one unbounded call would last 600 s
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": SRC, "OPENAI_API_KEY": keys["openai"],
           "OPENAI_BASE_URL": fake_provider.url + "/v1", "HOME": str(tmp_path)}
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "llmtamp.cli", "solve", "blocked", "--planner", "adaptive-direct-pddl",
                           "--model", "openai:gpt-5-mini", "--time-limit", "20", "--out", str(tmp_path / "out"), "--json"],
                          capture_output=True, text=True, env=env, timeout=240)
    elapsed = time.monotonic() - started
    # the process adds start-up and exit to the run (4-6 s on 2 loaded cores, tens of seconds on a crowded
    # machine): a loose bound on it, far from what one unbounded call lasts (600 s); the run's own bound is
    # checked on run_time_s below. The 20 s limit leaves a crowded machine time to send the first request.
    assert elapsed < 200, f"solve ran {elapsed:.1f} s for a 20 s limit"
    row = json.loads(proc.stdout)
    assert row["outcome"] == "timeout", row["error"]
    assert row["run_time_s"] <= 20 + RUN_GRACE_S
    assert fake_provider.requests, "no request reached the provider within the 20 s limit"
    (transcript,) = (tmp_path / "out" / "transcripts").glob("*.json")
    turns = json.loads(transcript.read_text())["turns"]
    assert turns and "timeout" in turns[-1]["error"] and "Give a plan" in turns[-1]["user"]


def _ask(url: str, *extra: str) -> list[str]:
    return ["llm", "ask", "--model", "openai:gpt-5-mini", "--base-url", url + "/v1", *extra, "hi"]


@pytest.mark.timeout(150)
def test_llm_ask_ends_at_its_default_time_limit_against_a_dripping_server(fake_provider, keys, capsys):
    """N18: without a bound `llm ask` waited out a 60 s drip (each read got a byte within the 300 s timeout)."""
    from llmtamp.commands.llm import HOSTED_TIME_LIMIT_S

    fake_provider.then(*[{"kind": "drip"}] * 3)
    started = time.monotonic()
    code = cli.main(_ask(fake_provider.url))
    elapsed = time.monotonic() - started
    err = capsys.readouterr().err
    assert code == 3 and err.startswith("provider error: timeout") and err.count("\n") == 1, err
    assert f"--time-limit is {HOSTED_TIME_LIMIT_S:g} s" in err
    assert elapsed < HOSTED_TIME_LIMIT_S + 25, f"{elapsed:.1f} s"  # the drip lasts 60 s


@pytest.mark.timeout(60)
def test_llm_ask_time_limit_bounds_the_whole_question(fake_provider, keys, capsys):
    fake_provider.then(*[{"kind": "slow", "delay": 30}] * 3)
    started = time.monotonic()
    assert cli.main(_ask(fake_provider.url, "--time-limit", "1.5")) == 3
    assert "timeout" in capsys.readouterr().err and time.monotonic() - started < 20
    for bad in ("0", "-1", "inf", "nan"):
        assert cli.main(_ask(fake_provider.url, "--time-limit", bad)) == 2
        assert capsys.readouterr().err.startswith("error: --time-limit must be positive")


@pytest.mark.timeout(60)
def test_llm_ask_against_an_infinite_retry_after_fails_at_once(fake_provider, keys, capsys):
    """N18: `retry-after-ms: inf` was read as unreadable and backed off six times (75 s)."""
    fake_provider.then(*[{"kind": "status", "code": 429, "headers": {"retry-after-ms": "inf"}}] * 7)
    started = time.monotonic()
    code = cli.main(_ask(fake_provider.url, "--time-limit", "300"))
    err = capsys.readouterr().err
    assert code == 3 and err.startswith("provider error: rate_limit") and "cap" in err and err.count("\n") == 1, err
    assert len(fake_provider.requests) == 1 and time.monotonic() - started < 20


@pytest.mark.timeout(120)
def test_llm_ask_prints_one_line_after_retries(fake_provider, keys, tmp_path):
    """The error contract: retried failures ended `llm ask` with a WARNING line per retry above its error line."""
    fake_provider.then(*[{"kind": "status", "code": 503, "headers": {"Retry-After": "0"}}] * 4)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": os.environ.get("PYTHONPATH", SRC), "OPENAI_API_KEY": keys["openai"],
           "HOME": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-m", "llmtamp", *_ask(fake_provider.url)], capture_output=True, text=True,
                          env=env, timeout=100)
    assert proc.returncode == 3 and len(fake_provider.requests) == 4
    assert proc.stderr.startswith("provider error: server: HTTP 503") and proc.stderr.count("\n") == 1, proc.stderr
