"""Token counts of prompts and answers: SmolLM2's tokenizer (the embedded model's vocabulary, loaded alone,
without weights, through llama-cpp) when it is installed, else the 4-characters-a-token estimate.

A chat prompt counts its messages' tokens plus 4 per message (role markers), as chat templates add about that.
"""

from __future__ import annotations

import atexit
import os
import threading
from functools import cache, lru_cache
from typing import Any

from llmtamp.llm.types import estimate_tokens

PER_MESSAGE = 4
_lock = threading.Lock()


@cache
def _vocab() -> Any:
    try:
        from llama_cpp import Llama

        from llmtamp.llm.local import bundled_path

        path = str(bundled_path("smollm2-135m"))
        saved = os.dup(2)
        try:  # llama.cpp prints a context-size warning on stderr even when not verbose
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 2)
                vocab = Llama(model_path=path, vocab_only=True, verbose=False)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        atexit.register(vocab.close)  # freed before the interpreter tears llama-cpp down
        return vocab
    except Exception:  # noqa: BLE001 - no llama-cpp or no bundled model: fall back to the estimate
        return None


@lru_cache(maxsize=1024)
def count(text: str) -> int:
    """Cached: every turn of a chat sends its earlier messages again (a task prompt can be 60 KB)."""
    vocab = _vocab()
    if vocab is None or not text:
        return estimate_tokens(len(text))
    with _lock:
        return len(vocab.tokenize(text.encode("utf-8"), add_bos=False, special=False))


def prompt_tokens(messages: list[dict]) -> int:
    return sum(count(m["content"]) + PER_MESSAGE for m in messages)


def tokenizer_name() -> str:
    return "smollm2-135m" if _vocab() is not None else "estimate (4 characters a token)"
