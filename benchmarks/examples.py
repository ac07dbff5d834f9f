"""Times our PDDLStream-style examples with every algorithm: median of 3 solves, each plan replayed.

The examples (src/llmtamp/examples) are written in the style of PDDLStream's own: a 2D pick-and-place with
regions in four variants (planar_tamp), a fluent test (shelf_fluent), an exogenous stream (scan_exogenous),
a recursive derived predicate (relay_derived), and the 1D toy and stream blocksworld. Every plan is checked
by the example's own replay. Solves run in one process, as a PDDLStream user would, and share one
`llmtamp.PlannerPool`, so after the first solve the task planner is warm; one warm-up solve runs first. The `fixed cost` row
is the whole solve time of a one-block shelf (two planner calls), i.e. the per-solve cost floor.

    PYTHONPATH=src python benchmarks/examples.py [--repeats 3] [--max-time 60] [--only planar] [--no-record]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from harness import append_results, command_line, machine, utc_stamp  # noqa: E402

from llmtamp import PlannerPool, solve  # noqa: E402
from llmtamp.algorithms.api import ALGORITHMS  # noqa: E402
from llmtamp.examples import blocksworld, pick_place_1d, planar_tamp, relay_derived, scan_exogenous, shelf_fluent  # noqa: E402


def _cases():
    """(name, make_problem, stream_info, check(problem, plan))."""
    for v in planar_tamp.VARIANTS:
        yield f"planar-{v}", (lambda v=v: planar_tamp.make_problem(v)), planar_tamp.STREAM_INFO, planar_tamp.check_plan
    yield "shelf-fluent-3", lambda: shelf_fluent.make_problem(3), None, shelf_fluent.check_plan
    yield "scan-exogenous-2", lambda: scan_exogenous.make_problem(2), None, scan_exogenous.check_plan
    yield "relay-derived", relay_derived.make_problem, relay_derived.STREAM_INFO, relay_derived.check_plan
    yield "1d-pick-place-3", lambda: pick_place_1d.make_problem(3), pick_place_1d.STREAM_INFO, None
    yield "blocksworld-4", lambda: blocksworld.make_problem(4), None, None
    yield "fixed cost (shelf-1)", lambda: shelf_fluent.make_problem(1), None, shelf_fluent.check_plan


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-time", type=float, default=60.0)
    ap.add_argument("--only", default=None, help="run only cases whose name contains this")
    ap.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    args = ap.parse_args()
    with PlannerPool() as planners:  # one warm planner for every solve, stopped at the end
        table = _table(args, planners)
    if not args.no_record:
        append_results(f"\n## Examples: seconds per solve, median of {args.repeats} ({utc_stamp()})\n\nMachine: "
                       f"{machine()} (shared with other agents' jobs)  \nCommand: `{command_line()}`\n\n{table}\n")
    return 0


def _table(args: argparse.Namespace, planners: PlannerPool) -> str:
    solve(shelf_fluent.make_problem(1), algorithm="focused", max_time=60, planners=planners)  # warm-up
    header = "| example | " + " | ".join(ALGORITHMS) + " |"
    lines = [header, "| --- |" + " ---: |" * len(ALGORITHMS)]
    print(header, flush=True)
    for name, make, info, check in _cases():
        if args.only and args.only not in name:
            continue
        cells = []
        for alg in ALGORITHMS:
            times, bad = [], ""
            for _ in range(args.repeats):
                problem = make()
                t0 = time.perf_counter()
                s = solve(problem, algorithm=alg, max_time=args.max_time, stream_info=info, planners=planners)
                times.append(time.perf_counter() - t0)
                if not s.solved:
                    bad = s.reason
                elif check is not None:
                    try:
                        check(problem, s.plan)
                    except AssertionError as exc:
                        bad = f"INVALID: {exc}"
            cell = f"{statistics.median(times):.2f}" + (f" ({bad})" if bad else "")
            cells.append(cell)
        line = f"| {name} | " + " | ".join(cells) + " |"
        lines.append(line)
        print(line, flush=True)
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
