"""The sweep driver: expand a spec, skip what the store already holds, run the rest on an executor,
and write each finished record to the store as it arrives (the driver is the store's only writer).

Resuming is the same call again: runs whose key (RunSpec.key() == RunRecord.key()) is stored are skipped; runs that were in
flight when a sweep died have no row and run again from scratch (their artifacts are replaced). Stored
`error` rows stay unless the sweep is run with `retry_errors` (`--retry-errors`); errors a user can fix
(unknown provider, missing key, unreadable scripted file, impossible domain) fail the spec before any run.
The driver expands the run list once and reads the store once; its result carries the sweep's records, so the
command that called it reports them without reading the store again.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator

from rich.console import Console

from llmtamp.errors import ConfigError
from llmtamp.experiments.display import SweepProgress
from llmtamp.experiments.executors import make_executor
from llmtamp.experiments.spec import BUILT_IN_RUN_FNS, SweepSpec, check_runnable
from llmtamp.experiments.store import ResultsStore
from llmtamp.records import RunRecord, RunSpec

LOG = logging.getLogger(__name__)


@dataclass
class SweepResult:
    db: Path
    total: int
    skipped: int  # already in the store when the sweep started
    ran: int
    lost: list[tuple[RunSpec, str]] = field(default_factory=list)  # runs the executor lost (no row; rerun to retry)
    records: list[RunRecord] = field(default_factory=list)  # the stored records of the sweep's runs, in store order


def artifacts_root(db: str | Path) -> Path:
    """Per-run artifact directories live next to the store: results.sqlite -> results.artifacts/<run_id>/."""
    db = Path(db)
    return db.with_name(db.stem + ".artifacts")


def plan_runs(spec: SweepSpec, db: str | Path) -> list[RunSpec]:
    """The sweep's runs with their artifact dirs and, for rate-limited providers, the shared limiter state."""
    # absolute: run processes work in their own temp dir, where a relative path would lose the artifacts
    db = Path(db).absolute()
    return [_with_limiter_state(run, db) for run in spec.runs(artifacts_root(db))]


def _with_limiter_state(run: RunSpec, db: Path) -> RunSpec:
    """One limiter state per quota, shared by every run process of every sweep on this store."""
    if run.rate_limit is None or run.rate_limit.state_path:
        return run
    slug = re.sub(r"[^A-Za-z0-9.+-]+", "_", run.rate_limit.quota)
    state = str(db.with_name(f"{db.stem}.ratelimit-{slug}.sqlite"))
    return replace(run, rate_limit=replace(run.rate_limit, state_path=state))


def _refuse_changed_runs(runs: list[RunSpec], stored: list[RunRecord], db: str | Path) -> None:
    """Resuming skips a stored run by its key alone, so a stored run that ran under another time limit, profile
    or settings than the spec now asks would be reported as the spec's: refuse the sweep instead."""
    wanted = {r.key(): r for r in runs}
    for rec in stored:
        spec = wanted.get(rec.key())
        if spec is None or rec.outcome == "error":  # an error row is run again (--retry-errors) or ignored
            continue
        keep = 1 if rec.settings_json in ("", "{}") else 3  # a store from before settings were recorded: the limit
        ran: tuple = (rec.time_limit_s, rec.profile, json.loads(rec.settings_json or "{}"))[:keep]
        asked: tuple = (spec.time_limit_s, spec.settings.profile,
                        json.loads(json.dumps(spec.settings.as_flat_dict())))[:keep]
        if ran != asked:
            diffs = [f"{n} {a!r} (stored: {b!r})" for n, a, b in zip(("time_limit_s", "profile"), asked, ran) if a != b]
            if len(ran) == 3:
                diffs += [f"{k} {asked[2].get(k)!r} (stored: {ran[2].get(k)!r})"
                          for k in sorted(set(asked[2]) | set(ran[2])) if asked[2].get(k) != ran[2].get(k)]
            what = ", ".join(diffs)
            raise ConfigError(f"{db}: run {rec.run_id} is stored with another set-up than the spec asks: {what}; "
                              "store these runs elsewhere (sweep: another --db; study: another --out), or use "
                              "the spec they were run with")


def run_sweep(
    spec: SweepSpec,
    db: str | Path,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    console: Console | None = None,
    retry_errors: bool = False,
) -> SweepResult:
    """Run every run of `spec` not yet in the store `db`; returns counts (the records are in the store).

    Before any run, the built-in run function's models and domains are checked (`check_runnable`).
    `retry_errors` first removes the stored rows of this sweep's runs whose outcome is `error`, so they run again.
    """
    from llmtamp.llm.models import preload_modules
    from llmtamp.sim.launch import sweep_servers

    if spec.run_fn in BUILT_IN_RUN_FNS:
        check_runnable(spec)
    runs = plan_runs(spec, db)
    keys = {r.key() for r in runs}
    ex = make_executor(executor, spec.run_fn, workers or spec.workers, spec.grace_s, scheduler,
                       preload_modules(r.model for r in runs))
    with _sole_writer(Path(db)), ResultsStore(db) as store:
        stored = store.records()  # the one read: this driver is the store's only writer from here on
        _refuse_changed_runs(runs, stored, db)
        store.plan(runs)
        if retry_errors:
            dropped = store.drop_errors([r.key() for r in runs])
            stored = [r for r in stored if not (r.outcome == "error" and r.key() in keys)]
            LOG.info("sweep %s: %d error rows removed to run again", spec.name, dropped)
        stored_keys = {r.key() for r in stored}
        pending = [r for r in runs if r.key() not in stored_keys]
        done = [r for r in stored if r.key() in keys]
        LOG.info("sweep %s: %d runs, %d already stored, %d to run", spec.name, len(runs), len(done), len(pending))
        ran = 0
        with SweepProgress(len(runs), done, console=console, enabled=progress) as bar, sweep_servers(pending) as pending:
            for record in ex.run(pending):
                if store.add(record):
                    ran += 1
                    done.append(record)
                bar.update(record)
    return SweepResult(Path(db), len(runs), len(runs) - len(pending), ran, list(ex.failures), done)


@contextlib.contextmanager
def _sole_writer(db: Path) -> Iterator[None]:
    """Hold an exclusive lock on `<db>.lock` for the sweep: a second driver on the same store is refused.

    The kernel drops the lock when the driver dies, however it dies, so a killed sweep never blocks a resume.
    The lock sits next to the resolved file, so a second driver reaching the store through a symlink is refused too.
    """
    db.parent.mkdir(parents=True, exist_ok=True)
    try:
        real = db.resolve()
    except (RuntimeError, OSError) as exc:  # a symlink loop (RuntimeError before Python 3.13)
        raise ConfigError(f"results store {db}: {exc}") from None
    with open(real.with_name(real.name + ".lock"), "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            raise ConfigError(f"{db}: another sweep (pid {fh.read().strip() or '?'}) is writing this store") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
