"""`openai:` backend through the `openai` SDK (chat completions), for OpenAI and any compatible server.

DIRECT and THINKING map to reasoning effort for OpenAI reasoning models (gpt-5*, o*): `minimal` and
`medium` by default, both configurable. A `base_url` (argument or OPENAI_BASE_URL) points the same
backend at vLLM, Ollama or the llama.cpp server; such servers need no key, and a grammar constraint
is sent to them as the `grammar` field (llama.cpp server). `reasoning=True` sends the effort to a server whose
model name does not say it reasons (the simulator, `llmtamp.sim`, reads the mode from it). Reasoning text that a server returns
(`reasoning_content` or `reasoning`, or a leading <think> block) is kept as thoughts.

To the simulator (a `sim:` model) a request also says how often the run asked it before (`sim_repeat`, see
`Request.repeat`) and, under the virtual clock (`clock = "virtual"`), not to wait (`sim_clock`). Its answer
then carries the latency it drew (`sim_latency_s`); the part of it the exchange did not take is added to the run's
time base (timebase.py), and an answer that drew more than the request's timeout (cut to the run's time left)
is a timeout after that timeout's seconds, as a real wait would have been.
"""

from __future__ import annotations

import json
import os
import re
import time
from typing import Any

from llmtamp import timebase
from llmtamp.errors import ConfigError, ProviderError, TokenLimitError
from llmtamp.llm.base import EngineModel, split_thoughts
from llmtamp.llm.retry import TransientError, parse_retry_after
from llmtamp.llm.secrets import api_key, redact
from llmtamp.llm.types import ChatOptions, Completion, Request, Usage, estimate_tokens

_REASONING_MODELS = re.compile(r"^(gpt-5|o\d)")
_FINISH = {"stop": "stop", "length": "length", "content_filter": "safety", "tool_calls": "tool_calls"}


def _retry_after(headers: Any) -> float | None:
    if headers is None:
        return None
    ms = parse_retry_after(headers.get("retry-after-ms"), scale=0.001)
    return ms if ms is not None else parse_retry_after(headers.get("retry-after"))


