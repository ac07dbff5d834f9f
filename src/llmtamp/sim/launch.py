"""Start and stop `llmtamp sim-server` processes, and open a `sim:` model through the ordinary `openai:` backend.

A run whose model is `sim:...` talks to a simulator over HTTP like to any OpenAI-compatible server:
`open_sim_model` opens `openai:<the sim name>` with the server's base URL and `reasoning=True` (so the mode
travels as `reasoning_effort`). The URL comes from the run's `RunSpec.sim_url`, which a sweep sets for
all its runs (`sweep_servers`: one server per sweep, stopped when the sweep ends); a run without one (`llmtamp
solve`, tests, embedders) uses a server private to its process, started on first use and stopped at exit.
The server is a separate process: it sees the prompts and nothing else of the run.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import select
import subprocess
import sys
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Iterator

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.sim.errormodel import ErrorModel, is_sim

if TYPE_CHECKING:
    from llmtamp.llm.base import EngineModel

START_TIMEOUT_S = 60.0


class SimServer:
    """One `llmtamp sim-server` child process on a free local port; `url` once started."""

    def __init__(self, host: str = "127.0.0.1"):
        self.host = host
        self.proc: subprocess.Popen | None = None
        self.url = ""

    def start(self) -> "SimServer":
        cmd = [sys.executable, "-m", "llmtamp.cli", "sim-server", "--host", self.host, "--port", "0",
               "--parent", str(os.getpid())]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
        deadline = time.monotonic() + START_TIMEOUT_S
        stdout = self.proc.stdout
        assert stdout is not None  # stdout=PIPE
        line = ""
        while time.monotonic() < deadline and self.proc.poll() is None:
            ready, _, _ = select.select([stdout], [], [], 0.2)
            if ready:
                line = stdout.readline()
                break
        if not line.startswith("listening on "):
            self.stop()
            raise ProviderError("network", f"the simulator did not start ({line.strip() or 'no output'})")
        self.url = line.split("listening on ", 1)[1].strip()
        return self

    def stop(self) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self.proc = None

    def __enter__(self) -> "SimServer":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()


_private: SimServer | None = None
_private_lock = threading.Lock()


def private_url() -> str:
    """The URL of this process's own simulator, started on first use and stopped when the process exits."""
    global _private
    with _private_lock:
        if _private is None or _private.proc is None or _private.proc.poll() is not None:
            _private = SimServer().start()
            atexit.register(_private.stop)
        return _private.url


def open_sim_model(name: str, base_url: str | None = None, **engine: Any) -> EngineModel:
    """An EngineModel for the `sim:` model `name` (ConfigError for a bad error-model spec)."""
    from llmtamp.llm.models import open_model

    ErrorModel.parse(name)  # a typo fails here, before any server starts
    url = base_url or private_url()
    return open_model(f"openai:{name}", base_url=url.rstrip("/") + "/v1", reasoning=True, **engine)


@contextlib.contextmanager
def sweep_servers(runs: list) -> Iterator[list]:
    """For the duration of a sweep: one simulator for every run that names a `sim:` model; yields the runs with
    their `sim_url` set (a bad `sim:` name is a ConfigError naming the run before anything starts)."""
    sim_runs = [r for r in runs if is_sim(r.model) and r.sim_url is None]
    if not sim_runs:
        yield runs
        return
    for r in sim_runs:
        try:
            ErrorModel.parse(r.model)
        except ConfigError as exc:
            raise ConfigError(f"run {r.run_id}: {exc}") from None
    with SimServer() as server:
        yield [replace(r, sim_url=server.url) if is_sim(r.model) and r.sim_url is None else r for r in runs]
