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

    cmp = subparsers.add_parser(
        "compare-studies", help="two studies side by side, planner x domain",
        description="Per planner x domain that both studies ran: each success rate with its Wilson 95%% interval, "
                    "the difference, Fisher's exact test (Holm-adjusted over the cells), median success time, "
                    "gave-up and timeout shares, LLM calls and tokens per run. Prints the headline (cells agreeing "
                    "within the band, cells differing significantly) and writes comparison.md, comparison.html and "
                    "a scatter plot (A against B, one point per cell, the diagonal, both intervals) to --out.")
    cmp.add_argument("a", type=path, metavar="A", help="results store (SQLite) or CSV, e.g. a replica study")
    cmp.add_argument("b", type=path, metavar="B", help="results store (SQLite) or CSV, e.g. the imported reference")
    cmp.add_argument("--out", required=True, type=path, metavar="DIR", help="output folder (created if needed)")
    cmp.add_argument("--label-a", metavar="NAME", help="A's name in the table and plot (default: its file name)")
    cmp.add_argument("--label-b", metavar="NAME", help="B's name (default: its file name)")
    cmp.add_argument("--model-a", metavar="MODEL", help="A's model, where A holds several (baselines always count)")
    cmp.add_argument("--model-b", metavar="MODEL", help="B's model, where B holds several")
    cmp.add_argument("--agree-points", type=float, default=15.0, metavar="P",
                     help="cells whose success rates differ by at most P points agree (default 15)")
    cmp.set_defaults(handler=_compare_studies)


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


def _compare_studies(args: argparse.Namespace) -> int:
    from llmtamp.analysis.compare_studies import write_comparison

    comparison = write_comparison(args.a, args.b, args.out, label_a=args.label_a, label_b=args.label_b,
                                  model_a=args.model_a, model_b=args.model_b, agree=args.agree_points / 100)
    for c in comparison.cells:
        flag = "significant" if c.significant else ("agrees" if c.agrees(comparison.agree) else "")
        print(f"{c.planner:<30} {c.domain:<10} A {c.a.solved:>3}/{c.a.runs:<3} B {c.b.solved:>3}/{c.b.runs:<3} "
              f"{c.difference * 100:+4.0f} points  Holm p {c.p_holm:.3g}  {flag}")
    print(comparison.headline())
    print(f"wrote {args.out}/comparison.md, comparison.html, studies_scatter.png")
    return 0
