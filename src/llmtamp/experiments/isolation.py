"""Isolated runs: every run in a fresh process with a hard wall-clock limit, a memory cap, its own
temp dir and seed; whatever happens inside becomes a RunRecord.

The reference let runs overrun the 300 s limit by up to 1,145 s because it only checked the clock
between LLM calls. Here the supervising process kills the run's whole process group at
`time_limit_s + grace_s` and records a `timeout` with the counters of the run's last heartbeat.
A crash, a kill by the kernel or an exception becomes outcome `error` with its message.

Children come from a forkserver (a clean, single-threaded server process that has preloaded the
harness and the run function), so each run still gets its own address space while starting in a
few milliseconds instead of the ~100 ms of a fresh interpreter. As with every multiprocessing start
method but fork, each run process re-executes the top level of the main script, so scripts that
drive sweeps should import heavy modules inside functions (the `llmtamp` CLI does). The run
function's module should not start threads at import: the forkserver imports it once and forks.
"""

from __future__ import annotations

import ctypes
import json
import logging
import multiprocessing
import multiprocessing.forkserver
import multiprocessing.util
import os
import random
import resource
import shutil
import signal
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

from llmtamp import outcomes, version
from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import resolve_run_fn
from llmtamp.finish import finish
from llmtamp.heartbeat import read_heartbeat
from llmtamp.llm.accounting import LEDGER_LOG, TokenLedger
from llmtamp.records import RunRecord, RunSpec

LOG = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1
_TMP_PREFIX = "llmtamp-run-"  # + the supervisor's pid + "-" + random


@dataclass
class _Child:
    spec: RunSpec
    process: multiprocessing.process.BaseProcess
    conn: Connection
    started: float
    deadline: float
    tmpdir: str
    message: tuple | None = None
    conn_open: bool = True


class Supervisor:
    """Runs RunSpecs in fresh child processes, at most `slots` at a time, each under hard limits."""

    def __init__(self, run_fn: str, slots: int = 1, grace_s: float = 1.0, start_method: str = "forkserver",
                 preload: Sequence[str] = ()):
        resolve_run_fn(run_fn)  # fail fast, in the caller, on a bad path
        if slots < 1:
            raise ConfigError(f"workers: expected a positive integer, got {slots!r}")
        self.run_fn = run_fn
        _remove_stale_tmpdirs()
        _pid_named_multiprocessing_tmpdir()
        self.slots = slots
        self.grace_s = grace_s
        self.ctx: Any = multiprocessing.get_context(start_method)  # typeshed's BaseContext lacks Process
        if start_method == "forkserver":
            # `preload`: what the runs import on top (their models' SDKs, `llm.models.preload_modules`); the
            # forkserver skips a module that does not import, and the run then reports the failure itself
            self.ctx.set_forkserver_preload([__name__, run_fn.partition(":")[0], *preload])
            # Run processes inherit the forkserver's string-hash seed; fix it (unless the user chose one)
            # so set and dict orders, and with them the runs, repeat from one sweep to the next.
            os.environ.setdefault("PYTHONHASHSEED", "0")
        os.environ.setdefault(version.ENV, version.code_version())  # asked of git once, not once per run

    def run(self, specs: Iterable[RunSpec]) -> Iterator[RunRecord]:
        """Yield one finished record per spec, in completion order; closing the iterator kills live runs."""
        pending = iter(specs)
        running: list[_Child] = []
        try:
            while True:
                while len(running) < self.slots:
                    spec = next(pending, None)
                    if spec is None:
                        break
                    try:
                        running.append(self._launch(spec))
                    except OSError as exc:  # no fork, no disk: this run fails, the sweep goes on
                        LOG.error("could not start run %s: %s", spec.run_id, exc)
                        yield _finalize(outcomes.failed(f"could not start the run: {exc}"), spec)
                if not running:
                    return
                for child in self._wait(running):
                    running.remove(child)
                    yield self._finish(child)
        finally:
            for child in running:
                self._kill(child)
                shutil.rmtree(child.tmpdir, ignore_errors=True)

    def _launch(self, spec: RunSpec) -> _Child:
        tmpdir = tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{os.getpid()}-")
        spec = _absolute_paths(spec)  # the run process works in its temp dir: relative paths would point there
        spec = replace(spec, heartbeat_path=os.path.join(tmpdir, "heartbeat.json"))
        if spec.artifacts_dir:
            shutil.rmtree(spec.artifacts_dir, ignore_errors=True)  # leftovers of an interrupted attempt
            Path(spec.artifacts_dir).mkdir(parents=True)
            _event(spec, "harness.start", time_limit_s=spec.time_limit_s, pid_parent=os.getpid())
        recv, send = self.ctx.Pipe(duplex=False)
        process = self.ctx.Process(target=_child_main, args=(send, spec, self.run_fn, tmpdir), daemon=False,
                                   name=f"run-{spec.run_id or spec.planner.name}")
        started = time.monotonic()
        process.start()
        send.close()
        return _Child(spec, process, recv, started, started + spec.time_limit_s + self.grace_s, tmpdir)

    def _wait(self, running: list[_Child]) -> list[_Child]:
        """Block until at least one child finished (result, death or deadline); return those."""
        while True:
            now = time.monotonic()
            overdue = [c for c in running if now >= c.deadline and c.message is None]
            done = [c for c in running if c.message is not None or (not c.conn_open and not c.process.is_alive())]
            if overdue or done:
                return overdue + [c for c in done if c not in overdue]
            waitables = [c.conn for c in running if c.conn_open] + [c.process.sentinel for c in running]
            timeout = max(0.0, min(c.deadline for c in running) - now)
            for obj in wait(waitables, timeout):
                child = next((c for c in running if c.conn is obj), None)
                if child is not None:
                    self._receive(child)
                else:  # a sentinel: the process ended; take what it sent, if anything
                    child = next(c for c in running if c.process.sentinel == obj)
                    if child.conn_open and child.message is None and child.conn.poll():
                        self._receive(child)
                    child.conn_open = False

    @staticmethod
    def _receive(child: _Child) -> None:
        try:
            child.message = child.conn.recv()
        except (EOFError, OSError):
            child.conn_open = False

    def _finish(self, child: _Child) -> RunRecord:
        spec, elapsed = child.spec, time.monotonic() - child.started
        if child.message is not None:
            self._kill(child)  # reaps the child and any process it left behind
            record = _record_from_message(child.message)
        elif elapsed >= child.deadline - child.started:
            self._kill(child)
            record = _with_logged_llm_calls(read_heartbeat(spec.heartbeat_path or "") or RunRecord(), spec)
            outcomes.killed(record, elapsed, spec.time_limit_s, self.grace_s)
        else:
            child.process.join()
            self._kill(child)
            record = _with_logged_llm_calls(read_heartbeat(spec.heartbeat_path or "") or RunRecord(), spec)
            outcomes.failed(_death_message(child.process.exitcode, spec.memory_limit_mb), record,
                            run_time_s=record.run_time_s or elapsed)
        shutil.rmtree(child.tmpdir, ignore_errors=True)
        return _finalize(record, spec)

    @staticmethod
    def _kill(child: _Child) -> None:
        pid = child.process.pid
        assert pid is not None  # started
        if child.process.is_alive():
            child.process.kill()
        try:
            os.killpg(pid, signal.SIGKILL)  # the run's own session: Fast Downward and other helpers
        except (ProcessLookupError, PermissionError):
            pass
        child.process.join()
        child.conn.close()


