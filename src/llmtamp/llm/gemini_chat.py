"""`gemini:` backend through the `google-genai` SDK (generateContent; history resent each turn).

DIRECT and THINKING follow the paper: Gemini 2.5 models run DIRECT with a thinking budget of 0
(2.5 Pro cannot go below 128) and THINKING with the dynamic budget and thought summaries; Gemini 3
models use their thinking level, the lowest one for DIRECT (`minimal` on Flash, `low` otherwise)
and `high` for THINKING. Older models get no thinking configuration. `base_url` (argument or
GEMINI_BASE_URL) redirects the SDK, e.g. to a proxy or the tests' fake server.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

from llmtamp.errors import ConfigError, ProviderError, TokenLimitError
from llmtamp.llm.base import EngineModel
from llmtamp.llm.retry import TransientError, parse_retry_after
from llmtamp.llm.secrets import api_key, redact
from llmtamp.llm.types import ChatOptions, Completion, Request, Usage

_FINISH = {"stop": "stop", "max_tokens": "length", "safety": "safety", "recitation": "safety", "prohibited_content": "safety"}
_DELAY = re.compile(r"^([\d.]+)s$")


def thinking_settings(model: str, mode: str) -> dict[str, Any] | None:
    """The ThinkingConfig fields for a model and mode (None: send no thinking configuration)."""
    if model.startswith("gemini-3"):
        if mode == "direct":
            return {"thinking_level": "minimal" if "flash" in model else "low"}
        return {"thinking_level": "high", "include_thoughts": True}
    if model.startswith("gemini-2.5"):
        if mode == "direct":
            return {"thinking_budget": 128 if "pro" in model else 0, "include_thoughts": False}
        return {"include_thoughts": True}
    return None


def _retry_delay(details: Any) -> float | None:
    """retryDelay of a google.rpc.RetryInfo in an error body, e.g. {"retryDelay": "37s"}."""
    try:
        items = details["error"]["details"]
    except (KeyError, TypeError):
        return None
    for item in items if isinstance(items, list) else []:
        if isinstance(item, dict) and str(item.get("@type", "")).endswith("RetryInfo"):
            m = _DELAY.match(str(item.get("retryDelay", "")))
            if m:
                return parse_retry_after(m.group(1))
    return None


def _name(value: Any) -> str:
    """An SDK enum member's name in lower case; unknown values arrive as plain strings."""
    return str(getattr(value, "name", value)).lower()


class GeminiModel(EngineModel):
    provider = "gemini"

    def __init__(self, model: str, *, base_url: str | None = None, timeout_s: float = 300.0, **engine: Any):
        super().__init__(model, **engine)
        from google import genai
        from google.genai import errors, types

        import httpx2

        from llmtamp.llm.bounded_http import BodyTooLarge, bounded_client, check_endpoint

        self._types, self._errors, self._httpx, self._body_too_large = types, errors, httpx2, BodyTooLarge
        self.timeout_s = timeout_s
        self.base_url = base_url or os.environ.get("GEMINI_BASE_URL") or None
        check_endpoint("gemini", self.base_url, timeout_s)
        key = api_key("gemini", required=self.base_url is None) or "no-key"
        options = types.HttpOptions(
            base_url=self.base_url, timeout=int(timeout_s * 1000), retry_options=None, httpx_client=bounded_client()
        )
        try:
            self._client = genai.Client(api_key=key, http_options=options)
        except Exception as exc:  # the SDK raises plain ValueError for bad settings
            raise ConfigError(redact(f"cannot create the Gemini client: {exc}")) from None

    def settings(self, options: ChatOptions) -> dict[str, Any]:
        if options.grammar is not None:
            raise ConfigError("Gemini does not take grammar constraints; use a JSON schema")
        return {
            "thinking": thinking_settings(self.model, options.mode),
            "max_output_tokens": options.max_output_tokens,
            "json_schema": options.json_schema,
        }

    def _config(self, request: Request) -> Any:
        t, s = self._types, request.settings
        return t.GenerateContentConfig(
            system_instruction=request.system or None,
            thinking_config=t.ThinkingConfig(**s["thinking"]) if s["thinking"] is not None else None,
            seed=request.seed,
            max_output_tokens=s["max_output_tokens"],
            response_mime_type="application/json" if s["json_schema"] is not None else None,
            response_json_schema=s["json_schema"],
            # per request: the run's time left caps the client's timeout
            http_options=t.HttpOptions(timeout=max(1, int(self.request_timeout(self.timeout_s) * 1000))),
        )

    def complete(self, request: Request) -> Completion:
        t = self._types
        contents = [
            t.Content(role="model" if r == "assistant" else "user", parts=[t.Part(text=c)]) for r, c in request.messages
        ]
        try:
            resp = self._client.models.generate_content(model=request.model, contents=contents, config=self._config(request))
        except self._errors.APIError as exc:
            raise self._status_error(exc) from None
        except self._httpx.TimeoutException:
            raise TransientError("timeout", "request timed out") from None
        except self._body_too_large as exc:
            raise TransientError("bad_response", str(exc)) from None
        except self._httpx.TransportError as exc:
            raise TransientError("network", f"connection failed: {type(exc).__name__}: {exc}") from None
        except (json.JSONDecodeError, ValueError) as exc:
            raise TransientError("bad_response", f"malformed response: {exc}") from None
        return self._parse(resp)

    def _status_error(self, exc: Any) -> Exception:
        status = int(exc.code or 0)
        message = f"HTTP {status} {exc.status or ''}: {exc.message or ''}".strip()
        headers = getattr(exc.response, "headers", None)
        retry_after = parse_retry_after(headers.get("retry-after")) if headers is not None else None
        if status == 429:
            return TransientError("rate_limit", message, status, retry_after or _retry_delay(exc.details))
        if status >= 500 or status == 408:
            return TransientError("server", message, status, retry_after)
        if status in (401, 403):
            return ProviderError("auth", message, status)
        if status == 400 and "token" in str(exc.message).lower() and "exceed" in str(exc.message).lower():
            return TokenLimitError(f"provider rejected the prompt: {exc.message}")
        return ProviderError("bad_request", message, status)

    def _parse(self, resp: Any) -> Completion:
        meta = resp.usage_metadata
        usage = Usage(
            (meta.prompt_token_count or 0) if meta else 0,
            (meta.thoughts_token_count or 0) if meta else 0,
            (meta.candidates_token_count or 0) if meta else 0,
        )
        if not resp.candidates:
            feedback = resp.prompt_feedback
            reason = _name(feedback.block_reason) if feedback is not None and feedback.block_reason else "empty"
            return Completion(text="", usage=usage, finish_reason=f"blocked:{reason}", response_id=resp.response_id or "")
        candidate = resp.candidates[0]
        parts = candidate.content.parts if candidate.content is not None and candidate.content.parts else []
        text = "".join(p.text for p in parts if p.text and not p.thought)
        thoughts = "".join(p.text for p in parts if p.text and p.thought)
        finish = _name(candidate.finish_reason) if candidate.finish_reason is not None else "stop"
        return Completion(text=text, thoughts=thoughts, usage=usage, finish_reason=_FINISH.get(finish, finish), response_id=resp.response_id or "")

    def close(self) -> None:
        self._client.close()
