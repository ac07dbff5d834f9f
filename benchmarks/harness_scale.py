"""Scale check of the harness: a sample of the paper grid against the simulated LLM (zero latency) through
`llmtamp sweep`, once with the local executor and once with Dask on a local cluster.

The sample keeps every configuration of configs/paper.toml (planner x domain x model) and `--seeds` seeds of
each; the three real models become three simulated ones (ideal, PDDL errors, pose collisions), so the grid's
shape, run ids and store stay those of a real study. Runs get `--time-limit` seconds (the paper's 300 would only
matter for runs that hang). Records runs per hour, store size (SQLite plus artifacts), the peak memory of the
whole process tree (sampled from /proc), and checks that every planned run has exactly one row.

    PYTHONPATH=src python benchmarks/harness_scale.py [--seeds 1] [--dask-seeds 0] [--workers 2] [--no-record]

Prints a table and appends it to benchmarks/RESULTS.md (machine, date, command).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIM_MODELS = {
    "gemini:gemini-2.5-flash": "sim:ideal",
    "gemini:gemini-3-flash-preview": "sim:p_invalid=0.1,p_precondition=0.1",
    "openai:gpt-5-mini": "sim:p_collide=0.2",
}


def sample_toml(seeds: int, time_limit: float, workers: int, domain: str | None = None) -> str:
    """configs/paper.toml with `seeds` seeds, simulated models, no cache and no quotas; with `domain`, only its
    first [[grid]] block, on that domain alone."""
    text = (ROOT / "configs" / "paper.toml").read_text()
    if domain:
        first = text.index("[[grid]]")
        second = text.find("[[grid]]", first + 1)
        text = text[:second] if second > 0 else text
        text = re.sub(r"^domains = .*$", f'domains = ["{domain}"]', text, flags=re.MULTILINE)
    text = re.sub(r"^seeds = .*$", f"seeds = {seeds}", text, flags=re.MULTILINE)
    text = re.sub(r"^time_limit_s = .*$", f"time_limit_s = {time_limit}", text, flags=re.MULTILINE)
    text = re.sub(r"^workers = .*$", f"workers = {workers}", text, flags=re.MULTILINE)
    text = re.sub(r"^cache_(mode|path) = .*$", "", text, flags=re.MULTILINE)
    text = re.sub(r'^"?llm\.cache_mode"? = .*$', "", text, flags=re.MULTILINE)
    text = re.sub(r"^\[rate_limits\]\n(?:.+\n)*", "", text, flags=re.MULTILINE)
    for real, sim in SIM_MODELS.items():
        text = text.replace(f'"{real}"', f'"{sim}"')
    return text


def _tree_rss(root: int) -> int:
    """Resident bytes of `root` and all its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            pages = int((entry / "statm").read_text().split()[1])
        except (OSError, ValueError, IndexError):
            continue
        pid = int(entry.name)
        children.setdefault(ppid, []).append(pid)
        rss[pid] = pages * os.sysconf("SC_PAGE_SIZE")
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


def run_sweep_cli(spec: Path, db: Path, workers: int, executor: str) -> dict:
    cmd = [sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db", str(db), "--workers", str(workers),
           "--executor", executor, "--no-progress"]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = [0]

    def watch() -> None:
        while proc.poll() is None:
            peak[0] = max(peak[0], _tree_rss(proc.pid))
            time.sleep(0.5)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    _, err = proc.communicate()
    wall = time.perf_counter() - start
    watcher.join()
    return {"rc": proc.returncode, "wall_s": wall, "peak_rss": peak[0], "stderr": err[-2000:]}


