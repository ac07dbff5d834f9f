"""`llmtamp llm ask`: one question to any backend, for checking keys, servers, caches and models.

Exit codes: 0 answered, 2 bad arguments (a malformed model spec, a missing API key), 3 the provider failed
after its retries (one classified line on stderr: `provider error: KIND: ...`). The whole question
(opening the model, every attempt, retry and rate-limit wait) is bounded by `--time-limit`: by default
HOSTED_TIME_LIMIT_S for openai:/gemini: models, so a server that drips its answer or asks to wait without end
gives a `timeout` line then, and LOCAL_TIME_LIMIT_S for in-process models, whose time is their own compute.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from llmtamp.commands.arguments import path
from llmtamp.vocabulary import CacheMode, Mode, TokenProtocol, names

HOSTED_TIME_LIMIT_S = 20.0  # a check of a key or server, not a long thinking answer: raise it for those
LOCAL_TIME_LIMIT_S = 300.0  # the embedded model reads prompts at ~100 tokens/s on 2 cores


def register(subparsers: argparse._SubParsersAction) -> None:
    llm = subparsers.add_parser("llm", help="talk to LLM backends")
    llm_sub = llm.add_subparsers(dest="llm_command", metavar="ACTION")
    llm.set_defaults(handler=lambda args: (llm.print_help(), 2)[1])
    ask = llm_sub.add_parser("ask", help="send one prompt and print the answer",
                             epilog="exit codes: 0 answered, 2 bad arguments (model spec, missing API key), "
                                    "3 provider error (one line: provider error: KIND: ...)")
    ask.add_argument("prompt", metavar="PROMPT", help="the user message")
    ask.add_argument("--model", required=True, help="provider:model, e.g. gemini:gemini-2.5-flash, openai:gpt-5-mini, local:smollm2-135m, scripted:answers.json, sim:ideal")
    ask.add_argument("--mode", choices=names(Mode), default="direct")
    ask.add_argument("--system", default="", help="system prompt")
    ask.add_argument("--cache", type=path, metavar="FILE", help="SQLite record/replay cache")
    ask.add_argument("--cache-mode", choices=names(CacheMode), default=None, help="default: auto when --cache is given")
    ask.add_argument("--base-url", help="OpenAI-compatible or Gemini endpoint (default: OPENAI_BASE_URL / GEMINI_BASE_URL or the provider's)")
    ask.add_argument("--seed", type=int)
    ask.add_argument("--max-output-tokens", type=int)
    ask.add_argument("--token-protocol", choices=names(TokenProtocol), default="paper", help="what an emulated token limit does")
    ask.add_argument("--timeout", type=float, help="seconds per HTTP request (hosted backends)")
    ask.add_argument("--time-limit", type=float, metavar="S",
                     help=f"seconds the whole question may take, retries and waits included, then a one-line timeout "
                          f"error (default {HOSTED_TIME_LIMIT_S:g} for openai:/gemini: models, raise it for long THINKING "
                          f"answers; {LOCAL_TIME_LIMIT_S:g} for local ones)")
    ask.add_argument("--json", action="store_true", help="print text, thoughts, usage, latency and model as JSON")
    ask.set_defaults(handler=_ask)


def _ask(args: argparse.Namespace) -> int:
    from llmtamp.errors import ConfigError, ProviderError, TokenLimitError
    from llmtamp.experiments.spec import MAX_SECONDS
    from llmtamp.llm import ResponseCache
    from llmtamp.model_specs import check_model, open_model
    from llmtamp.llm.secrets import redact

    started = time.monotonic()
    hosted = args.model.split(":", 1)[0] in ("openai", "gemini")
    if args.time_limit is None:
        args.time_limit = HOSTED_TIME_LIMIT_S if hosted else LOCAL_TIME_LIMIT_S
    if not (math.isfinite(args.time_limit) and 0 < args.time_limit <= MAX_SECONDS):
        raise ConfigError(f"--time-limit must be positive and at most {MAX_SECONDS:g} s, got {args.time_limit}")
    check_model(args.model, args.base_url)  # a malformed spec or a missing key is bad input (exit 2)

    if args.cache_mode not in (None, "off") and not args.cache:
        raise ConfigError(f"--cache-mode {args.cache_mode} needs --cache FILE")
    if args.max_output_tokens is not None and args.max_output_tokens < 1:
        raise ConfigError("--max-output-tokens must be positive")
    cache = ResponseCache(args.cache, args.cache_mode or "auto") if args.cache else None
    if args.timeout is not None and not hosted:
        raise ConfigError("--timeout applies to openai: and gemini: models")
    options = {"timeout_s": args.timeout} if args.timeout is not None else {}
    try:
        model = open_model(args.model, base_url=args.base_url, cache=cache, protocol=args.token_protocol, **options)
        model.deadline = started + args.time_limit
        chat = model.start_chat(args.system, mode=args.mode, seed=args.seed, max_output_tokens=args.max_output_tokens, role="pddl")
        reply = chat.send(args.prompt)
    except (ProviderError, TokenLimitError) as exc:
        detail = str(exc) if isinstance(exc, ProviderError) else f"token_limit: {exc}"
        if isinstance(exc, ProviderError) and exc.kind == "timeout":
            detail += f" (llm ask's --time-limit is {args.time_limit:g} s)"
        print(redact(f"provider error: {detail}").replace("\n", " "), file=sys.stderr)
        return 3
    finally:
        if cache is not None:
            cache.close()
    if args.json:
        out = {
            "text": reply.text,
            "thoughts": reply.thoughts,
            "usage": reply.usage.to_dict(),
            "latency_s": reply.latency_s,
            "model": model.spec,
        }
        print(json.dumps(out, ensure_ascii=False))
    else:
        print(reply.text)
    model.close()
    return 0