def run_one(spec: RunSpec, run_fn: str, grace_s: float = 1.0, preload: Sequence[str] = ()) -> RunRecord:
    """Run a single spec isolated and return its record (the task function of distributed executors)."""
    return next(iter(Supervisor(run_fn, 1, grace_s, preload=preload).run([spec])))


def _with_logged_llm_calls(record: RunRecord, spec: RunSpec) -> RunRecord:
    """A killed run's LLM use from its ledger log (written per call) when its last heartbeat predates calls."""
    if spec.artifacts_dir:
        ledger = TokenLedger.from_log(Path(spec.artifacts_dir, LEDGER_LOG))
        if ledger.llm_calls > record.llm_calls:
            quota_wait = record.quota_wait_s  # the log has no quota waits: keep the heartbeat's
            ledger.fill(record)
            record.quota_wait_s = quota_wait
    return record


def _absolute_paths(spec: RunSpec) -> RunSpec:
    """`spec` with its artifact, cache and rate-limit state paths made absolute (relative to this process's cwd)."""
    limit = spec.rate_limit
    if limit is not None and limit.state_path:
        limit = replace(limit, state_path=os.path.abspath(limit.state_path))
    return replace(
        spec,
        artifacts_dir=os.path.abspath(spec.artifacts_dir) if spec.artifacts_dir else None,
        cache_path=os.path.abspath(spec.cache_path) if spec.cache_path else None,
        rate_limit=limit,
    )


def _remove_stale_tmpdirs() -> None:
    """Delete run temp dirs left by supervisors that died without cleaning up (a SIGKILLed sweep).

    Each dir is named after the pid of the supervisor that made it; one whose supervisor is gone is stale.
    """
    root = Path(tempfile.gettempdir())
    for path in root.glob(f"{_TMP_PREFIX}*-*"):
        owner = path.name[len(_TMP_PREFIX):].partition("-")[0]
        if owner.isdigit() and int(owner) != os.getpid() and not _alive(int(owner)):
            shutil.rmtree(path, ignore_errors=True)


