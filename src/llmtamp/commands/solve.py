"""`llmtamp solve`, `llmtamp show` and `llmtamp planners`: one run on a benchmark domain, its pictures, the names.

`solve --json` prints the run record (`llmtamp.runs.execute`, the same a sweep stores: outcome, times,
every counter, flops_estimate, cost_usd, code_version, profile, settings_json) plus `plan` (action
strings with values) and `cost`. Exit code 0 when solved, 1 otherwise, 2 on bad input (found before the run
starts: planner, domain, seed, limit, settings, model spec, API key, cache).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from llmtamp.commands.arguments import path
from llmtamp.errors import ConfigError
from llmtamp.settings import RunSettings, known_keys, make_settings
from llmtamp.settings.profiles import DEFAULT_PROFILE, PROFILES
from llmtamp.vocabulary import CacheMode, TokenProtocol, names

if TYPE_CHECKING:
    from llmtamp.identity import DomainId


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "solve", help="solve a benchmark domain instance with a planner",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="settings (--set KEY=VALUE; a bare field name works where it is unique):\n  " + "\n  ".join(known_keys()),
    )
    p.add_argument("domain", help="blocked, packing-K or rovers-K")
    p.add_argument("--planner", default="adaptive", help="e.g. adaptive, bilevel, adaptive-direct-pddl (see `llmtamp planners`)")
    p.add_argument("--model", default="none", help="LLM for LLM planners, e.g. local:smollm2-135m, gemini:gemini-2.5-flash")
    p.add_argument("--seed", type=int, default=0, help="fixes the layout and all sampling (default 0)")
    p.add_argument("--time-limit", type=float, default=300.0, metavar="T", help="seconds (default 300)")
    p.add_argument("--out", default=None, type=path, metavar="DIR", help="write the event log, transcripts, plan and pictures here")
    p.add_argument("--cache", default=None, type=path, metavar="FILE",
                   help="LLM record/replay cache (SQLite); without --cache-mode it is used in mode auto")
    p.add_argument("--cache-mode", default=None, choices=names(CacheMode),
                   help="LLM cache mode (the same as --set llm.cache_mode=MODE; default: auto with --cache, else off)")
    p.add_argument("--token-protocol", default=None, choices=names(TokenProtocol),
                   help="paper: a provider token limit ends the run as token_limit; patient: wait it out "
                        "(the same as --set llm.token_protocol=P; default paper)")
    p.add_argument("--profile", default=DEFAULT_PROFILE, choices=tuple(PROFILES),
                   help=f"settings profile (default {DEFAULT_PROFILE}: this project's behaviour; paper: the paper's protocol)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="override one setting, e.g. --set engine.search_sample_ratio=2 --set llm.max_rounds=3 "
                        "(repeatable; every key is listed below)")
    p.add_argument("--json", action="store_true", help="print the run as one JSON object")
    p.add_argument("-v", "--progress", action="store_true",
                   help="live progress on stderr: one line per engine iteration (complexity, skeletons, planner, "
                        "stream and LLM calls, tokens, elapsed) and a heartbeat line after 10 s without one")
    p.set_defaults(handler=_solve)

    p = subparsers.add_parser("show", help="draw a benchmark scene as a top-down PNG")
    p.add_argument("domain", help="blocked, packing-K or rovers-K")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, type=path, metavar="DIR")
    p.set_defaults(handler=_show)

    p = subparsers.add_parser("planners", help="list every planner name with its parts")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_planners)


def _solve(args: argparse.Namespace) -> int:
    from llmtamp.experiments.spec import MAX_SECONDS
    from llmtamp.identity import DomainId, PlannerId
    from llmtamp.records import RunSpec
    from llmtamp.runs import execute

    # the user's names are parsed here, once for the run: ' Blocked ' or packing-03 is recorded as blocked, packing-3
    pid, did = PlannerId.parse(args.planner), DomainId.parse(args.domain)
    _check_seed(args.seed)
    if not 0 < args.time_limit <= MAX_SECONDS:
        raise ConfigError(f"--time-limit must be positive and at most {MAX_SECONDS:g} s, got {args.time_limit}")
    if pid.uses_llm and args.model in ("", "none"):
        raise ConfigError(f"planner {pid.name} needs --model (e.g. local:smollm2-135m)")
    if pid.uses_llm:  # a malformed spec, a missing key or model file ends here, not as the run's error
        from llmtamp.model_specs import check_model

        check_model(args.model)
    settings = _settings(args)
    if pid.uses_llm:  # a virtual clock with a real model is bad input too
        from llmtamp.llm_planners.factory import check_clock

        check_clock(str(settings.llm.clock), args.model)
    _check_domain(did, args.seed)
    if settings.llm.cache_mode != "off" and not args.cache:
        raise ConfigError(f"setting 'llm.cache_mode' = {settings.llm.cache_mode.value!r} needs a cache file (--cache FILE)")
    if args.cache and settings.llm.cache_mode != "off":
        from llmtamp.llm import ResponseCache

        ResponseCache(args.cache, settings.llm.cache_mode).close()  # a bad cache path fails here, not in the run
    out = Path(args.out) if args.out else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    spec = RunSpec(
        planner=pid, domain=did, seed=args.seed, time_limit_s=args.time_limit,
        model=args.model if pid.uses_llm else "none",
        run_id=f"{pid.name}-{did.name}-{args.seed}", settings=settings, cache_path=args.cache,
        artifacts_dir=str(out) if out else None, pictures=bool(out),
    )
    if args.progress or getattr(args, "verbose", False):
        from llmtamp.progress import ProgressLines

        with ProgressLines(uses_llm=pid.uses_llm) as lines:
            record = execute(spec, on_progress=lines)
            lines.done(record)
    else:
        record = execute(spec)
    row = record.to_row()
    row["plan"] = json.loads(row.pop("plan_json"))
    row["cost"] = row["plan_cost"]
    if args.json:
        print(json.dumps(row, default=str))
    else:
        print(f"{record.planner} on {record.domain} (seed {record.seed}): {record.outcome} in {record.run_time_s:.2f} s"
              + (f", cost {record.plan_cost:.2f}, {record.plan_length} steps, ground-truth valid: {record.valid}" if record.plan_length else "")
              + (f" — {record.error}" if record.error else ""))
        for step in row["plan"]:
            print("  " + step)
    return 0 if record.outcome == "solved" else 1


def _settings(args: argparse.Namespace) -> RunSettings:
    """The profile, then --set KEY=VALUE in order, then the --cache-mode/--token-protocol shorthands."""
    overrides: dict[str, str] = {}
    for item in args.settings:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. llm.max_rounds=3")
        overrides[key.strip()] = value.strip()
    if args.cache_mode is not None:
        overrides["llm.cache_mode"] = args.cache_mode
    if args.token_protocol is not None:
        overrides["llm.token_protocol"] = args.token_protocol
    if args.cache and "llm.cache_mode" not in overrides and "cache_mode" not in overrides:
        overrides["llm.cache_mode"] = "auto"  # --cache FILE alone reads and records, as in `llm ask`
    return make_settings(args.profile, overrides)


def _check_seed(seed: int) -> None:
    from llmtamp.experiments.spec import MAX_SEED

    if not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"--seed must be an integer from 0 to {MAX_SEED}, got {seed}")


def _check_domain(domain: DomainId, seed: int) -> None:
    """A scene that cannot be built (packing-99 does not fit the table) is bad input, not the run's error."""
    from llmtamp.domains import make_domain
    from llmtamp.errors import LlmTampError

    try:
        make_domain(domain, seed)
    except LlmTampError as exc:
        raise ConfigError(f"domain {domain.name!r} cannot be built (seed {seed}): {exc}") from None


def _show(args: argparse.Namespace) -> int:
    from llmtamp.domains import make_domain
    from llmtamp.identity import DomainId

    _check_seed(args.seed)
    domain = DomainId.parse(args.domain)  # the file is named by the canonical name, as `solve` records it
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = make_domain(domain, args.seed).render(out / f"{domain.name}-seed{args.seed}.png")
    print(path)
    return 0


def _planners(args: argparse.Namespace) -> int:
    from llmtamp.identity import all_planners

    rows = [{"name": p.name, "base": p.base, "llm": p.llm, "mode": p.mode if p.uses_llm else None} for p in all_planners()]
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(r["name"])
    return 0
