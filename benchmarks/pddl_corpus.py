"""`llmtamp plan` against Fast Downward's own driver on the test corpus, as a user runs them: one cold process per
call, same files, same search string; median wall time per problem and the ratio per family.

The two routes alternate call by call so a change in machine load hits both alike; on a loaded shared machine
the fastest call and the CPU time (process and children) are reported too. Both run with bytecode caching on
(PYTHONDONTWRITEBYTECODE removed) after one untimed call each, as an installed package runs: FD's translator
ships compiled, and recompiling llmtamp's sources on every call would measure the interpreter's compiler. A
problem whose original file FD's driver refuses (corpus index: fd_refuses_original) has no ratio.

    PYTHONPATH=src python benchmarks/pddl_corpus.py [--calls 7] [--no-record]
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import machine
from planner_overhead import RESULTS, _children_cpu, _driver_command

from llmtamp.planners.fast_downward import DEFAULT_SEARCH

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "pddl" / "corpus"


def _time(command: list[str], cwd: str, env: dict) -> tuple[float, float, int]:
    """Wall seconds, CPU seconds of the process and all its children, exit code."""
    cpu0 = _children_cpu()
    t0 = time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    return time.perf_counter() - t0, _children_cpu() - cpu0, proc.returncode


def _measure(entry: dict, calls: int, env: dict) -> dict:
    domain, problem = str(CORPUS / entry["domain"]), str(CORPUS / entry["problem"])
    ours_cmd = [sys.executable, "-m", "llmtamp.cli", "plan", domain, problem]
    driver_cmd = _driver_command() + [domain, problem, "--search", DEFAULT_SEARCH.replace("{bound}", "infinity")]
    walls: dict[str, list[float]] = {"ours": [], "driver": []}
    cpus: dict[str, list[float]] = {"ours": [], "driver": []}
    codes: dict[str, set[int]] = {"ours": set(), "driver": set()}
    with tempfile.TemporaryDirectory(prefix="llmtamp-bench-") as tmp:
        for command in (ours_cmd, driver_cmd):  # untimed: writes the bytecode caches
            _time(command, tmp, env)
        for i in range(calls):
            for route in ("ours", "driver") if i % 2 == 0 else ("driver", "ours"):
                wall, cpu, code = _time(ours_cmd if route == "ours" else driver_cmd, tmp, env)
                walls[route].append(wall)
                cpus[route].append(cpu)
                codes[route].add(code)
    refused = bool(entry.get("fd_refuses_original"))
    return {
        "family": entry["family"],
        "problem": entry["problem"],
        "ours_ms": 1000 * statistics.median(walls["ours"]),
        "ours_min_ms": 1000 * min(walls["ours"]),
        "ours_cpu_ms": 1000 * statistics.median(cpus["ours"]),
        "driver_cpu_ms": None if refused else 1000 * statistics.median(cpus["driver"]),
        "driver_ms": None if refused else 1000 * statistics.median(walls["driver"]),
        "driver_min_ms": None if refused else 1000 * min(walls["driver"]),
        # exit codes: plan 0 solved / 1 no plan; the driver 0 solved / 12 unsolvable (search exhausted)
        "ours_codes": sorted(codes["ours"]),
        "driver_codes": sorted(codes["driver"]),
    }


def _geomean(values: list[float]) -> float:
    return math.exp(sum(math.log(v) for v in values) / len(values))


def _tables(rows: list[dict]) -> str:
    lines = ["| family | problem | plan median ms | plan min ms | plan CPU ms | driver median ms | driver min ms | "
             "driver CPU ms | ratio (wall) | ratio (CPU) | exit codes (plan / driver) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        if r["driver_ms"] is None:
            driver = "refused |  |  |  | "
        else:
            driver = (f"{r['driver_ms']:.0f} | {r['driver_min_ms']:.0f} | {r['driver_cpu_ms']:.0f} | "
                      f"{r['ours_ms'] / r['driver_ms']:.2f} | {r['ours_cpu_ms'] / r['driver_cpu_ms']:.2f}")
        lines.append(f"| {r['family']} | {r['problem']} | {r['ours_ms']:.0f} | {r['ours_min_ms']:.0f} | "
                     f"{r['ours_cpu_ms']:.0f} | {driver} | {r['ours_codes']} / {r['driver_codes']} |")
    lines += ["", "| family | problems timed against the driver | ratio plan / driver, wall | ratio plan / driver, CPU |",
              "|---|---:|---:|---:|"]
    for family in sorted({r["family"] for r in rows}):
        timed = [r for r in rows if r["family"] == family and r["driver_ms"] is not None]
        if not timed:
            lines.append(f"| {family} | 0 | | |")
            continue
        wall = _geomean([r["ours_ms"] / r["driver_ms"] for r in timed])
        cpu = _geomean([r["ours_cpu_ms"] / r["driver_cpu_ms"] for r in timed])
        lines.append(f"| {family} | {len(timed)} | {wall:.2f} | {cpu:.2f} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=7, help="calls per problem and route (default 7)")
    parser.add_argument("--no-record", action="store_true", help=f"do not append the tables to {RESULTS.name}")
    args = parser.parse_args()
    entries = json.loads((CORPUS / "index.json").read_text())["problems"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src")] + sys.path))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    load_before = os.getloadavg()[0]
    started = datetime.datetime.now(datetime.timezone.utc)
    rows = [_measure(entry, args.calls, env) for entry in entries]
    load_after = os.getloadavg()[0]
    tables = _tables(rows)
    print(tables)
    print(f"\nload average {load_before:.1f} -> {load_after:.1f}")
    if not args.no_record:
        command = "PYTHONPATH=src python benchmarks/pddl_corpus.py" + (
            f" --calls {args.calls}" if args.calls != 7 else "")
        section = (
            f"\n## PDDL corpus: `llmtamp plan` vs Fast Downward's driver ({started:%Y-%m-%d %H:%M} UTC)\n\n"
            f"Machine: {machine(load_before)}, other agents running  \nCommand: `{command}` ({args.calls} cold calls per problem "
            f"and route, alternating; default search, bound infinity; medians; ratios are geometric means over a family's problems, < 1: `plan` is faster; CPU counts the process and all its children; bytecode caching on for both)\n\n{tables}\n"
        )
        with RESULTS.open("a") as f:
            f.write(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
