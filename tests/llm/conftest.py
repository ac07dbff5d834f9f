"""Shared fixtures: a fake provider HTTP server that speaks enough of the OpenAI chat-completions and
Gemini generateContent REST formats for the real SDK clients, plus fake keys and a no-wait retry policy."""

from __future__ import annotations

import json
import random
import threading
import time
from collections import deque
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest

from llmtamp.llm import RetryPolicy

OPENAI_SECRET = "sk-test-OPENAI-5f3a9c1d7e2b4a68"
GEMINI_SECRET = "AIzaTEST-GEMINI-8d1e4b7c2a9f3e60"


def _words(text: str) -> int:
    return len(text.split())


class FakeProvider:
    """A local stand-in for the OpenAI and Gemini REST APIs.

    Each request pops the next scripted behaviour (or answers normally when none is left):
    {"kind": "ok", "text": ..., "thoughts": ...}, {"kind": "status", "code": 429, "headers": {...},
    "body": {...}}, {"kind": "malformed"}, {"kind": "truncated"}, {"kind": "slow", "delay": s},
    {"kind": "blocked"}, and the stalling kinds {"kind": "drip", "delay": s} (headers, then one body byte every
    0.2 s for `delay` s, default 60), {"kind": "drip_headers"} (the status line, then one header byte every 0.2 s) and
    {"kind": "endless"} (a 64 MiB body of blanks without Content-Length). The normal answer is
    "echo: <last user text>". Every request is recorded.
    """

    def __init__(self) -> None:
        self.script: deque[dict[str, Any]] = deque()
        self.requests: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        provider = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: Any) -> None:  # keep test output clean
                pass

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length", "0"))
                raw = self.rfile.read(length)
                body = json.loads(raw or b"{}")
                with provider._lock:
                    provider.requests.append({"path": self.path, "headers": {k.lower(): v for k, v in self.headers.items()}, "body": body})
                    step = provider.script.popleft() if provider.script else {"kind": "ok"}
                provider._respond(self, body, step)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}"

    def then(self, *steps: dict[str, Any]) -> "FakeProvider":
        self.script.extend(steps)
        return self

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()

    # --- answers ---------------------------------------------------------------------------------
    def _respond(self, h: BaseHTTPRequestHandler, body: dict[str, Any], step: dict[str, Any]) -> None:
        kind = step["kind"]
        gemini = ":generateContent" in h.path
        if kind == "slow":
            time.sleep(step.get("delay", 1.0))
            kind = "ok"
        try:
            if kind in ("drip", "drip_headers", "endless"):
                self._stall(h, kind, step.get("delay", 60.0))
            elif kind == "status":
                self._send(h, step["code"], json.dumps(step.get("body") or self._error_body(gemini, step["code"])).encode(), step.get("headers", {}))
            elif kind == "malformed":
                self._send(h, 200, b'{"id": "x", "choices": [ {"mess', {})
            elif kind == "truncated":
                payload = json.dumps(self._answer(gemini, body, step)).encode()
                h.send_response(200)
                h.send_header("Content-Type", "application/json")
                h.send_header("Content-Length", str(len(payload)))
                h.end_headers()
                h.wfile.write(payload[: len(payload) // 3])
                h.wfile.flush()
                h.close_connection = True
                h.connection.shutdown(2)
            elif kind == "blocked":
                block = {"promptFeedback": {"blockReason": "SAFETY"}, "usageMetadata": {"promptTokenCount": 3}, "responseId": "blk"}
                self._send(h, 200, json.dumps(block).encode(), {})
            else:
                self._send(h, 200, json.dumps(self._answer(gemini, body, step)).encode(), {})
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass  # the client gave up (timeout tests)

    @staticmethod
    def _stall(h: BaseHTTPRequestHandler, kind: str, drip_s: float) -> None:
        """Answers that never finish in time; each gives up after 60 s (a drip after `drip_s`) so a failing test
        cannot hang."""
        h.close_connection = True
        if kind == "drip_headers":
            h.wfile.write(b"HTTP/1.1 200 OK\r\n")
            for _ in range(300):
                h.wfile.write(b"X")
                h.wfile.flush()
                time.sleep(0.2)
            return
        h.send_response(200)
        h.send_header("Content-Type", "application/json")
        h.end_headers()
        if kind == "drip":
            for _ in range(int(drip_s / 0.2)):
                h.wfile.write(b" ")
                h.wfile.flush()
                time.sleep(0.2)
        else:
            for _ in range(1024):
                h.wfile.write(b" " * 65536)

    @staticmethod
    def _send(h: BaseHTTPRequestHandler, code: int, payload: bytes, headers: dict[str, str]) -> None:
        h.send_response(code)
        h.send_header("Content-Type", "application/json")
        h.send_header("Content-Length", str(len(payload)))
        for k, v in headers.items():
            h.send_header(k, v)
        h.end_headers()
        h.wfile.write(payload)

    @staticmethod
    def _error_body(gemini: bool, code: int) -> dict[str, Any]:
        status = {429: "RESOURCE_EXHAUSTED", 500: "INTERNAL", 401: "UNAUTHENTICATED", 400: "INVALID_ARGUMENT"}.get(code, "UNKNOWN")
        if gemini:
            return {"error": {"code": code, "message": f"fake {status}", "status": status}}
        return {"error": {"message": f"fake {status}", "type": status.lower(), "code": None}}

    @staticmethod
    def _answer(gemini: bool, body: dict[str, Any], step: dict[str, Any]) -> dict[str, Any]:
        if gemini:
            texts = [p.get("text", "") for c in body.get("contents", []) for p in c.get("parts", [])]
            system = " ".join(p.get("text", "") for p in (body.get("systemInstruction") or {}).get("parts", []))
            last = body["contents"][-1]["parts"][0]["text"]
            thinking = (body.get("generationConfig") or {}).get("thinkingConfig") or {}
            wants = thinking.get("includeThoughts", thinking.get("include_thoughts"))  # the API takes both spellings
            thoughts = step.get("thoughts", "I considered the question." if wants else "")
        else:
            texts = [m["content"] for m in body["messages"]]
            system = ""
            last = body["messages"][-1]["content"]
            thoughts = step.get("thoughts", "")
        text = step.get("text", f"echo: {last}")
        n_in = _words(system) + sum(_words(t) for t in texts)
        n_think = _words(thoughts) + (7 if not gemini and body.get("reasoning_effort") not in (None, "minimal") else 0)
        if gemini:
            parts = ([{"text": thoughts, "thought": True}] if thoughts else []) + [{"text": text}]
            return {
                "candidates": [{"content": {"role": "model", "parts": parts}, "finishReason": "STOP", "index": 0}],
                "usageMetadata": {
                    "promptTokenCount": n_in,
                    "candidatesTokenCount": _words(text),
                    "thoughtsTokenCount": n_think,
                    "totalTokenCount": n_in + _words(text) + n_think,
                },
                "modelVersion": "fake",
                "responseId": f"gem-{random.randrange(10**9)}",
            }
        message: dict[str, Any] = {"role": "assistant", "content": text}
        if thoughts:
            message["reasoning_content"] = thoughts
        return {
            "id": f"chatcmpl-{random.randrange(10**9)}",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": body["model"],
            "choices": [{"index": 0, "message": message, "finish_reason": step.get("finish", "stop")}],
            "usage": {
                "prompt_tokens": n_in,
                "completion_tokens": _words(text) + n_think,
                "total_tokens": n_in + _words(text) + n_think,
                "completion_tokens_details": {"reasoning_tokens": n_think},
            },
        }


@pytest.fixture
def fake_provider():
    server = FakeProvider()
    yield server
    server.close()


@pytest.fixture
def keys(monkeypatch):
    """Distinctive fake keys in the environment (and no stray real ones)."""
    for name in ("OPENAI_API_KEY", "GEMINI_API_KEY", "GOOGLE_API_KEY", "OPENAI_BASE_URL", "GEMINI_BASE_URL"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OPENAI_API_KEY", OPENAI_SECRET)
    monkeypatch.setenv("GEMINI_API_KEY", GEMINI_SECRET)
    return {"openai": OPENAI_SECRET, "gemini": GEMINI_SECRET}


@pytest.fixture
def no_wait_retry():
    """The real retry policy, with its sleeps recorded instead of slept."""
    slept: list[float] = []
    policy = RetryPolicy(rate_limit_retries=3, transient_retries=2, base_delay_s=0.5, sleep=slept.append, rng=random.Random(0))
    policy.slept = slept  # type: ignore[attr-defined]
    return policy
