"""`llmtamp plan` and `llmtamp validate`: Fast Downward and the plan validator on PDDL files, for scripts.

Exit codes: 0 solved / valid, 1 no plan (unsolvable, timeout, out of memory) / invalid plan, 2 bad input
(a one-line located error on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys

from llmtamp.commands.arguments import path
from llmtamp.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("plan", help="solve a PDDL problem with Fast Downward")
    p.add_argument("domain", type=path, help="domain PDDL file")
    p.add_argument("problem", type=path, help="problem PDDL file")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", help="wall-clock limit in seconds (default 60)")
    p.add_argument("--search", default=None, metavar="STR",
                   help="Fast Downward search string; '{bound}' is replaced by the cost bound (default: FF lazy wA* w=3)")
    p.add_argument("--memory-limit", type=int, default=4096, metavar="MB", help="address-space limit per FD process")
    p.add_argument("--cost-scale", default="exact", metavar="N|exact",
                   help="multiply costs by N for Fast Downward (1000: PDDLStream's, the engine's default), or 'exact'"
                        " (default): integer costs unchanged, decimal ones times 1000")
    p.add_argument("--json", action="store_true",
                   help='print {"outcome", "plan": ["(action a b)", ...], "cost", "time_s", "message"}')
    p.set_defaults(handler=_plan)

    p = subparsers.add_parser("validate", help="check a sequential plan against a PDDL domain and problem")
    p.add_argument("domain", type=path, help="domain PDDL file")
    p.add_argument("problem", type=path, help="problem PDDL file")
    p.add_argument("plan_file", type=path, metavar="PLAN_FILE", help="one (action args) per line; ';' comments allowed (sas_plan)")
    p.add_argument("--json", action="store_true",
                   help='print {"valid", "cost", "failed_step" (0-based), "reason", "unsatisfied": [...]}')
    p.set_defaults(handler=_validate)


def _step(name: str, args: tuple[str, ...]) -> str:
    return f"({' '.join((name,) + args)})"


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


def _plan(args: argparse.Namespace) -> int:
    from llmtamp.planners.translator import TranslatorWorker

    if not args.time_limit > 0:
        raise ConfigError(f"--time-limit must be positive, got {args.time_limit}")
    if args.search is not None and not args.search.strip():
        raise ConfigError("--search is empty: give a Fast Downward search string, or leave --search out for the default")
    if args.memory_limit <= 0:
        raise ConfigError(f"--memory-limit must be positive, got {args.memory_limit}")
    if args.cost_scale == "exact":
        cost_scale = None
    elif args.cost_scale.isascii() and args.cost_scale.isdigit() and int(args.cost_scale) >= 1:  # not '²'
        cost_scale = int(args.cost_scale)
    else:
        raise ConfigError(f"--cost-scale must be a positive integer or 'exact', got {args.cost_scale!r}")
    translator = TranslatorWorker(args.memory_limit)
    try:
        translator.start()  # FD's translator boots while the PDDL code is imported and the files are read
        from llmtamp.pddl.files import load_domain, load_problem
        from llmtamp.planners.fast_downward import DEFAULT_SEARCH, FastDownwardPlanner

        planner = FastDownwardPlanner(search=DEFAULT_SEARCH if args.search is None else args.search, memory_limit_mb=args.memory_limit,
                                      cost_scale=cost_scale, translator=translator)
        domain = load_domain(args.domain)
        problem = load_problem(args.problem, domain)
        result = planner.solve(domain, problem, time_limit=args.time_limit)
    finally:
        translator.close()
    steps = [_step(name, a) for name, a in result.plan or []]
    if args.json:
        print(json.dumps({"outcome": result.outcome, "plan": steps, "cost": result.cost,
                          "time_s": round(result.time_s, 6), "message": result.message}))
    else:
        for line in steps:
            print(line)
        cost = "none" if result.cost is None else f"{result.cost:.15g}"
        print(f"; outcome = {result.outcome}, cost = {cost}, time = {result.time_s:.3f} s")
    if result.outcome == "error":
        print(f"error: Fast Downward failed: {_one_line(result.message)}", file=sys.stderr)
        return 2
    return 0 if result.solved else 1


def _validate(args: argparse.Namespace) -> int:
    from llmtamp.pddl.files import load_domain, load_problem, read_source
    from llmtamp.pddl.validate import iter_plan, validate_plan

    domain = load_domain(args.domain)
    problem = load_problem(args.problem, domain)
    steps = iter_plan(read_source(args.plan_file), args.plan_file)
    result = validate_plan(domain, problem, steps)
    for _ in steps:  # a plan that failed early is still read to its end: a malformed file is bad input (exit 2)
        pass
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(f"{result.message} (cost {result.cost:.15g})" if result.valid else result.message)
    return 0 if result.valid else 1