class OpenAIModel(EngineModel):
    provider = "openai"

    def __init__(
        self,
        model: str,
        *,
        base_url: str | None = None,
        timeout_s: float = 300.0,
        direct_effort: str | None = "minimal",
        thinking_effort: str | None = "medium",
        reasoning: bool | None = None,
        **engine: Any,
    ):
        super().__init__(model, **engine)
        import openai

        from llmtamp.llm.bounded_http import BodyTooLarge, bounded_client, check_endpoint

        self._openai, self._body_too_large = openai, BodyTooLarge
        self.base_url = base_url or os.environ.get("OPENAI_BASE_URL") or None
        check_endpoint("openai", self.base_url, timeout_s)
        key = api_key("openai", required=self.base_url is None) or "no-key"
        self.timeout_s = timeout_s
        self.efforts = {"direct": direct_effort, "thinking": thinking_effort}
        self._reasoning = bool(_REASONING_MODELS.match(model)) if reasoning is None else reasoning
        try:
            self._client = openai.OpenAI(
                api_key=key, base_url=self.base_url, max_retries=0, timeout=timeout_s,
                http_client=bounded_client(follow_redirects=True),
            )
        except openai.OpenAIError as exc:
            raise ConfigError(redact(f"cannot create the OpenAI client: {exc}")) from None

    def settings(self, options: ChatOptions) -> dict[str, Any]:
        if options.grammar is not None and self.base_url is None:
            raise ConfigError("grammar constraints need an OpenAI-compatible server (set base_url)")
        return {
            "reasoning_effort": self.efforts[options.mode] if self._reasoning else None,
            "max_output_tokens": options.max_output_tokens,
            "json_schema": options.json_schema,
            "grammar": options.grammar,
        }

    def _call_kwargs(self, request: Request) -> dict[str, Any]:
        s = request.settings
        messages = [{"role": "system", "content": request.system}] if request.system else []
        messages += [{"role": r, "content": c} for r, c in request.messages]
        kwargs: dict[str, Any] = {"model": request.model, "messages": messages}
        if request.seed is not None:
            kwargs["seed"] = request.seed
        if s["reasoning_effort"] is not None:
            kwargs["reasoning_effort"] = s["reasoning_effort"]
        if s["max_output_tokens"] is not None:
            # reasoning models accept only max_completion_tokens; every compatible server knows max_tokens
            kwargs["max_completion_tokens" if self._reasoning else "max_tokens"] = s["max_output_tokens"]
        if s["json_schema"] is not None:
            kwargs["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": "answer", "schema": s["json_schema"]},
            }
        extra: dict[str, Any] = {}
        if s["grammar"] is not None:
            extra["grammar"] = s["grammar"]
        if self.simulated and request.repeat:
            extra["sim_repeat"] = request.repeat
        if self.simulated and self.clock == "virtual":
            extra["sim_clock"] = "virtual"
        if extra:
            kwargs["extra_body"] = extra
        return kwargs

    def complete(self, request: Request) -> Completion:
        oa = self._openai
        timeout = self.request_timeout(self.timeout_s)
        started = time.perf_counter()
        try:
            resp = self._client.chat.completions.create(**self._call_kwargs(request), timeout=timeout)
        except oa.APITimeoutError:
            raise TransientError("timeout", "request timed out") from None
        except oa.APIConnectionError as exc:
            if isinstance(exc.__cause__, self._body_too_large):
                raise TransientError("bad_response", str(exc.__cause__)) from None
            raise TransientError("network", f"connection failed: {exc.__cause__ or exc}") from None
        except oa.APIResponseValidationError as exc:
            raise TransientError("bad_response", f"invalid response body: {exc.message}", exc.status_code) from None
        except oa.APIStatusError as exc:
            raise self._status_error(exc) from None
        except (json.JSONDecodeError, ValueError) as exc:
            raise TransientError("bad_response", f"malformed response: {exc}") from None
        if self.simulated and self.clock == "virtual":
            self._pass_virtual_time(resp, timeout, time.perf_counter() - started)
        return self._parse(resp, request)

    def _pass_virtual_time(self, resp: Any, timeout: float, wall: float) -> None:
        """Add the simulated answer's latency, less the `wall` seconds the exchange took, to the run's time base;
        past `timeout` the answer is lost, as it would have been had the server waited."""
        drawn = (resp.model_extra or {}).get("sim_latency_s")
        if not isinstance(drawn, (int, float)) or isinstance(drawn, bool) or not 0 <= drawn < float("inf"):
            raise TransientError("bad_response", f"the simulator's answer has no latency (sim_latency_s={drawn!r})")
        if drawn > timeout:
            timebase.advance(timeout - wall)
            raise TransientError("timeout", f"request timed out (the simulated answer took {drawn:.1f} s, "
                                            f"over the {timeout:.1f} s left)")
        timebase.advance(drawn - wall)

    def _status_error(self, exc: Any) -> Exception:
        status, code = exc.status_code, getattr(exc, "code", None)
        message = f"HTTP {status}: {exc.message}"
        if status == 429:
            if code == "insufficient_quota":
                return ProviderError("quota", message, status)
            return TransientError("rate_limit", message, status, _retry_after(exc.response.headers))
        if status >= 500 or status in (408, 409):
            return TransientError("server", message, status, _retry_after(exc.response.headers))
        if status in (401, 403):
            return ProviderError("auth", message, status)
        if code == "context_length_exceeded":
            return TokenLimitError(f"provider rejected the prompt: {exc.message}")
        return ProviderError("bad_request", message, status)

    def _parse(self, resp: Any, request: Request) -> Completion:
        if not getattr(resp, "choices", None):
            raise TransientError("bad_response", "response has no choices")
        choice = resp.choices[0]
        message = choice.message
        text = message.content or ""
        extra = message.model_extra or {}
        thoughts = extra.get("reasoning_content") or extra.get("reasoning") or ""
        if not isinstance(thoughts, str):
            thoughts = json.dumps(thoughts)
        if not thoughts:
            thoughts, text = split_thoughts(text)
        usage = resp.usage
        if usage is not None:
            details = usage.completion_tokens_details
            reasoning = (details.reasoning_tokens or 0) if details is not None else 0
            tokens = Usage(usage.prompt_tokens or 0, reasoning, max(0, (usage.completion_tokens or 0) - reasoning))
        else:  # some compatible servers omit usage
            tokens = Usage(estimate_tokens(request.text_chars()), estimate_tokens(len(thoughts)), estimate_tokens(len(text)))
        finish = str(choice.finish_reason or "stop")
        if message.refusal:
            finish = "refusal"
        return Completion(text=text, thoughts=thoughts, usage=tokens, finish_reason=_FINISH.get(finish, finish), response_id=resp.id or "")

    def close(self) -> None:
        self._client.close()
