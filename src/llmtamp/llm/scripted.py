"""`scripted:` backend: answers come from a list, a per-role dict of lists, or a Python callable.

For tests and demos of the LLM planners without any model. Usage is estimated at 4 characters a
token (input: the system prompt plus all messages; output/thinking: the answer and its thoughts).

JSON file format for `scripted:<file.json>`:

* a list of answers, consumed in order by every chat of every role: `["answer 1", "answer 2"]`;
* or an object mapping roles to lists, with an optional `"default"` list used for roles that are
  not named or whose own list has run out:
  `{"pddl": ["--Plan--:\\n(move a b)"], "sampling": ["Placements:\\n(0, 0.0, 0.1, 0.2)"]}`.

An answer is a string, or an object `{"text": "...", "thoughts": "..."}` to script thoughts too.
A callable responder is `(role, system, messages) -> str | {"text", "thoughts"}` with messages a list
of `{"role": "user"|"assistant", "content": str}` ending with the new user turn. Running out of
scripted answers is ProviderError kind `script_exhausted`.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any, Callable, Union

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.llm.base import EngineModel
from llmtamp.llm.types import ROLES, ChatOptions, Completion, Request, Usage, estimate_tokens
from llmtamp.text import without_bom

Answer = Union[str, dict]
Responder = Union[list, dict, Callable[[str, str, list], Answer]]


def _check_answer(answer: Any, where: str) -> Answer:
    if isinstance(answer, str):
        return answer
    if isinstance(answer, dict) and isinstance(answer.get("text"), str) and isinstance(answer.get("thoughts", ""), str):
        return answer
    raise ConfigError(f"{where}: a scripted answer must be a string or {{'text': str, 'thoughts': str}}")


def load_script(path: str | Path) -> Responder:
    """Read and validate a scripted-answers JSON file (format in the module docstring)."""
    p = Path(path)
    try:
        data = json.loads(without_bom(p.read_text(encoding="utf-8")))
    except OSError as exc:
        raise ConfigError(f"cannot read scripted answers {p}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a UTF-8 text file (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    return _validate(data, str(p))


def _validate(data: Any, where: str) -> Responder:
    if isinstance(data, list):
        return [_check_answer(a, where) for a in data]
    if isinstance(data, dict):
        unknown = set(data) - set(ROLES) - {"default"}
        if unknown:
            raise ConfigError(f"{where}: unknown roles {sorted(unknown)} (roles: {ROLES}, plus 'default')")
        out: dict[str, list] = {}
        for role, answers in data.items():
            if not isinstance(answers, list):
                raise ConfigError(f"{where}: answers for role {role!r} must be a list")
            out[role] = [_check_answer(a, f"{where} [{role}]") for a in answers]
        return out
    raise ConfigError(f"{where}: scripted answers must be a list or an object of role -> list")


class ScriptedModel(EngineModel):
    """A ChatModel whose answers are scripted; see the module docstring for the responder forms."""

    provider = "scripted"

    def __init__(self, responder: Responder, *, name: str = "script", **engine: Any):
        super().__init__(name, **engine)
        self._callable = responder if callable(responder) else None
        self._queues: dict[str, list] = {}
        if not callable(responder):
            validated: Any = _validate(responder, f"scripted:{name}")  # a list or a role -> list table
            self._queues = {"*": list(validated)} if isinstance(validated, list) else {k: list(v) for k, v in validated.items()}
        self._lock = threading.Lock()

    def settings(self, options: ChatOptions) -> dict[str, Any]:
        return {"role": options.role, "max_output_tokens": options.max_output_tokens}

    def _next(self, role: str) -> Answer:
        with self._lock:
            for name in ("*", role, "default"):
                queue = self._queues.get(name)
                if queue:
                    return queue.pop(0)
        raise ProviderError("script_exhausted", f"no scripted answers left for role {role!r}")

    def complete(self, request: Request) -> Completion:
        role = request.settings["role"]
        if self._callable is not None:
            messages = [{"role": r, "content": c} for r, c in request.messages]
            answer = _check_answer(self._callable(role, request.system, messages), f"scripted:{self.model}")
        else:
            answer = self._next(role)
        text, thoughts = (answer, "") if isinstance(answer, str) else (answer["text"], answer.get("thoughts", ""))
        usage = Usage(estimate_tokens(request.text_chars()), estimate_tokens(len(thoughts)), estimate_tokens(len(text)))
        return Completion(text=text, thoughts=thoughts, usage=usage, finish_reason="stop", response_id="")
