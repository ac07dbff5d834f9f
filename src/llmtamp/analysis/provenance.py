"""What ran: the sweep log a sweep leaves beside its store, and the report's "What was run" section.

`log_sweep(db, spec_path, ...)` appends one JSON line per sweep (`study`, `sweep`) to
`<store>.artifacts/sweeps.jsonl`: the spec file, its SHA-256 and text, when the sweep started and finished, the
code version, the workers and executor, and the machine (CPUs, memory, platform, Python). `what_ran(table,
report_dir)` reads that log (when the source is a store that has one) and the runs themselves (profile,
settings, time limits, seeds, models, code versions: what every record carries) into the report's header, so a
report says what it is a report of even when it is read far from the machine that ran it.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from llmtamp.analysis.document import Block, Bullets, Heading, Paragraph, Table
from llmtamp.analysis.load import RunTable
from llmtamp.records import RunRecord

SWEEP_LOG = "sweeps.jsonl"


def sweep_log_path(db: str | Path) -> Path:
    from llmtamp.experiments.sweep import artifacts_root

    return artifacts_root(db) / SWEEP_LOG


def machine() -> dict[str, Any]:
    """The machine a sweep ran on: CPU count (and the ones this process may use), memory, platform, Python."""
    info: dict[str, Any] = {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                            "cpu_model": platform.processor() or platform.machine()}
    if hasattr(os, "sched_getaffinity"):
        info["cpus_usable"] = len(os.sched_getaffinity(0))
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu_model"] = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                info["memory_gb"] = round(int(line.split()[1]) / 2**20, 1)
                break
    except OSError:
        pass
    return info


def log_sweep(db: str | Path, spec_path: str | Path, started: float, finished: float, *, workers: int | None,
              executor: str, ran: int, resumed: int) -> None:
    """Append this sweep's line to the store's sweep log (never fatal: the store is what counts)."""
    from llmtamp.version import code_version

    path = Path(spec_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        text = ""
    line = {
        "spec": str(path.absolute()), "spec_sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(),
        "spec_text": text, "started": _iso(started), "finished": _iso(finished), "code_version": code_version(),
        "workers": workers, "executor": executor, "ran": ran, "resumed": resumed, "machine": machine(),
    }
    log_file = sweep_log_path(db)
    try:
        log_file.parent.mkdir(parents=True, exist_ok=True)
        with log_file.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(line) + "\n")
    except OSError:
        pass


def read_sweeps(db: str | Path) -> list[dict[str, Any]]:
    """The sweep log's lines, oldest first ([] without a log; a line cut short is skipped)."""
    try:
        lines = sweep_log_path(db).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    out = []
    for line in lines:
        try:
            entry = json.loads(line)
        except ValueError:
            continue
        if isinstance(entry, dict):
            out.append(entry)
    return out


def _iso(t: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t))


def shown_path(path: str | Path, report_dir: Path) -> str:
    """A path as the report names it, never absolute: relative to the folder the report sits in (a study's DIR)
    when it is inside it or beside it, else its file name (a spec elsewhere: its hash and text are in the log)."""
    relative = os.path.relpath(Path(path).absolute(), report_dir.absolute().parent)
    return Path(path).name if relative.startswith(os.pardir + os.sep + os.pardir) else relative


def _runs(n: int) -> str:
    return f"{n} run" + ("" if n == 1 else "s")


def _model_kind(model: str) -> str:
    if model == "none":
        return "no LLM (engineered planners)"
    if model.startswith("sim:"):
        return "SIMULATED LLM (llmtamp.sim)"
    if model.startswith("local:"):
        return "embedded local model (llama.cpp)"
    if model.startswith("scripted:"):
        return "scripted answers"
    return "provider model"


def _grids(records: list[RunRecord]) -> Table:
    """The runs as grids: cells (planner, domain, model) with the same seeds and limit are one row."""
    cells: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        cells[(r.planner, r.domain, r.model)].append(r)
    from llmtamp.analysis.analyze import domain_sort_key, planner_sort_key

    # per (model, limits, seeds, domain): its planners; then domains with the same planners share a row, so a
    # row is a full product (planners x domains x seeds), as a grid of the spec is
    planners: dict[tuple, set[str]] = defaultdict(set)
    for (planner, domain, model), rs in cells.items():
        key = (model, tuple(sorted({r.time_limit_s for r in rs})), tuple(sorted({r.seed for r in rs})), domain)
        planners[key].add(planner)
    rows: dict[tuple, list[str]] = defaultdict(list)
    for (model, limits, seeds, domain), names in planners.items():
        rows[(model, limits, seeds, tuple(sorted(names, key=planner_sort_key)))].append(domain)
    body = []
    def order(kv: tuple) -> tuple:  # baselines first, then by model, limit, seeds and the first domain
        (model, limits, seeds, _), domains = kv
        return (model != "none", model, limits, seeds, min(domain_sort_key(d) for d in domains))

    for (model, limits, seeds, names), domains in sorted(rows.items(), key=order):
        body.append([", ".join(names), ", ".join(sorted(domains, key=domain_sort_key)), model, _seeds_text(seeds),
                     ", ".join(f"{t:g}" for t in limits), str(len(names) * len(domains) * len(seeds))])
    return Table(["planners", "domains", "model", "seeds", "time limit (s)", "runs"], body,
                 [False, False, False, False, True, True])


