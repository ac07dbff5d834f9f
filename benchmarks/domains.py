"""Engineered planners on the seven benchmark domains, beside the paper's numbers.

ADAPTIVE on blocked, packing-3/4/5 and rovers-2/3/4; BILEVEL on blocked and packing-3/4/5; seeds
0..N-1 (default 50), 300 s limit, through the real harness (one isolated process per run, both
cores). Prints success rate and mean/median time over successes per (planner, domain) next to the
paper's per-domain figures and the target (mean <= 1/4 of the paper's), writes the per-run CSV,
and appends the table to benchmarks/RESULTS.md.

    python benchmarks/domains.py [--seeds 50] [--time-limit 300] [--workers 2] [--out benchmarks/results]
        [--profile llmtamp|paper] [--optimistic-objects pddlstream|unique] [--set KEY=VALUE ...]

The table also sums the planner calls, stream calls and samples used over each row's runs.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import platform
import statistics
import time
from pathlib import Path

from llmtamp.experiments.spec import parse_spec
from llmtamp.experiments.store import ResultsStore
from llmtamp.experiments.sweep import run_sweep

# The paper's own runs (50 seeds, 300 s): (success rate, mean seconds over successes).
PAPER = {
    ("adaptive", "blocked"): (1.00, 4.3),
    ("adaptive", "packing-3"): (1.00, 6.6),
    ("adaptive", "packing-4"): (1.00, 10.1),
    ("adaptive", "packing-5"): (1.00, 23.4),
    ("adaptive", "rovers-2"): (1.00, 7.6),
    ("adaptive", "rovers-3"): (1.00, 11.0),
    ("adaptive", "rovers-4"): (1.00, 17.1),
    ("bilevel", "blocked"): (0.90, 5.6),
    ("bilevel", "packing-3"): (1.00, 6.9),
    ("bilevel", "packing-4"): (1.00, 12.8),
    ("bilevel", "packing-5"): (1.00, 39.5),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results")
    ap.add_argument("--domains", default=None, help="comma-separated subset of domains")
    ap.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    ap.add_argument("--profile", default="llmtamp", help="settings profile of every run (llmtamp or paper)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting override for every run, e.g. engine.effort_weight=1 (repeatable)")
    ap.add_argument("--optimistic-objects", choices=("pddlstream", "unique"), default=None,
                    help="engine.optimistic_objects of every run (default: the profile's)")
    args = ap.parse_args()
    overrides = dict(item.split("=", 1) for item in args.set if "=" in item)
    if len(overrides) != len(args.set):
        ap.error("--set takes KEY=VALUE")
    if args.optimistic_objects:
        overrides["engine.optimistic_objects"] = args.optimistic_objects

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    db = out / "domains.sqlite"
    seeds = list(range(args.seeds))
    wanted = set(args.domains.split(",")) if args.domains else None
    grids = []
    for planner in ("adaptive", "bilevel"):
        domains = [d for (p, d) in PAPER if p == planner and (wanted is None or d in wanted)]
        if domains:
            grids.append({"planners": [planner], "domains": domains, "seeds": seeds})
    spec = parse_spec({"name": "domains-benchmark", "time_limit_s": args.time_limit, "workers": args.workers,
                       "profile": args.profile, "settings": overrides, "grid": grids}, source="benchmarks/domains.py")
    t0 = time.perf_counter()
    run_sweep(spec, db, workers=args.workers, progress=True)
    wall = time.perf_counter() - t0

    with ResultsStore(db) as store:
        records = [r for r in store.records() if (r.planner, r.domain) in PAPER and r.seed in seeds]
    csv_path = out / "domains.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["planner", "domain", "seed", "outcome", "run_time_s", "plan_cost", "valid", "planner_calls",
                    "stream_evaluations", "samples_used"])
        for r in sorted(records, key=lambda r: (r.planner, r.domain, r.seed)):
            w.writerow([r.planner, r.domain, r.seed, r.outcome, f"{r.run_time_s:.3f}", r.plan_cost, r.valid,
                        r.planner_calls, r.stream_evaluations, r.samples_used])

    lines = [
        "| planner | domain | runs | success | mean s | median s | paper success | paper mean s | target mean s | met "
        "| planner calls | stream calls | samples |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for (planner, domain), (p_rate, p_mean) in PAPER.items():
        rs = [r for r in records if r.planner == planner and r.domain == domain]
        if not rs:
            continue
        times = [r.run_time_s for r in rs if r.outcome == "solved"]
        rate = len(times) / len(rs)
        mean = statistics.fmean(times) if times else float("nan")
        median = statistics.median(times) if times else float("nan")
        target = p_mean / 4
        met = "yes" if times and mean <= target and rate >= min(p_rate, 0.98 if planner == "bilevel" else 1.0) else "no"
        lines.append(f"| {planner} | {domain} | {len(rs)} | {rate:.2f} | {mean:.2f} | {median:.2f} | {p_rate:.2f} | "
                     f"{p_mean:.1f} | {target:.2f} | {met} | {sum(r.planner_calls for r in rs)} | "
                     f"{sum(r.stream_evaluations for r in rs)} | {sum(r.samples_used for r in rs)} |")
    table = "\n".join(lines)
    print(table)
    print(f"\n{len(records)} runs, sweep wall time {wall / 60:.1f} min; per-run CSV: {csv_path}")
    if not args.no_record:
        header = (f"\n## Domains: engineered planners ({datetime.date.today()})\n\n"
                  f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
                  f"load average at the end {os.getloadavg()[0]:.1f}. Command: `python benchmarks/domains.py "
                  f"--seeds {args.seeds} --time-limit {args.time_limit:g} --workers {args.workers}"
                  f"{' --domains ' + args.domains if args.domains else ''}"
                  f"{' --profile ' + args.profile if args.profile != 'llmtamp' else ''}"
                  f"{' --optimistic-objects ' + args.optimistic_objects if args.optimistic_objects else ''}"
                  f"{''.join(' --set ' + item for item in args.set)}`. Sweep wall time {wall / 60:.1f} min "
                  f"for {len(records)} runs. Per-run CSV: `{csv_path}`.\n\n")
        with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
            fh.write(header + table + "\n")


if __name__ == "__main__":
    main()