def _pid_named_multiprocessing_tmpdir() -> None:
    """Have multiprocessing make its pymp-* folder (the forkserver's socket) inside `llmtamp-run-<pid>-mp`.

    multiprocessing removes that folder at exit, but not when the driver is SIGKILLed, and its name says nothing
    of its owner; inside a folder named after this pid, the next sweep's `_remove_stale_tmpdirs` removes it.
    Skipped where the socket's path would get too long for AF_UNIX (107 bytes) under a long TMPDIR.
    """
    global _mp_tmpdir_placed
    outer = os.path.join(tempfile.gettempdir(), f"{_TMP_PREFIX}{os.getpid()}-mp")
    if _mp_tmpdir_placed or len(outer) > 107 - len("/pymp-12345678/listener-12345678"):
        return
    _mp_tmpdir_placed = True
    os.makedirs(outer, exist_ok=True)
    saved, tempfile.tempdir = tempfile.tempdir, outer
    try:
        made = multiprocessing.util.get_temp_dir()  # made once per process; later calls return it
    finally:
        tempfile.tempdir = saved
    if os.path.dirname(made) != outer:  # the program had made it before
        os.rmdir(outer)
    else:  # after multiprocessing's own removal of pymp-* (exit priority -100)
        multiprocessing.util.Finalize(None, shutil.rmtree, args=(outer,), kwargs={"ignore_errors": True},
                                      exitpriority=-101)


_mp_tmpdir_placed = False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def _record_from_message(message: tuple) -> RunRecord:
    kind, payload = message[0], message[1]
    if kind == "ok":
        return RunRecord.from_row(payload)
    return outcomes.failed(payload, run_time_s=message[2])


def _death_message(exitcode: int | None, memory_limit_mb: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        name = signal.Signals(-exitcode).name
        hint = f" (out of memory? limit {memory_limit_mb} MB)" if name == "SIGKILL" and memory_limit_mb else ""
        return f"run process died from {name} without a result{hint}"
    return f"run process exited with code {exitcode} without a result"


def _finalize(record: RunRecord, spec: RunSpec) -> RunRecord:
    """The run's one `finish` (identity, settings, metrics, code version, limit rule), then the harness.end event:
    for every record, those the run function returned (the default, `runs.run`, leaves finishing to the harness)
    and those of runs that never returned."""
    record = finish(record, spec)
    if spec.artifacts_dir:
        try:
            _event(spec, "harness.end", outcome=record.outcome, run_time_s=record.run_time_s, error=record.error)
        except OSError as exc:  # artifacts are a convenience; the record is what counts
            LOG.warning("run %s: could not write artifacts: %s", spec.run_id, exc)
    return record


def _event(spec: RunSpec, event: str, **fields: Any) -> None:
    with open(Path(spec.artifacts_dir or ".", "events.jsonl"), "a") as fh:
        # "unix_time", not the engine's "t" (seconds since the solver started): both share this log
        fh.write(json.dumps({"event": event, "unix_time": time.time(), "run_id": spec.run_id, **fields}) + "\n")


def _child_main(conn: Connection, spec: RunSpec, run_fn: str, tmpdir: str) -> None:
    """Entry point of the run process: limits, temp dir, seed, then the run function."""
    os.setsid()  # own process group, so a kill reaches everything the run starts
    _die_with_parent()
    if spec.memory_limit_mb:
        soft = spec.memory_limit_mb * 2**20
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        resource.setrlimit(resource.RLIMIT_AS, (soft if hard == resource.RLIM_INFINITY else min(soft, hard), hard))
    if spec.artifacts_dir:
        log = os.open(os.path.join(spec.artifacts_dir, "output.log"), os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        logging.basicConfig(level=logging.INFO, stream=sys.stderr, force=True,
                            format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    os.environ["TMPDIR"] = tempfile.tempdir = tmpdir
    os.chdir(tmpdir)
    random.seed(spec.seed)
    if "numpy" in sys.modules:
        sys.modules["numpy"].random.seed(spec.seed)
    t0 = time.perf_counter()
    try:
        record = resolve_run_fn(run_fn)(spec)
        if not isinstance(record, RunRecord):
            raise TypeError(f"run function {run_fn} returned {type(record).__name__}, not RunRecord")
        usage = resource.getrusage(resource.RUSAGE_SELF)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        record.run_time_s = record.run_time_s or time.perf_counter() - t0
        record.cpu_time_s = record.cpu_time_s or (usage.ru_utime + usage.ru_stime + children.ru_utime + children.ru_stime)
        message: tuple = ("ok", record.to_row())
    except BaseException as exc:  # noqa: BLE001 - every failure of a run becomes its record
        traceback.print_exc()
        text = f"{type(exc).__name__}: {exc}"
        if isinstance(exc, MemoryError):
            text += f" (memory limit {spec.memory_limit_mb} MB)"
        message = ("error", text, time.perf_counter() - t0)
    sys.stdout.flush()
    sys.stderr.flush()
    conn.send(message)
    conn.close()


def _die_with_parent() -> None:
    """Get SIGKILL when the forkserver dies, and let it die with the sweep, so no run outlives a killed sweep.

    The forkserver exits when the last holder of its "alive" pipe closes it; multiprocessing hands a
    copy to every child, which would keep the server (and so the runs) alive after the driver is gone.
    """
    server = getattr(multiprocessing.forkserver, "_forkserver", None)
    alive_fd = getattr(server, "_forkserver_alive_fd", None)
    if server is not None and alive_fd is not None:
        os.close(alive_fd)
        server._forkserver_alive_fd = None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)  # Linux; elsewhere runs end at their own limit
    except (OSError, AttributeError):
        pass