def _seeds_text(seeds: tuple[int, ...]) -> str:
    if len(seeds) > 2 and seeds == tuple(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]} ({len(seeds)})"
    return ", ".join(map(str, seeds))


def _settings_lines(records: list[RunRecord]) -> list[str]:
    """Per profile: how many runs, and every setting some run had at another value than the profile's."""
    from llmtamp.errors import LlmTampError
    from llmtamp.settings import make_settings

    by_profile: dict[str, list[RunRecord]] = defaultdict(list)
    for r in records:
        by_profile[r.profile].append(r)
    lines = []
    for profile, rs in sorted(by_profile.items()):
        try:
            defaults = make_settings(profile, {}).as_flat_dict()
        except LlmTampError:
            lines.append(f"profile {profile!r} ({_runs(len(rs))}): not a profile of this code version")
            continue
        changed: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        for r in rs:
            try:
                settings = json.loads(r.settings_json or "{}")
            except ValueError:
                continue
            for key, value in settings.items():
                if key in defaults and value != defaults[key]:
                    changed[key][json.dumps(value)] += 1
        diff = "; ".join(f"{k} = {', '.join(f'{v} ({_runs(n)})' for v, n in sorted(vs.items()))}"
                         for k, vs in sorted(changed.items()))
        lines.append(f"profile {profile} ({_runs(len(rs))}): "
                     + (f"settings other than the profile's: {diff}" if diff else "every setting at the profile's value"))
    return lines


def what_ran(table: RunTable, report_dir: Path) -> list[Block]:
    """The report's "What was run" section: source, spec, dates, machine, code, settings, models, grids."""
    records = table.records
    kind = "results store" if table.kind == "sqlite" else "CSV"
    items = [f"Source: {shown_path(table.source, report_dir)} ({kind}, {len(records)} runs; paths in this report "
             "are relative to the folder that holds the report folder)"]
    sweeps = read_sweeps(table.source) if table.kind == "sqlite" else []
    for entry in sweeps:
        m = entry.get("machine") or {}
        memory = f", {m['memory_gb']:g} GB memory" if m.get("memory_gb") else ""
        cpus = f"{m.get('cpus')} CPUs" + (f" ({m['cpus_usable']} usable)" if m.get("cpus_usable") not in (None, m.get("cpus")) else "")
        items.append(
            f"Sweep of spec {shown_path(entry.get('spec', '?'), report_dir)} (SHA-256 {str(entry.get('spec_sha256', ''))[:16]}): "
            f"{entry.get('started')} to {entry.get('finished')}, {entry.get('ran')} runs run, {entry.get('resumed')} "
            f"resumed, {entry.get('workers') or 'spec'} workers ({entry.get('executor')}), code {entry.get('code_version')}; "
            f"machine: {cpus}{memory}, {m.get('cpu_model', '?')}, {m.get('platform', '?')}, Python {m.get('python', '?')}")
    if not sweeps:
        items.append("No sweep log (`<store>.artifacts/sweeps.jsonl`, written by `llmtamp study` and `sweep`): "
                     "spec, dates and machine unknown")
    versions = sorted({r.code_version for r in records if r.code_version})
    items.append(f"Code version of the runs: {', '.join(versions) or 'not recorded'}")
    items += [f"Settings: {line}" for line in _settings_lines(records)]
    models = sorted({r.model for r in records}, key=lambda m: (m != "none", m))
    items.append("Models: " + "; ".join(f"{m} ({_model_kind(m)})" for m in models))
    items.append(f"Report written {_iso(time.time())}")
    return [Heading(2, "What was run"), Bullets(items), Paragraph("The runs, as grids (cells with the same seeds "
                                                                  "and time limit share a row):"), _grids(records)]