def check_store(db: Path, spec_path: Path) -> dict:
    sys.path.insert(0, str(ROOT / "src"))
    from llmtamp.experiments.spec import load_spec

    planned = {r.key() for r in load_spec(spec_path).runs()}
    con = sqlite3.connect(db)
    rows = con.execute("SELECT planner, domain, model, seed, outcome FROM runs").fetchall()
    con.close()
    keys = [r[:4] for r in rows]
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r[4]] = outcomes.get(r[4], 0) + 1
    artifacts = db.with_name(db.stem + ".artifacts")
    size = sum(f.stat().st_size for f in db.parent.glob(db.name + "*") if f.is_file())
    size += sum(f.stat().st_size for f in artifacts.rglob("*") if f.is_file()) if artifacts.exists() else 0
    return {
        "planned": len(planned), "rows": len(rows), "lost": len(planned - set(keys)),
        "duplicated": len(keys) - len(set(keys)), "extra": len(set(keys) - planned), "outcomes": outcomes,
        "store_mb": size / 1e6, "db_mb": db.stat().st_size / 1e6,
    }


def measure(name: str, seeds: int, executor: str, workers: int, time_limit: float, tmp: Path,
            domain: str | None = None) -> dict:
    spec = tmp / f"{name}.toml"
    spec.write_text(sample_toml(seeds, time_limit, workers, domain))
    db = tmp / f"{name}.sqlite"
    run = run_sweep_cli(spec, db, workers, executor)
    store = check_store(db, spec)
    solved = store["outcomes"].get("solved", 0)
    return {"name": name, "executor": executor, **run, **store, "solved": solved,
            "runs_per_hour": store["rows"] / run["wall_s"] * 3600}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=1, help="seeds per configuration, local executor")
    parser.add_argument("--dask-seeds", type=int, default=1, help="seeds per configuration, Dask (0: skip)")
    parser.add_argument("--dask-domain", default="packing-3", help="the Dask sample: the first grid on this domain")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    args = parser.parse_args()
    os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]).strip(os.pathsep)
    results = []
    with tempfile.TemporaryDirectory(prefix="harness-scale-") as tmp:
        results.append(measure("local", args.seeds, "local", args.workers, args.time_limit, Path(tmp)))
        if args.dask_seeds:
            results.append(measure("dask", args.dask_seeds, "dask", args.workers, args.time_limit, Path(tmp),
                                   args.dask_domain))
    header = ("| executor | runs planned | rows | lost | duplicated | solved | wall min | runs/hour | store MB "
              "(db MB) | peak RSS MB | sweep rc |")
    lines = [header, "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in results:
        lines.append(f"| {r['executor']} | {r['planned']} | {r['rows']} | {r['lost']} | {r['duplicated']} | {r['solved']} "
                     f"| {r['wall_s'] / 60:.1f} | {r['runs_per_hour']:.0f} | {r['store_mb']:.1f} ({r['db_mb']:.1f}) "
                     f"| {r['peak_rss'] / 1e6:.0f} | {r['rc']} |")
    outcome_lines = [f"- {r['executor']}: outcomes {r['outcomes']}" for r in results]
    table = "\n".join(lines)
    print(table)
    print("\n".join(outcome_lines))
    for r in results:
        if r["rc"] != 0:
            print(f"{r['executor']} sweep stderr: {r['stderr']}", file=sys.stderr)
    if not args.no_record:
        load = os.getloadavg()[0]
        cmd = "python benchmarks/harness_scale.py " + " ".join(sys.argv[1:])
        with (ROOT / "benchmarks" / "RESULTS.md").open("a") as fh:
            fh.write(
                f"\n## Harness scale: paper grid sample on the simulated LLM ({datetime.date.today()})\n\n"
                f"Machine: {platform.machine()}, {os.cpu_count()} cores shared with other agents' jobs, Python "
                f"{platform.python_version()}; load average at the end {load:.1f}. Command: `{cmd}`. The sample is "
                f"every configuration of configs/paper.toml with {args.seeds} seed(s) (Dask: the first grid on "
                f"{args.dask_domain}, {args.dask_seeds} seed(s)), the "
                f"three models replaced by {', '.join(SIM_MODELS.values())}, zero latency, {args.time_limit:g} s "
                "per run. Peak RSS is the whole sweep process tree (driver, run processes, simulator, FD).\n\n"
                + table + "\n\n" + "\n".join(outcome_lines) + "\n"
            )
    return 0 if all(r["lost"] == 0 and r["duplicated"] == 0 and r["rc"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
