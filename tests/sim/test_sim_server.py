"""The server survives malformed requests, speaks the wire format the openai SDK reads, and waits its latency."""

from __future__ import annotations

import http.client
import json
import time
from urllib.parse import urlparse

import pytest
from test_sim_calibration import PDDL_SYSTEM, PDDL_USER

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.llm import open_model
from llmtamp.sim.answer import respond
from llmtamp.sim.errormodel import ErrorModel


def _post(url, path, body, headers=None):
    u = urlparse(url)
    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=30)
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    conn.request("POST", path, data, {"Content-Type": "application/json", **(headers or {})})
    resp = conn.getresponse()
    payload = resp.read()
    conn.close()
    return resp.status, payload


GOOD = {"model": "sim:ideal", "messages": [{"role": "user", "content": "hello"}]}


@pytest.mark.parametrize(
    "body, status",
    [
        (b"{not json", 400),
        (b"\xff\xfe", 400),
        ([1, 2], 400),
        ({"model": "sim:ideal"}, 400),
        ({"model": "sim:ideal", "messages": []}, 400),
        ({"model": "sim:ideal", "messages": [{"role": "user", "content": 3}]}, 400),
        ({"model": "sim:ideal", "messages": [{"role": "robot", "content": "x"}]}, 400),
        ({"model": "sim:ideal", "messages": [{"role": "assistant", "content": "x"}]}, 400),
        ({**GOOD, "model": "sim:p_invalid=2"}, 400),
        ({**GOOD, "model": "sim:bogus=1"}, 400),
        ({**GOOD, "model": "gpt-5"}, 404),
        ({**GOOD, "seed": "one"}, 400),
        ({**GOOD, "max_tokens": 0}, 400),
        ({"model": "sim:ideal", "messages": [{"role": "user", "content": [{"type": "text", "text": 3}]}]}, 400),  # N10
        ({"model": "sim:ideal", "messages": [{"role": "user", "content": [{"type": "text", "text": None}]}]}, 400),
        ({**GOOD, "model": "sim:latency=inf"}, 400),  # N8: every answer was a 500 (sleep(inf))
        ({**GOOD, "model": "sim:latency=1e300"}, 400),
    ],
)
def test_malformed_requests_get_errors_and_the_server_lives(sim_url, body, status):
    code, payload = _post(sim_url, "/v1/chat/completions", body)
    assert code == status
    assert "message" in json.loads(payload)["error"]
    code, payload = _post(sim_url, "/v1/chat/completions", GOOD)
    assert code == 200 and json.loads(payload)["choices"][0]["message"]["content"]


def test_unknown_path_and_garbage_prompts(sim_url):
    assert _post(sim_url, "/v2/other", GOOD)[0] == 404
    odd = {"model": "sim:ideal", "messages": [
        {"role": "system", "content": "--Plan--: (:action broken (((("}, {"role": "user", "content": "Initial state:\n(("}]}
    code, payload = _post(sim_url, "/v1/chat/completions", odd)
    assert code == 200 and "--Plan--:" not in json.loads(payload)["choices"][0]["message"]["content"]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("request_text", [
    "1" * 100_000 + " x",  # a digit run: the old count pattern tried every start and length in it
    "(yaw" + "   yaw" * 40 + " ",  # spaced field names, unclosed: the old field pattern split each gap two ways
    "Give (x,   y,   yaw) " + "7   " * 30_000,
], ids=["digit-run", "spaced-fields", "spaced-numbers"])
def test_hostile_sampler_requests_are_answered_in_linear_time(planners, request_text):
    messages = [{"role": "system", "content": "Give 3 candidates (x, y, yaw). Answer under the header Placements:"},
                {"role": "user", "content": request_text}]
    assert "Placements:" in respond("sim:ideal", "direct", 0, messages, planners).text


def test_openai_backend_reads_usage_mode_and_latency(sim_url):
    model = open_model("openai:sim:latency=0.3", base_url=sim_url + "/v1", reasoning=True)
    start = time.perf_counter()
    reply = model.start_chat("You answer.", mode="direct", seed=1).send("hi")
    assert time.perf_counter() - start >= 0.3
    assert reply.usage.input > 0 and reply.usage.output > 0 and reply.response_id.startswith("chatcmpl-sim-")
    model.close()


REFUSING = "openai:sim:p_refuse=0.5"


def _asks(sim_url: str, times: int) -> list[str]:
    """The answers to one prompt asked `times` times in fresh chats of one model (as a planner re-asks a level)."""
    model = open_model(REFUSING, base_url=sim_url + "/v1", reasoning=True)
    try:
        return [model.start_chat(PDDL_SYSTEM, seed=4).send(PDDL_USER).text for _ in range(times)]
    finally:
        model.close()


def test_a_prompt_asked_again_draws_a_fresh_answer_and_replays_the_same_ones(sim_url):
    answers = _asks(sim_url, 12)
    refused = ["--Plan--:" not in a for a in answers]
    assert any(refused) and not all(refused), refused  # a refused prompt is not refused forever
    assert _asks(sim_url, 12) == answers  # the same seed replays the same answers, in order


