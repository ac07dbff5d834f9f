"""Executors: where the isolated runs of a sweep execute. Both stream finished records back to the
driver, which alone writes the store.

- `LocalExecutor`: N concurrent run processes on this machine (the default).
- `DaskExecutor`: the same isolated runs as tasks on a Dask cluster (an existing scheduler, or a
  LocalCluster started for the sweep). Every task still runs its run in a fresh, limited process on
  the worker. Workers on other machines need llmtamp installed and, when started under a nanny,
  `distributed.worker.daemon: false` in their Dask config (daemonic processes may not have children).
"""

from __future__ import annotations

import logging
from typing import Iterable, Iterator, Protocol, Sequence

from llmtamp.errors import ConfigError
from llmtamp.experiments.isolation import Supervisor, run_one
from llmtamp.records import RunRecord, RunSpec

LOG = logging.getLogger(__name__)

EXECUTORS = ("local", "dask")


class Executor(Protocol):
    failures: list[tuple[RunSpec, str]]

    def run(self, specs: Iterable[RunSpec]) -> Iterator[RunRecord]:
        """Yield a record per finished run (any order). Runs lost to the executor go to `failures`."""
        ...


class LocalExecutor:
    """Run processes on this machine, `workers` at a time; `preload`: modules their forkserver imports once."""

    def __init__(self, run_fn: str, workers: int = 1, grace_s: float = 1.0, preload: Sequence[str] = ()):
        self.supervisor = Supervisor(run_fn, workers, grace_s, preload=preload)
        self.failures: list[tuple[RunSpec, str]] = []

    def run(self, specs: Iterable[RunSpec]) -> Iterator[RunRecord]:
        return self.supervisor.run(specs)


class DaskExecutor:
    """Runs as Dask tasks; `scheduler` is an address like tcp://host:8786, or None for a LocalCluster."""

    def __init__(self, run_fn: str, workers: int = 1, grace_s: float = 1.0, scheduler: str | None = None,
                 preload: Sequence[str] = ()):
        try:
            import distributed  # noqa: F401
        except ImportError as exc:
            raise ConfigError("executor 'dask' needs dask[distributed] installed") from exc
        Supervisor(run_fn, workers, grace_s)  # validates run_fn and workers here, not on the cluster
        self.run_fn, self.workers, self.grace_s, self.scheduler = run_fn, workers, grace_s, scheduler
        self.preload = list(preload)
        self.failures: list[tuple[RunSpec, str]] = []

    def run(self, specs: Iterable[RunSpec]) -> Iterator[RunRecord]:
        import dask
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        with dask.config.set({"distributed.worker.daemon": False}):
            if self.scheduler:
                timeout = dask.config.get("distributed.comm.timeouts.connect")  # 30 s unless configured
                try:
                    client = Client(self.scheduler, timeout=timeout)
                except (OSError, TimeoutError, ValueError, TypeError) as exc:
                    raise ConfigError(f"--scheduler {self.scheduler}: cannot reach the Dask scheduler "
                                      f"({type(exc).__name__}: {exc})") from None
            else:
                # Threads suffice: each task only supervises its own run process.
                cluster = LocalCluster(n_workers=1, threads_per_worker=self.workers, processes=False,
                                       dashboard_address=None)
                client = Client(cluster)
        try:
            futures = {
                client.submit(run_one, spec, self.run_fn, self.grace_s, self.preload, key=f"llmtamp-run-{spec.run_id}",
                              pure=False, retries=1): spec
                for spec in specs
            }
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker is not the run's outcome
                    spec = futures[future]
                    LOG.warning("run %s lost by the Dask cluster: %s", spec.run_id, exc)
                    self.failures.append((spec, f"{type(exc).__name__}: {exc}"))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def make_executor(name: str, run_fn: str, workers: int, grace_s: float, scheduler: str | None = None,
                  preload: Sequence[str] = ()) -> Executor:
    if name == "local":
        if scheduler:
            raise ConfigError("--scheduler needs --executor dask")
        return LocalExecutor(run_fn, workers, grace_s, preload)
    if name == "dask":
        return DaskExecutor(run_fn, workers, grace_s, scheduler, preload)
    raise ConfigError(f"executor {name!r}: expected one of {', '.join(EXECUTORS)}")
