"""LLM backends behind one ChatModel protocol: Gemini, OpenAI (and compatible servers), an embedded
local model, and scripted answers; with record/replay, emulated token limits, accounting, transcripts.

Example::

    from llmtamp.llm import ResponseCache, open_model

    model = open_model("local:smollm2-135m", cache=ResponseCache("llm.sqlite", "auto"))
    chat = model.start_chat("You are a task planner.", mode="direct", seed=0, max_output_tokens=64, role="pddl")
    reply = chat.send("Plan: move the red block onto the plate.")
    print(reply.text, reply.usage.input, reply.latency_s, reply.cached)
    model.save_transcripts("out/chats")        # chat_000_pddl.json / .txt
    counters = model.ledger.counters()         # RunRecord tokens_{role}_{kind}
    model.ledger.llm_calls, model.ledger.llm_time_s, model.ledger.quota_wait_s, model.ledger.cost_usd()

For planner tests, answer dynamically without any model::

    model = ScriptedModel(lambda role, system, messages: "--Plan--:\\n(move r q0 q1)")
    model = ScriptedModel({"pddl": ["first answer", "second answer"], "sampling": ["..."]})

A hosted model hitting its emulated limit raises TokenLimitError under protocol "paper" (the run
ends as token_limit); under "patient" the wait is emulated and reported as quota_wait_s. Provider
failures that survive the retries raise ProviderError with a kind (rate_limit, server, network,
timeout, auth, bad_request, bad_response, cache_miss, ...). Keys come only from the environment.
"""

from llmtamp.llm.accounting import PRICES, Price, TokenLedger, price_for
from llmtamp.llm.base import EngineChat, EngineModel
from llmtamp.llm.cache import CACHE_MODES, ResponseCache
from llmtamp.llm.limits import PROTOCOLS, ProviderLimits
from llmtamp.llm.models import PROVIDERS, open_model, parse_spec
from llmtamp.llm.ratelimit import SharedTokenBucket
from llmtamp.llm.retry import RetryPolicy
from llmtamp.llm.scripted import ScriptedModel, load_script
from llmtamp.llm.types import MODES, ROLES, Chat, ChatModel, Reply, Usage

__all__ = [
    "CACHE_MODES",
    "MODES",
    "PRICES",
    "PROTOCOLS",
    "PROVIDERS",
    "ROLES",
    "Chat",
    "ChatModel",
    "EngineChat",
    "EngineModel",
    "Price",
    "ProviderLimits",
    "Reply",
    "ResponseCache",
    "RetryPolicy",
    "ScriptedModel",
    "SharedTokenBucket",
    "TokenLedger",
    "Usage",
    "load_script",
    "open_model",
    "parse_spec",
    "price_for",
]
