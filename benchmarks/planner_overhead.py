"""Wall time per planning call on small tasks: FastDownwardPlanner (warm translator process, search binary per
call) against Fast Downward's own driver script run as a subprocess, side by side in one run.

The two routes alternate call by call, so a change in machine load hits both alike. CPU per call is reported too
(own process + translator + search binaries, or the driver and its children) and the fastest call, because on a
loaded shared machine the median wall time mostly measures the other tenants.

    PYTHONPATH=src python benchmarks/planner_overhead.py [--calls 30] [--no-record]
"""

from __future__ import annotations

import argparse
import datetime
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import machine  # this folder is on sys.path when the script runs
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.validate import parse_plan, validate_plan
from llmtamp.planners.fast_downward import DEFAULT_SEARCH, FastDownwardPlanner
from llmtamp.planners.translator import fd_bin_dir

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "pddl" / "corpus"
RESULTS = Path(__file__).resolve().parent / "RESULTS.md"
TASKS = [
    ("blocks, 3 blocks (STRIPS)", "blocks_strips_domain.pddl", "blocks_strips_p3.pddl"),
    ("blocks, 3 blocks (axioms)", "blocks_axioms_domain.pddl", "blocks_axioms_p3.pddl"),
    ("blocks, 6 blocks (axioms)", "blocks_axioms_domain.pddl", "blocks_axioms_p6.pddl"),
]
TARGET_MS = 60.0
CLOCK_TICK = os.sysconf("SC_CLK_TCK")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _process_cpu(pid: int | None) -> float:
    if pid is None:
        return 0.0
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICK  # utime, stime


def _driver_command() -> list[str]:
    driver = fd_bin_dir().parents[2] / "fast-downward.py"
    return [sys.executable, str(driver)]


def _measure(name: str, domain_file: str, problem_file: str, calls: int) -> list[dict]:
    domain = load_domain(CORPUS / domain_file)
    problem = load_problem(CORPUS / problem_file, domain)
    search = DEFAULT_SEARCH.replace("{bound}", "infinity")
    planner = FastDownwardPlanner()
    planner.solve(domain, problem, time_limit=60)  # start the translator: warm calls are what is measured
    rows = {"ours": {"wall": [], "cpu": 0.0, "valid": True}, "driver": {"wall": [], "cpu": 0.0, "valid": True}}
    with tempfile.TemporaryDirectory(prefix="llmtamp-bench-") as tmp:
        command = _driver_command() + [str(CORPUS / domain_file), str(CORPUS / problem_file), "--search", search]
        for i in range(calls):
            for route in ("ours", "driver") if i % 2 == 0 else ("driver", "ours"):
                row = rows[route]
                cpu0 = time.process_time() + _children_cpu() + _process_cpu(planner.translator_pid)
                t0 = time.perf_counter()
                if route == "ours":
                    result = planner.solve(domain, problem, time_limit=60)
                    plan = result.plan if result.solved else None
                else:
                    proc = subprocess.run(command, cwd=tmp, capture_output=True, text=True)
                    plan = parse_plan((Path(tmp) / "sas_plan").read_text()) if proc.returncode == 0 else None
                row["wall"].append(time.perf_counter() - t0)
                row["cpu"] += time.process_time() + _children_cpu() + _process_cpu(planner.translator_pid) - cpu0
                row["valid"] &= plan is not None and validate_plan(domain, problem, plan).valid
    planner.close()
    out = []
    for route, row in rows.items():
        wall = sorted(row["wall"])
        out.append({
            "task": name,
            "route": "FastDownwardPlanner (warm translator)" if route == "ours" else "fast-downward.py driver",
            "min_ms": 1000 * wall[0],
            "median_ms": 1000 * statistics.median(wall),
            "p90_ms": 1000 * wall[int(0.9 * (len(wall) - 1))],
            "cpu_ms": 1000 * row["cpu"] / calls,
            "valid": row["valid"],
        })
    return out


def _table(rows: list[dict]) -> str:
    lines = ["| task | route | median wall ms | min wall ms | p90 wall ms | CPU ms/call | plans valid |",
             "|---|---|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['task']} | {r['route']} | {r['median_ms']:.1f} | {r['min_ms']:.1f} | {r['p90_ms']:.1f} | "
                     f"{r['cpu_ms']:.1f} | "
                     f"{'yes' if r['valid'] else 'NO'} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=30, help="calls per task and route (default 30)")
    parser.add_argument("--no-record", action="store_true", help=f"do not append the table to {RESULTS.name}")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    started = datetime.datetime.now(datetime.timezone.utc)
    rows = [row for task in TASKS for row in _measure(*task, calls=args.calls)]
    load_after = os.getloadavg()[0]
    ours = [r for r in rows if r["route"].startswith("FastDownwardPlanner")]
    verdict = "; ".join(f"{r['task']}: {r['median_ms']:.1f} ms ({'ok' if r['median_ms'] <= TARGET_MS else 'over'})"
                        for r in ours)
    table = _table(rows)
    print(table)
    print(f"\ntarget <= {TARGET_MS:.0f} ms median: {verdict}; load average {load_before:.1f} -> {load_after:.1f}")
    if not args.no_record:
        if not RESULTS.exists():
            RESULTS.write_text("# Benchmark results\n\nEach section: what was measured, on which machine, when, "
                               "with which command.\n")
        command = "PYTHONPATH=src python benchmarks/planner_overhead.py" + (
            f" --calls {args.calls}" if args.calls != 30 else "")
        section = (
            f"\n## planner overhead: FastDownwardPlanner vs the FD driver ({started:%Y-%m-%d %H:%M} UTC)\n\n"
            f"Machine: {machine(load_before)}  \nCommand: `{command}` ({args.calls} warm calls per row, the two routes alternating; "
            f"default search, bound infinity)\n\n{table}\n\nTarget <= {TARGET_MS:.0f} ms median for "
            f"FastDownwardPlanner: {verdict}.\n"
        )
        with RESULTS.open("a") as f:
            f.write(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
