"""`llmtamp sim-server | estimate`: the simulated LLM, and budgets measured against it before a real study."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sim-server", help="serve the simulated LLM over the OpenAI chat-completions API")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="port (0: any free port; the URL is printed)")
    p.add_argument("--parent", type=int, help=argparse.SUPPRESS)  # stop when this process is gone
    p.set_defaults(handler=_serve)


def _serve(args: argparse.Namespace) -> int:
    from llmtamp.errors import ConfigError
    from llmtamp.sim.server import serve

    if not 0 <= args.port < 65536:
        raise ConfigError(f"--port: expected 0..65535, got {args.port}")
    try:
        serve(args.host, args.port, args.parent)
    except OSError as exc:
        raise ConfigError(f"sim-server: cannot listen on {args.host}:{args.port}: {exc.strerror}") from None
    return 0
