"""Engine cost per planning iteration on the 1D pick-and-place toy as the number of blocks grows.

For each run, every planning iteration (the span from one task-planner call's end to the next one's end) is
split into: the task planner (the whole `planner.solve` call: PDDL writing, FD translate and FD search; the
translate/search split is reported too), sampling (inside the user's stream callables), and engine overhead
(the rest: optimistic instantiation, task building, stream-plan extraction and ordering, the skeleton
queue's bookkeeping, plan validation, event logging). Target: median overhead per iteration <= 20 ms on
4 blocks.

ADAPTIVE's default `search_sample_ratio=4` keeps the skeleton queue busy for four times as long as the planner ran, so
with cheap samplers most of that time is binding bookkeeping, i.e. overhead by this definition; the
`adaptive r=0` rows (greedy dives only) show the per-iteration cost without that deliberate budget.

    PYTHONPATH=src python benchmarks/engine.py [--blocks 2 4 8 16] [--max-time 120] [--no-record]
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from llmtamp.planners.base import TaskPlanner

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "RESULTS.md"
TARGET_MS = 20.0


class TimedPlanner(TaskPlanner):
    """Wraps a task planner and keeps each call's wall interval and FD's own translate/search times."""

    def __init__(self, inner):
        self.inner = inner
        self.calls: list[dict] = []

    def solve(self, domain, problem, time_limit, max_cost=float("inf")):
        t0 = time.perf_counter()
        result = self.inner.solve(domain, problem, time_limit=time_limit, max_cost=max_cost)
        t1 = time.perf_counter()
        self.calls.append({"start": t0, "end": t1, "translate": result.translate_s, "search": result.search_s,
                           "facts": len(problem.init), "objects": len(problem.objects)})
        return result


def run_one(n: int, algorithm: str, max_time: float, options: dict) -> dict:
    from llmtamp import solve
    from llmtamp.algorithms.instrumentation import EventLog
    from llmtamp.examples import pick_place_1d
    from llmtamp.planners.fast_downward import FastDownwardPlanner

    inner = FastDownwardPlanner()
    planner = TimedPlanner(inner)
    with tempfile.TemporaryDirectory() as d:
        log_path = Path(d) / "events.jsonl"
        events = EventLog(log_path)
        origin = events.start
        try:
            s = solve(pick_place_1d.make_problem(n, seed=0), algorithm=algorithm, max_time=max_time, seed=0,
                      planner=planner, stream_info=pick_place_1d.STREAM_INFO, event_log=events, **options)
        finally:
            events.close()
            inner.close()
        records = [json.loads(line) for line in log_path.read_text().splitlines()]
    stream_t = [(r["t"], r["time_s"]) for r in records if r["event"] == "stream"]
    end_t = next(r["t"] for r in reversed(records) if r["event"] == "end")
    # iteration k: from the end of planner call k-1 (or the start) to the end of planner call k
    bounds = [0.0] + [c["end"] - origin for c in planner.calls]
    iters = []
    for k, call in enumerate(planner.calls):
        lo, hi = bounds[k], bounds[k + 1]
        wall = hi - lo
        plan_s = call["end"] - call["start"]
        sample_s = sum(dt for t, dt in stream_t if lo < t <= hi)
        iters.append({"wall": wall, "planner": plan_s, "translate": call["translate"], "search": call["search"], "sampling": sample_s,
                      "overhead": wall - plan_s - sample_s, "facts": call["facts"]})
    # what follows the last planner call (binding, validation) counts as overhead of the last iteration
    tail = end_t - bounds[-1]
    tail_sampling = sum(dt for t, dt in stream_t if t > bounds[-1])
    if iters:
        iters[-1]["overhead"] += tail - tail_sampling
        iters[-1]["sampling"] += tail_sampling
        iters[-1]["wall"] += tail
    return {"solution": s, "iters": iters}


def _total(iters: list[dict], key: str) -> float:
    return sum(i[key] for i in iters)


def _median(iters: list[dict], key: str) -> float:
    return statistics.median(i[key] for i in iters) if iters else float("nan")


def _ms(x: float) -> str:
    return f"{1000 * x:.1f}"


def main() -> int:
    import argparse
    import datetime

    from harness import machine  # this folder is on sys.path when the script runs

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--blocks", type=int, nargs="+", default=[2, 4, 8, 16])
    ap.add_argument("--max-time", type=float, default=120.0, help="time limit per run (s)")
    ap.add_argument("--no-record", action="store_true", help=f"do not append to {RESULTS.name}")
    args = ap.parse_args()

    configs = [("adaptive", "adaptive", {}), ("adaptive r=0", "adaptive", {"search_sample_ratio": 0}),
               ("bilevel", "bilevel", {})]
    header = ("| algorithm | blocks | outcome | iters | run s | planner s (translate+write / search) | sampling s | "
              "overhead s | overhead/iter median ms | mean ms | max ms | planner/iter median ms | "
              "facts (last call) | stream evals |")
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    target_row = None
    for label, algorithm, options in configs:
        for n in args.blocks:
            r = run_one(n, algorithm, args.max_time, options)
            s, iters = r["solution"], r["iters"]
            st = s.stats
            total = partial(_total, iters)
            med = partial(_median, iters)
            over = [i["overhead"] for i in iters]
            row = (f"| {label} | {n} | {s.reason} | {len(iters)} | {st['run_time_s']:.2f} | "
                   f"{total('planner'):.2f} ({total('translate'):.2f} / {total('search'):.2f}) | "
                   f"{st['sampling_time_s']:.3f} | {total('overhead'):.2f} | {_ms(med('overhead'))} | "
                   f"{_ms(statistics.mean(over)) if over else 'nan'} | {_ms(max(over, default=0))} | "
                   f"{_ms(med('planner'))} | {iters[-1]['facts'] if iters else 0} | {st['stream_evaluations']} |")
            lines.append(row)
            print(row, flush=True)
            if algorithm == "adaptive" and not options and n == 4:
                target_row = med("overhead")
    table = "\n".join(lines)
    verdict = ""
    if target_row is not None:
        ok = 1000 * target_row <= TARGET_MS
        verdict = (f"Target (median overhead per iteration, adaptive, 4 blocks) <= {TARGET_MS:.0f} ms: "
                   f"{_ms(target_row)} ms, {'met' if ok else 'MISSED'}.")
    print()
    print(table)
    print(verdict)
    if not args.no_record:
        command = "PYTHONPATH=src python benchmarks/" + " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])
        stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
        if not RESULTS.exists():
            RESULTS.write_text("# Benchmark results\n\nEach section: what was measured, on which machine, when, "
                               "with which command.\n")
        with RESULTS.open("a") as fh:
            fh.write(f"\n## engine per-iteration cost, 1D pick-and-place ({stamp})\n\nMachine: {machine()}  \n"
                     f"Command: `{command}`\n\n{table}\n\n{verdict}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
