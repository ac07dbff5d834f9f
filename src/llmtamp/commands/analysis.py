"""`llmtamp report` and `llmtamp compare`: the analysis of a results store or CSV."""

from __future__ import annotations

import argparse

from llmtamp.commands.arguments import path


def register(subparsers: argparse._SubParsersAction) -> None:
    report = subparsers.add_parser(
        "report", help="tables, paired tests, letters and figures of a results store or CSV",
        description="Write report.md, report.html and figures (PDF, PNG) for a results store or a CSV with at "
                    "least the columns planner, domain, model, seed, outcome, run_time_s.")
    report.add_argument("source", type=path, metavar="DB_OR_CSV", help="results store (SQLite) or CSV")
    report.add_argument("--out", required=True, type=path, metavar="DIR", help="output folder (created if needed)")
    report.add_argument("--json", action="store_true", help="also write stats.json")
    report.set_defaults(handler=_report)

    compare = subparsers.add_parser(
        "compare", help="two planners side by side with their tests",
        description="Print success, time, letters and the McNemar / Wilcoxon tests of two planners in every "
                    "(domain, model) where both ran. p-values are Holm-adjusted as in the report.")
    compare.add_argument("source", type=path, metavar="DB", help="results store (SQLite) or CSV")
    compare.add_argument("a", metavar="A", help="planner name, e.g. adaptive")
    compare.add_argument("b", metavar="B", help="planner name, e.g. bilevel-direct-pddl")
    compare.add_argument("--domain", action="append", metavar="DOMAIN", help="only this domain (repeatable)")
    compare.set_defaults(handler=_compare)


def _report(args: argparse.Namespace) -> int:
    from llmtamp.analysis import write_report

    path = write_report(args.source, args.out, write_json=args.json)
    print(f"wrote {path}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from llmtamp.analysis import analyze, load_runs
    from llmtamp.analysis.compare import compare_text

    print(compare_text(analyze(load_runs(args.source)), args.a, args.b, args.domain), end="")
    return 0
