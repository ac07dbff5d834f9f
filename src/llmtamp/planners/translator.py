"""The warm Fast Downward translator process, kept free of llmtamp's PDDL imports so a caller can start it
before anything else (the CLI does, to overlap its start-up with reading the files)."""

from __future__ import annotations

import importlib.util
import json
import resource
import select
import subprocess
import sys
from pathlib import Path

from llmtamp.errors import PlanningError


def fd_bin_dir() -> Path:
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlanningError("Fast Downward not found: pip install up-fast-downward==1.0.0")
    path = Path(list(spec.submodule_search_locations)[0]) / "downward" / "builds" / "release" / "bin"
    if not (path / "downward").exists():
        raise PlanningError(f"Fast Downward search binary missing under {path}")
    return path


def limit_memory(proc: subprocess.Popen, mb: int | None) -> None:
    """Cap a started child's address space. Done from the parent (prlimit) rather than in a preexec_fn, which is
    unsafe when other threads run and forces the slow fork path; callers apply it before the child gets its input,
    so the child cannot have grown yet."""
    if mb is None:
        return
    limit = mb * 1024 * 1024
    if limit >= 2**63 - 1:  # more than the kernel can represent: no limit
        limit = resource.RLIM_INFINITY
    try:
        resource.prlimit(proc.pid, resource.RLIMIT_AS, (limit, limit))
    except ProcessLookupError:  # already gone; its exit status tells the rest
        pass


_WORKER_SCRIPT = Path(__file__).with_name("fd_translate_worker.py")


class TranslatorWorker:
    """One warm translator subprocess, restarted after a timeout or crash."""

    def __init__(self, memory_limit_mb: int | None):
        self.memory_limit_mb = memory_limit_mb
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        """Start the process now (if it is not running), so its start-up overlaps the caller's work."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()

    def _start(self) -> None:
        # The worker is a plain script that imports only the standard library and FD's translator, so it runs
        # isolated and without site (-I -S): no site-packages scan, .pth files or llmtamp package import, which
        # cost more than the translator's own import.
        self.proc = subprocess.Popen(
            [sys.executable, "-I", "-S", "-u", str(_WORKER_SCRIPT), str(fd_bin_dir())],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        limit_memory(self.proc, self.memory_limit_mb)

    def translate(self, domain_path: Path, problem_path: Path, sas_path: Path, timeout: float) -> tuple[str, str]:
        """Returns (status, message): status in ok | unsolvable | timeout | error | out_of_memory; unsolvable:
        the translator proved it (PDDLStream too plans no further on a task its instantiation finds relaxed
        unreachable), and the SAS file it wrote is a trivially unsolvable task."""
        sent = self.send(domain_path, problem_path, sas_path)
        return self.receive(timeout) if sent is None else sent

    def send(self, domain_path: Path, problem_path: Path, sas_path: Path) -> tuple[str, str] | None:
        """Hand the worker a task and return at once (None), so the caller can work while it translates; every
        send that returns None must be followed by `receive` (or `close`) before the next. Returns the
        failure instead when the worker could not take it."""
        self.start()
        assert self.proc and self.proc.stdin
        request = {"domain": str(domain_path), "problem": str(problem_path), "sas": str(sas_path)}
        try:
            self.proc.stdin.write(json.dumps(request) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            self.close()
            return "error", "translator process died"
        return None

    def receive(self, timeout: float) -> tuple[str, str]:
        """The outcome of the task last sent, as `translate` returns it."""
        assert self.proc and self.proc.stdout
        # poll, not select: select() fails on descriptors above 1023, which busy processes reach
        waiter = select.poll()
        waiter.register(self.proc.stdout, select.POLLIN)
        if not waiter.poll(max(int(timeout * 1000), 0)):
            self.close()
            return "timeout", "translation timed out"
        line = self.proc.stdout.readline()
        if not line:  # it closed its output: it died, so wait for its exit status
            try:
                code = self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                code = None
            self.close()
            outcome = "out_of_memory" if code in (-9, 137) else "error"
            return outcome, f"translator process died (exit {code}, memory limit {self.memory_limit_mb} MB)"
        reply = json.loads(line)
        if reply["ok"]:
            if reply.get("unsolvable"):  # the translator proved it (no relaxed solution): no search needed
                return "unsolvable", f"the translator proved the task unsolvable: {reply['unsolvable']}"
            return "ok", ""
        if reply["error"] == "out_of_memory":
            return "out_of_memory", "translator ran out of memory"
        return "error", reply["error"]

    def close(self) -> None:
        if self.proc is not None:
            try:
                self.proc.kill()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self.proc = None
