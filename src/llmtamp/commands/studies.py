"""`llmtamp import-reference` and `llmtamp compare-studies`: the reference's runs as a store, two studies side by side."""

from __future__ import annotations

import argparse

from llmtamp.commands.arguments import path


def register(subparsers: argparse._SubParsersAction) -> None:
    imp = subparsers.add_parser(
        "import-reference", help="the reference implementation's runs as a results store",
        description="Read a checkout of jorge-a-mendez/llm-pddlstream (its results/*/store.pkl and llm_info.pkl; "
                    "planner, domain and seed from the folder names) into a results store with our run record, "
                    "for report, compare and compare-studies. The pickles are read without the reference's code. "
                    "Importing into an existing store adds the runs it lacks.")
    imp.add_argument("checkout", type=path, metavar="DIR", help="the reference checkout (or its results/ folder)")
    imp.add_argument("--out", required=True, type=path, metavar="STORE", help="results store (SQLite) to write")
    imp.add_argument("--seeds", type=int, default=50, metavar="N",
                     help="seeds 0..N-1 of every planner x domain without a folder are recorded as token_limit "
                          "(the reference keeps no folder for runs its quota error ended); 0: none (default 50)")
    imp.set_defaults(handler=_import)


def _import(args: argparse.Namespace) -> int:
    from collections import Counter

    from llmtamp.errors import ConfigError
    from llmtamp.experiments.reference import read_reference
    from llmtamp.experiments.store import ResultsStore

    if args.seeds < 0:
        raise ConfigError(f"--seeds must not be negative, not {args.seeds}")
    imported = read_reference(args.checkout, seeds=args.seeds)
    added = 0
    with ResultsStore(args.out) as store:
        for rec in imported.records:
            added += store.add(rec)
    cells: dict[tuple[str, str], Counter] = {}
    for rec in imported.records:
        cells.setdefault((rec.planner, rec.domain), Counter())[rec.outcome] += 1
    kinds = ("solved", "timeout", "gave_up", "token_limit", "error")
    print(f"{'planner':<30} {'domain':<10} {'runs':>4} " + " ".join(f"{k:>11}" for k in kinds))
    for (planner, domain), n in sorted(cells.items()):
        print(f"{planner:<30} {domain:<10} {sum(n.values()):>4} " + " ".join(f"{n[k]:>11}" for k in kinds))
    total = Counter(rec.outcome for rec in imported.records)
    print(f"{len(imported.records)} runs in {len(cells)} planner x domain cells ({', '.join(f'{k} {total[k]}' for k in kinds)}); "
          f"{imported.missing} seeds without a folder recorded as token_limit; {added} added to {args.out}, "
          f"{len(imported.records) - added} already there")
    if imported.skipped:
        print(f"skipped {len(imported.skipped)} folders with other names, e.g. {imported.skipped[0]!r}")
    return 0
