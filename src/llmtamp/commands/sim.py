"""`llmtamp sim-server | estimate`: the simulated LLM, and budgets measured against it before a real study."""

from __future__ import annotations

import argparse

from llmtamp.commands.arguments import host, path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sim-server", help="serve the simulated LLM over the OpenAI chat-completions API")
    p.add_argument("--host", default="127.0.0.1", type=host, help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="port (0: any free port; the URL is printed)")
    p.add_argument("--log-requests", action="store_true",
                   help="one line per request on stderr: client, request, status, model, mode, tokens, seconds")
    p.add_argument("--parent", type=int, help=argparse.SUPPRESS)  # stop when this process is gone
    p.set_defaults(handler=_serve)
    register_estimate(subparsers)


def _serve(args: argparse.Namespace) -> int:
    from llmtamp.errors import ConfigError
    from llmtamp.sim.server import serve

    if not 0 <= args.port < 65536:
        raise ConfigError(f"--port: expected 0..65535, got {args.port}")
    try:
        serve(args.host, args.port, args.parent, log_requests=args.log_requests)
    except OSError as exc:
        raise ConfigError(f"sim-server: cannot listen on {args.host}:{args.port}: {exc.strerror}") from None
    return 0


def register_estimate(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("estimate", help="tokens, calls, dollars and time of a sweep, from a sample run on the simulator")
    p.add_argument("spec", type=path, help="sweep spec (TOML)")
    p.add_argument("--model", required=True, help="the real model to price, e.g. gemini:gemini-2.5-flash")
    p.add_argument("--sim", help="the simulated model that answers the sample (default: modest error rates)")
    p.add_argument("--seeds", type=int, default=2, help="seeds sampled per configuration (default 2)")
    p.add_argument("--latency", type=float, default=0.0, metavar="S",
                   help="the real provider's seconds per call, added to each call's time (default 0)")
    p.add_argument("--workers", type=int, help="concurrent sample runs (default: the spec's workers)")
    p.add_argument("--json", action="store_true", help="print the estimate as JSON")
    p.set_defaults(handler=_estimate)


def _estimate(args: argparse.Namespace) -> int:
    import json

    from llmtamp.experiments.spec import load_spec
    from llmtamp.llm.models import parse_spec
    from llmtamp.experiments.budget import DEFAULT_SIM, estimate

    parse_spec(args.model)
    result = estimate(load_spec(args.spec), args.model, sim=args.sim or DEFAULT_SIM, seeds=args.seeds,
                      latency_s=args.latency, workers=args.workers)
    if args.json:
        print(json.dumps(result.to_json(), indent=1))
        return 0
    from rich.console import Console
    from rich.table import Table

    def money(v: float | None) -> str:
        return "unknown price" if v is None else f"${v:,.2f}"

    table = Table(title=f"Estimate for {args.model} (sample answered by {result.sim}, {args.latency:g} s a call)")
    for col in ("planner", "domain", "runs", "sampled", "solved", "calls/run", "input/run", "thinking/run",
                "output/run", "$/run", "$ total", "wall s/run"):
        table.add_column(col, justify="left" if col in ("planner", "domain") else "right")
    for c in result.configs:
        table.add_row(c.planner, c.domain, str(c.runs), str(c.sampled), str(c.solved), f"{c.calls:.1f}",
                      f"{c.input:,.0f}", f"{c.thinking:,.0f}", f"{c.output:,.0f}",
                      "-" if c.dollars is None else f"{c.dollars:.4f}", money(c.total_dollars()), f"{c.wall_s:.1f}")
    t = result.totals()
    console = Console(width=None if Console().is_terminal else 200)
    console.print(table)
    console.print(f"Total: {t['runs']} runs, {t['calls']:,.0f} calls, {t['input_tokens']:,.0f} input + "
                  f"{t['thinking_tokens']:,.0f} thinking + {t['output_tokens']:,.0f} output tokens, "
                  f"{money(t['dollars'])}, about {(t['wall_s'] or 0.0) / 3600:.2f} h wall time on {result.workers} worker(s).")
    console.print("Measured on the simulated LLM: its answer lengths and error rates, SmolLM2's token counts; a real "
                  "model's differ, and quota waits are not included.")
    return 0
