"""Harness overhead per run with a trivial run function, and the wall time of configs/smoke.toml.

Every run still gets its own process (forked from the forkserver), its limits, temp dir, seed,
artifacts and one committed row; the trivial run function does no work, so the time per run is
the harness's own cost. Target: <= 50 ms per run.

    PYTHONPATH=src python benchmarks/harness.py [--runs 200] [--smoke] [--no-record]

Prints a table and appends it to benchmarks/RESULTS.md (machine, date, command).
"""

from __future__ import annotations

import datetime
import os
import sys
import time
from pathlib import Path

# Only light imports up here: multiprocessing re-executes the main script's top level in every run
# process (as it does for any script), so heavy imports belong inside the functions. The `llmtamp`
# console script and `python -m llmtamp.cli` have a light top level too.

ROOT = Path(__file__).resolve().parents[1]
TRIVIAL = "llmtamp.experiments.trivial:trivial"


def trivial_spec(runs: int, workers: int):
    from llmtamp.experiments.spec import parse_spec

    return parse_spec({"name": "bench", "run_fn": TRIVIAL, "workers": workers,
                       "grid": [{"planners": ["adaptive"], "domains": ["blocked"], "seeds": runs}]})


def bench_supervisor(runs: int, workers: int, tmp: Path) -> float:
    from llmtamp.experiments.isolation import Supervisor
    from llmtamp.records import RunSpec

    sup = Supervisor(TRIVIAL, workers)
    list(sup.run([RunSpec("adaptive", "blocked", 0, run_id="warm")]))  # start the forkserver
    specs = [RunSpec("adaptive", "blocked", s, run_id=f"r{s}", artifacts_dir=str(tmp / f"sup{workers}" / f"r{s}"))
             for s in range(runs)]
    t0 = time.perf_counter()
    n = sum(1 for _ in sup.run(specs))
    return (time.perf_counter() - t0) / n


def bench_sweep(runs: int, workers: int, tmp: Path, executor: str) -> float:
    from llmtamp.experiments.sweep import run_sweep

    db = tmp / f"{executor}{workers}.sqlite"
    t0 = time.perf_counter()
    result = run_sweep(trivial_spec(runs, workers), db, executor=executor, progress=False)
    assert result.ran == runs, result
    return (time.perf_counter() - t0) / runs


def bench_cli(runs: int, workers: int, tmp: Path) -> float:
    """The user's path: `llmtamp sweep` in a fresh interpreter, its start-up included."""
    import subprocess

    spec = tmp / "cli.toml"
    spec.write_text(f'name = "cli"\nrun_fn = "{TRIVIAL}"\n[[grid]]\nplanners = ["adaptive"]\n'
                    f'domains = ["blocked"]\nseeds = {runs}\n')
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db", str(tmp / "cli.sqlite"),
                    "--workers", str(workers), "--no-progress"], env=env, check=True, capture_output=True)
    return (time.perf_counter() - t0) / runs


def bench_smoke(tmp: Path) -> tuple[float, str]:
    from llmtamp.experiments.spec import load_spec
    from llmtamp.experiments.store import ResultsStore
    from llmtamp.experiments.sweep import run_sweep

    spec = load_spec(ROOT / "configs" / "smoke.toml")
    t0 = time.perf_counter()
    result = run_sweep(spec, tmp / "smoke.sqlite", progress=False)
    wall = time.perf_counter() - t0
    with ResultsStore(tmp / "smoke.sqlite", readonly=True) as store:
        status = store.status()
    return wall, f"{result.ran} runs, outcomes {status['by_outcome']}"


def command_line() -> str:
    """This benchmark's command line, as RESULTS.md quotes it."""
    return "PYTHONPATH=src python benchmarks/" + " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])


def utc_stamp() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def append_results(text: str) -> None:
    """Append a section to benchmarks/RESULTS.md."""
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)


def machine(load_at_start: float | None = None) -> str:
    """The machine for a RESULTS.md section: CPU, cores, Python, OS and the load average (1 min) at the end, and
    at the start when given: the machine is shared, so the load says how much the timings can be trusted. The one
    copy of this helper; the other benchmarks import it."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    end = os.getloadavg()[0]
    load = (f"load average {load_at_start:.1f} at the start, {end:.1f} at the end" if load_at_start is not None
            else "load average at the end " + ", ".join(f"{x:.1f}" for x in os.getloadavg()))
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} "
            f"{platform.release()}; {load} (shared machine)")


def main() -> int:
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=200, help="trivial runs per measurement")
    ap.add_argument("--smoke", action="store_true", help="also time configs/smoke.toml (needs llmtamp.runs)")
    ap.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    args = ap.parse_args()

    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for workers in (1, 2):
            ms = bench_supervisor(args.runs, workers, tmp) * 1000
            rows.append((f"isolated runs only, {workers} worker(s)", f"{ms:.1f} ms/run", "ok" if ms <= 50 else "OVER"))
        for workers in (1, 2):
            ms = bench_sweep(args.runs, workers, tmp, "local") * 1000
            rows.append((f"full sweep (store, artifacts), local, {workers} worker(s)", f"{ms:.1f} ms/run",
                         "ok" if ms <= 50 else "OVER"))
        ms = bench_cli(args.runs, 2, tmp) * 1000
        rows.append(("`llmtamp sweep` CLI, 2 workers, incl. interpreter start-up", f"{ms:.1f} ms/run",
                     "ok" if ms <= 50 else "OVER"))
        ms = bench_sweep(args.runs, 2, tmp, "dask") * 1000
        rows.append(("full sweep, dask LocalCluster (threads), 2 workers, incl. cluster start", f"{ms:.1f} ms/run",
                     "ok" if ms <= 50 else "OVER"))
        if args.smoke:
            wall, what = bench_smoke(tmp)
            rows.append(("configs/smoke.toml, wall time", f"{wall:.1f} s", what))

    width = max(len(r[0]) for r in rows)
    lines = [f"| {'measurement':<{width}} | result | target 50 ms/run |", f"|{'-' * (width + 2)}|--------|------|"]
    lines += [f"| {a:<{width}} | {b} | {c} |" for a, b, c in rows]
    table = "\n".join(lines)
    print(table)
    if not args.no_record:
        append_results(f"\n## harness overhead ({utc_stamp()})\n\nMachine: {machine()}  \nCommand: `{command_line()}` "
                       f"({args.runs} runs per row)\n\n{table}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
