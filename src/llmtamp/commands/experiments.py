"""`llmtamp sweep | status | export | study`: run sweeps into a results store and read it back."""

from __future__ import annotations

import argparse
import json
import signal
import time
from pathlib import Path

from llmtamp.commands.arguments import path
from llmtamp.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep", help="run (or resume) a sweep spec into a results store",
        description="Exit code 0 when every run of the spec is stored with an outcome other than error; 1 when "
                    "runs ended in error (counted on stderr) or were lost by the executor; 2 for bad input.")
    p.add_argument("spec", type=path, help="sweep spec (TOML)")
    p.add_argument("--db", required=True, type=path, help="results store (SQLite); runs already in it are skipped (refused if stored under another time limit, profile or settings)")
    _add_run_options(p)
    p.set_defaults(handler=_sweep)

    p = subparsers.add_parser("status", help="progress and outcomes of a running or finished sweep")
    p.add_argument("db", type=path, help="results store")
    p.add_argument("--json", action="store_true", help='print {"total": n, "done": n, "by_outcome": {...}}')
    p.set_defaults(handler=_status)

    p = subparsers.add_parser(
        "export", help="write a results store as CSV and/or Parquet (one row per run)",
        description="Each output is written to a temporary file beside it that then replaces it, so a failed export "
                    "leaves the previous file. A symlink is followed: the file it points to is replaced and the link "
                    "stays. A folder, device, FIFO or socket is refused.")
    p.add_argument("db", type=path, help="results store")
    p.add_argument("--csv", type=path, metavar="FILE", help="CSV output (a regular file; a symlink is followed)")
    p.add_argument("--parquet", type=path, metavar="FILE", help="Parquet output (a regular file; a symlink is followed)")
    p.set_defaults(handler=_export)

    p = subparsers.add_parser("study", help="run a sweep into DIR/results.sqlite, then write DIR/report")
    p.add_argument("spec", type=path, help="sweep spec (TOML)")
    p.add_argument("--out", required=True, type=path, metavar="DIR", help="output directory")
    _add_run_options(p)
    p.set_defaults(handler=_study)


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, help="concurrent runs (default: the spec's workers)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool (default) or a Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786); without it a local cluster is started")
    p.add_argument("--run-fn", metavar="MODULE:FUNCTION", help="override the spec's run function")
    p.add_argument("--no-progress", action="store_true", help="no live progress display")
    p.add_argument("--retry-errors", action="store_true",
                   help="run again the stored runs whose outcome is error (e.g. after setting a missing key)")


def _run(args: argparse.Namespace, db: Path, shown: Path) -> int:
    """Run the sweep into `db` (`shown`: the path as the user gave it, for the `results:` line on stdout)."""
    from rich.console import Console

    from llmtamp.experiments.display import print_summary
    from llmtamp.experiments.spec import load_spec
    from llmtamp.experiments.sweep import run_sweep

    spec = load_spec(args.spec)
    if args.run_fn:
        spec.run_fn = args.run_fn
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers: expected a positive integer, got {args.workers}")
    # a polite kill (SIGTERM) stops the runs and leaves the store as consistent as a SIGKILL does
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    console = Console(stderr=True)
    started = time.time()
    result = run_sweep(spec, db, args.executor, args.workers, args.scheduler, not args.no_progress, console,
                       retry_errors=args.retry_errors)
    from llmtamp.analysis.provenance import log_sweep  # what the report's "What was run" reads

    log_sweep(db, args.spec, started, time.time(), workers=args.workers or spec.workers, executor=args.executor,
              ran=result.ran, resumed=result.skipped)
    records = result.records
    print_summary(console, records, f"{spec.name}: {result.ran} run now, {result.skipped} resumed")
    print(f"results: {shown} ({len(records)} runs)", flush=True)
    errors = sum(r.outcome == "error" for r in records)
    if errors:  # a crash, a kill by the kernel or an exception: the sweep did not measure what it was asked to
        console.print(f"[red]{errors} of {len(records)} runs ended in error (their `error` column says why); "
                      "fix the cause and run the sweep again with --retry-errors")
    if result.lost:
        console.print(f"[red]{len(result.lost)} runs lost by the executor (no row written); run the sweep again")
    return 1 if errors or result.lost else 0


def _sweep(args: argparse.Namespace) -> int:
    code = _run(args, Path(args.db).absolute(), Path(args.db))
    print(f"report: llmtamp report {args.db} --out DIR")
    return code


def _study(args: argparse.Namespace) -> int:
    out = Path(args.out).absolute()
    code = _run(args, out / "results.sqlite", Path(args.out) / "results.sqlite")
    try:
        from llmtamp.analysis import write_report
    except ImportError as exc:
        raise ConfigError(f"study: the report needs llmtamp.analysis.write_report ({exc})") from exc
    md = write_report(out / "results.sqlite", out / "report", write_json=True)
    print(f"report: {Path(args.out) / 'report' / md.name} (+ .html, {_figure_count(md.parent)} figures)")
    return code


def _figure_count(report_dir: Path) -> int:
    from llmtamp.analysis.report import FIGURES_DIR

    return len(list((report_dir / FIGURES_DIR).glob("*.png")))


def _status(args: argparse.Namespace) -> int:
    from llmtamp.experiments.store import ResultsStore

    with ResultsStore(args.db, readonly=True) as store:
        status = store.status()
        if args.json:
            print(json.dumps(status))
            return 0
        records = store.records()
    from rich.console import Console

    from llmtamp.experiments.display import print_summary

    outcomes = ", ".join(f"{o} {n}" for o, n in status["by_outcome"].items()) or "none yet"
    console = Console()
    print_summary(console, records, f"{args.db}")
    console.print(f"{status['done']}/{status['total']} runs done ({outcomes})")
    return 0


def _export(args: argparse.Namespace) -> int:
    from llmtamp.experiments.store import ResultsStore

    if not args.csv and not args.parquet:
        raise ConfigError("export: give --csv FILE and/or --parquet FILE")
    if args.csv and args.parquet and Path(args.csv).resolve() == Path(args.parquet).resolve():
        raise ConfigError(f"export: --csv {args.csv} and --parquet {args.parquet} name the same file")
    with ResultsStore(args.db, readonly=True) as store:
        if args.csv:
            n = store.export_csv(args.csv)
        if args.parquet:
            n = store.export_parquet(args.parquet)
    print(f"exported {n} runs")
    return 0