def test_a_first_ask_draws_as_before_repeats_counted(planners):
    messages = [{"role": "system", "content": PDDL_SYSTEM}, {"role": "user", "content": PDDL_USER}]
    first = [respond("sim:p_refuse=0.5,p_invalid=0.5", "direct", seed, messages, planners).text for seed in range(8)]
    again = [respond("sim:p_refuse=0.5,p_invalid=0.5", "direct", seed, messages, planners, repeat=0).text
             for seed in range(8)]
    assert first == again
    repeats = {respond("sim:p_refuse=0.5,p_invalid=0.5", "direct", 0, messages, planners, repeat=r).text
               for r in range(8)}
    assert len(repeats) > 1


def test_error_model_names():
    em = ErrorModel.parse("sim:p_invalid=0.4,latency=1.5")
    assert em.p_invalid == 0.4 and em.latency == 1.5
    assert em.rates("thinking")["p_invalid"] == pytest.approx(0.2) and em.rates("direct")["p_invalid"] == 0.4
    assert ErrorModel.parse("sim:ideal") == ErrorModel()
    for bad in ("sim:p_invalid", "sim:p_refuse=1.5", "sim:latency=-1", "sim:speed=3", "sim:p_format=x"):
        with pytest.raises(ConfigError):
            ErrorModel.parse(bad)


@pytest.mark.parametrize("spec, key", [
    ("sim:latency=inf", "latency"), ("sim:latency=1e300", "latency"), ("sim:latency=nan", "latency"),  # N8, N9
    ("sim:latency=3601", "latency"), ("sim:thinking_factor=inf", "thinking_factor"),
    ("sim:thinking_factor=nan", "thinking_factor"), ("sim:thinking_factor=101", "thinking_factor"),
    ("sim:thinking_latency=inf", "thinking_latency"), ("sim:p_collide=nan", "p_collide"),
    ("sim:thinking_tokens=100000000", "thinking_tokens"), ("sim:thinking_tokens=1e8", "thinking_tokens"),
    ("sim:p_invalid=0.1,p_invalid=0.2", "p_invalid"), ("sim:latency=1, latency=1", "latency"),
])
def test_error_model_values_are_range_checked_and_keys_given_once(spec, key):
    with pytest.raises(ConfigError) as err:
        ErrorModel.parse(spec)
    message = str(err.value)
    assert key in message and "\n" not in message
    assert ErrorModel.parse("sim:latency=3600,thinking_factor=100,thinking_tokens=10000,thinking_latency=0") is not None


def test_a_body_over_the_cap_is_refused_unread_and_the_client_is_told(sim_url):
    """N11: bodies up to 32 MB were accepted, each MB of prompt costing seconds of work."""
    from llmtamp.sim.server import MAX_BODY

    big = {"model": "sim:ideal", "messages": [{"role": "user", "content": "x " * (MAX_BODY // 2)}]}
    started = time.perf_counter()
    code, payload = _post(sim_url, "/v1/chat/completions", big)
    assert code == 413 and "cap" in json.loads(payload)["error"]["message"]
    assert time.perf_counter() - started < 20
    model = open_model("openai:sim:ideal", base_url=sim_url + "/v1")
    with pytest.raises(ProviderError) as err:  # the SDK reads the 413, not a reset connection
        model.start_chat("s").send("y " * (MAX_BODY // 2))
    assert err.value.kind == "bad_request" and "413" in str(err.value)
    model.close()
    assert _post(sim_url, "/v1/chat/completions", GOOD)[0] == 200


def test_a_client_that_hangs_up_before_its_answer_is_no_server_error(caplog):
    import logging
    import socket
    import struct
    import threading
    from llmtamp.sim.server import Handler, SimHTTPServer

    server = SimHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}"
    try:
        with caplog.at_level(logging.DEBUG, logger="llmtamp.sim.server"):
            body = json.dumps({**GOOD, "model": "sim:latency=0.3"}).encode()
            client = socket.create_connection(server.server_address)
            client.sendall(b"POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                           + f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
            client.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            client.close()  # a reset, as a client whose deadline passed
            time.sleep(0.8)
            code, payload = _post(url, "/v1/chat/completions", GOOD)
        assert code == 200
        assert not [r for r in caplog.records if r.levelno >= logging.ERROR]
        assert any("hung up" in r.getMessage() for r in caplog.records)
    finally:
        server.shutdown()
        server.server_close()
        server.planners.close()


def test_log_requests_writes_one_line_per_request_on_stderr():
    import os
    import re
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "llmtamp", "sim-server", "--port", "0", "--log-requests"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        url = proc.stdout.readline().split()[-1]
        assert _post(url, "/v1/chat/completions", {**GOOD, "seed": 1})[0] == 200
        assert _post(url, "/v1/chat/completions", {"model": "sim:ideal"})[0] == 400
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=60)
    lines = [line for line in err.splitlines() if "POST" in line]
    assert len(lines) == 2, err
    assert re.match(r'^\d\d:\d\d:\d\d 127\.0\.0\.1 "POST /v1/chat/completions HTTP/1\.1" 200 - '
                    r'sim:ideal direct \d+\+\d+ tokens stop [\d.]+ s$', lines[0]), lines[0]
    assert '"POST /v1/chat/completions HTTP/1.1" 400 -' in lines[1] and "tokens" not in lines[1]
