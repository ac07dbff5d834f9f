"""`llmtamp sim-server`: the simulated LLM behind the OpenAI chat-completions API.

`POST /v1/chat/completions` answers with `answer.respond` for the request's `model` (a `sim:` name: the error
model), `seed` and messages; the mode is THINKING when `reasoning_effort` is anything but `minimal`, `low` or
`none` (the `openai:` backend sends its `direct_effort` / `thinking_effort`). Usage counts the real tokens
(tokens.py); THINKING answers return their reasoning as `reasoning_content` and count it as reasoning tokens.
`max_tokens` / `max_completion_tokens` cut the answer (finish reason `length`). Each answer waits the error
model's latency (less the time the answer took to compute); a calibrated model's answers wait and bill what
its calibration draws: the run's latency level, one per seed and bound name (calibration.py). Every answer says the latency it drew (`sim_latency_s`, a top-level
field of the body); a request with `sim_clock: "virtual"` is answered without the wait, and its client adds that
latency to its run's clock instead (llm.clock, `llmtamp.timebase`). `sim_repeat` (a whole number, default 0)
says how often the client asked this same request before: it joins the answer's random draw (errormodel.py).
`GET /health` and `GET /v1/models` help clients.

Malformed requests get a 400 with an OpenAI-style error body, unknown paths a 404, a failure while answering a
500; none of them stops the server. A body over `MAX_BODY` (4 MiB: above gpt-5-mini's 272,000-token prompt limit,
about Gemini's 1M-token window) gets a 413 unread, so no request costs more than answering a prompt of that size. The server stops on SIGTERM/SIGINT, or when the process named by
`--parent` is gone (so a crashed harness leaves no server behind). With `log_requests` (`--log-requests`) every
request is one line on stderr: time, client, request line, status, and for an answer its model, mode, tokens
(prompt + completion), finish reason and seconds.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from llmtamp.errors import ConfigError
from llmtamp.planners.pool import PlannerPool
from llmtamp.sim import calibration, tokens
from llmtamp.sim.answer import respond
from llmtamp.sim.errormodel import ErrorModel, is_sim

log = logging.getLogger(__name__)

MAX_BODY = 4 * 1024 * 1024
MAX_DRAIN = 64 * 1024 * 1024  # a larger refused body is not read off the socket: the connection is closed
DIRECT_EFFORTS = (None, "minimal", "low", "none")


class BadRequest(Exception):
    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


def _messages(body: dict) -> list[dict]:
    messages = body.get("messages")
    if not isinstance(messages, list) or not messages:
        raise BadRequest("'messages' must be a non-empty list")
    out = []
    for i, m in enumerate(messages):
        if not isinstance(m, dict) or m.get("role") not in ("system", "user", "assistant", "developer"):
            raise BadRequest(f"messages[{i}] must be an object with role system, user or assistant")
        content = m.get("content")
        if isinstance(content, list):  # content parts: keep the text ones
            texts = [p.get("text", "") for p in content if isinstance(p, dict)]
            if not all(isinstance(t, str) for t in texts):
                raise BadRequest(f"messages[{i}].content: a part's 'text' must be a string")
            content = "".join(texts)
        if not isinstance(content, str):
            raise BadRequest(f"messages[{i}].content must be a string")
        out.append({"role": "system" if m["role"] == "developer" else m["role"], "content": content})
    if out[-1]["role"] != "user":
        raise BadRequest("the last message must be a user message")
    return out


def complete(body: Any, planners: PlannerPool) -> dict:
    """The chat-completion response for one request body (raises BadRequest for a malformed one)."""
    if not isinstance(body, dict):
        raise BadRequest("the request body must be a JSON object")
    model = body.get("model")
    if not is_sim(model):
        raise BadRequest(f"model must be a sim: name (e.g. sim:p_invalid=0.1), not {model!r}", 404)
    try:
        em = ErrorModel.parse(model)
        if em.calibration:
            calibration.bound(em.calibration)  # the server answers for one domain: the run's (bind)
    except ConfigError as exc:
        raise BadRequest(str(exc)) from None
    seed = body.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise BadRequest("'seed' must be an integer")
    limit = body.get("max_completion_tokens", body.get("max_tokens"))
    if limit is not None and (not isinstance(limit, int) or isinstance(limit, bool) or limit < 1):
        raise BadRequest("'max_tokens' must be a positive integer")
    repeat = body.get("sim_repeat", 0)
    if not isinstance(repeat, int) or isinstance(repeat, bool) or repeat < 0:
        raise BadRequest("'sim_repeat' must be a whole number >= 0")
    clock = body.get("sim_clock", "real")
    if clock not in ("real", "virtual"):
        raise BadRequest("'sim_clock' must be 'real' or 'virtual'")
    messages = _messages(body)
    mode = "direct" if body.get("reasoning_effort") in DIRECT_EFFORTS else "thinking"
    started = time.perf_counter()
    answer = respond(model, mode, seed, messages, planners, repeat)
    text, thoughts, finish = answer.text, answer.thoughts, "stop"
    thinking, output = tokens.count(thoughts), tokens.count(text)
    if limit is not None and thinking + output > limit:
        keep = max(0, limit - thinking)
        text = text[: len(text) * keep // max(output, 1)]
        output, finish = tokens.count(text), "length"
    delay = em.delay(mode)
    drawn = calibration.draw(em, answer.component, mode, seed)
    if drawn is not None:  # a calibrated model: its latency and token counts per answer, not the text's
        delay, output, thinking = drawn
        if limit is not None and thinking + output > limit:
            output = max(0, limit - thinking)
    wait = delay - (time.perf_counter() - started)
    if wait > 0 and clock == "real":
        time.sleep(wait)
    digest = hashlib.sha256(json.dumps([model, seed, mode, messages] + ([repeat] if repeat else []), sort_keys=True).encode()).hexdigest()[:24]
    message: dict[str, Any] = {"role": "assistant", "content": text}
    if thoughts:
        message["reasoning_content"] = thoughts
    prompt = tokens.prompt_tokens(messages)
    return {
        "id": f"chatcmpl-sim-{digest}",
        "object": "chat.completion",
        "created": int(time.time()),
        "model": model,
        "choices": [{"index": 0, "message": message, "finish_reason": finish}],
        "usage": {
            "prompt_tokens": prompt,
            "completion_tokens": thinking + output,
            "total_tokens": prompt + thinking + output,
            "completion_tokens_details": {"reasoning_tokens": thinking},
        },
        "sim_latency_s": delay,
    }


class Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    _note = ""  # what the request log line adds about the answer being sent

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        if getattr(self.server, "log_requests", False):
            sys.stderr.write(f"{time.strftime('%H:%M:%S')} {self.address_string()} {format % args}{self._note}\n")
            sys.stderr.flush()
        else:
            log.debug("%s " + format, self.address_string(), *args)

    def _send(self, status: int, payload: dict) -> None:
        usage = payload.get("usage")
        if usage and getattr(self, "_started", None) is not None:
            self._note = (f" {payload['model']} {self._mode} {usage['prompt_tokens']}+{usage['completion_tokens']} "
                          f"tokens {payload['choices'][0]['finish_reason']} {time.perf_counter() - self._started:.2f} s")
        data = json.dumps(payload).encode("utf-8")
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def _error(self, status: int, message: str) -> None:
        kind = "invalid_request_error" if status < 500 else "server_error"
        self._send(status, {"error": {"message": message, "type": kind, "code": None}})

    def _drain(self, length: int) -> None:
        """Read a refused body off the socket (unparsed), so the client gets the answer rather than a reset."""
        if length > MAX_DRAIN:
            return
        while length > 0:
            chunk = self.rfile.read(min(length, 1 << 16))
            if not chunk:
                return
            length -= len(chunk)

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        if self.path.rstrip("/") in ("/health", "/v1/health"):
            self._send(200, {"status": "ok", "tokenizer": tokens.tokenizer_name()})
        elif self.path.rstrip("/") == "/v1/models":
            self._send(200, {"object": "list", "data": [{"id": "sim:ideal", "object": "model", "owned_by": "llmtamp"}]})
        else:
            self._error(404, f"no such path {self.path}")

    def do_POST(self) -> None:  # noqa: N802
        try:
            length = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            length = -1
        if length < 0:
            self.close_connection = True
            self._error(400, "bad Content-Length")
            return
        if length > MAX_BODY:
            self.close_connection = True
            self._drain(length)
            self._error(413, f"the request body of {length} bytes is over the simulator's {MAX_BODY // 2**20} MiB cap")
            return
        raw = self.rfile.read(length)
        if self.path.rstrip("/") not in ("/v1/chat/completions", "/chat/completions"):
            self._error(404, f"no such path {self.path}")
            return
        self._started, self._note = time.perf_counter(), ""
        try:
            body = json.loads(raw.decode("utf-8"))
            self._mode = "direct" if isinstance(body, dict) and body.get("reasoning_effort") in DIRECT_EFFORTS else "thinking"
            assert isinstance(self.server, SimHTTPServer)
            self._send(200, complete(body, self.server.planners))
        except (BrokenPipeError, ConnectionResetError):  # the client gave up waiting (e.g. its run's deadline)
            log.debug("the client hung up before its answer was sent")
            self.close_connection = True
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            self._error(400, f"the request body is not JSON: {exc}")
        except BadRequest as exc:
            self._error(exc.status, str(exc))
        except Exception as exc:  # noqa: BLE001 - one bad answer must not stop the server
            log.exception("answering failed")
            self._error(500, f"{type(exc).__name__}: {exc}")


class SimHTTPServer(ThreadingHTTPServer):
    """The HTTP server with the warm Fast Downward planners its PDDL answers borrow."""

    daemon_threads = True

    def __init__(self, address: tuple[str, int], handler: type[BaseHTTPRequestHandler], log_requests: bool = False):
        super().__init__(address, handler)
        self.planners = PlannerPool()
        self.log_requests = log_requests


def serve(host: str = "127.0.0.1", port: int = 0, parent: int | None = None, log_requests: bool = False) -> None:
    """Serve until SIGTERM/SIGINT or until `parent` exits; prints `listening on URL` once ready."""
    server = SimHTTPServer((host, port), Handler, log_requests)
    tokens.count("warm up")  # load the vocabulary before the first request
    print(f"listening on http://{host}:{server.server_address[1]}", flush=True)

    def stop(*_: Any) -> None:
        threading.Thread(target=server.shutdown, daemon=True).start()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    if parent:
        def watch() -> None:
            while True:
                time.sleep(1.0)
                try:
                    os.kill(parent, 0)
                except ProcessLookupError:
                    stop()
                    return
                except PermissionError:
                    pass
        threading.Thread(target=watch, daemon=True).start()
    try:
        server.serve_forever(poll_interval=0.2)
    finally:
        server.server_close()
        server.planners.close()
        sys.stdout.flush()
