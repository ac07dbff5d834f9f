"""A token bucket shared by every worker process of a sweep, so together they stay under a
provider's tokens-per-minute quota (the reference slept 60 s between runs instead).

The bucket lives in a small SQLite file; each change happens in one `BEGIN IMMEDIATE` transaction,
so any number of processes (and threads) on one machine or a shared POSIX filesystem may use it.
Capacity is one minute's worth of tokens; it refills continuously at `tokens_per_minute / 60` per
second (wall clock, `time.time`, which all processes share).

API::

    bucket = SharedTokenBucket("/path/sweep/limits.sqlite", "gemini:gemini-2.5-flash", 1_000_000)
    waited_s = bucket.acquire(estimated_input_tokens)   # blocks until the tokens are available
    ok = bucket.try_acquire(tokens)                     # or: take them only if there now
    ...  # make the call
    bucket.settle(actual_input_tokens - estimated_input_tokens)  # correct the reservation
    bucket.available()  # tokens in the bucket now (negative while in debt)

Pass the bucket as `open_model(..., rate_limiter=bucket)`: the engine reserves an estimate (4
characters a token) before each uncached call, settles it with the provider's reported input tokens
afterwards (or returns it when the call fails), and reports the time spent in `acquire` as quota
wait. A request larger than the whole capacity is let through once the bucket is full and leaves it
in debt, so it is slowed down but never deadlocked. Several buckets (one per provider or model)
can share one file under different names; the first process to open a name fixes its rate.
"""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Callable

from llmtamp.errors import ConfigError

_SCHEMA = """
CREATE TABLE IF NOT EXISTS buckets (
    name TEXT PRIMARY KEY,
    capacity REAL NOT NULL,
    level REAL NOT NULL,
    updated REAL NOT NULL
)
"""


class SharedTokenBucket:
    """A cross-process token bucket named `name` in the SQLite file `path`."""

    def __init__(
        self,
        path: str | Path,
        name: str,
        tokens_per_minute: int,
        *,
        poll_s: float = 0.05,
        clock: Callable[[], float] = time.time,
        sleep: Callable[[float], None] = time.sleep,
    ):
        if tokens_per_minute <= 0:
            raise ConfigError(f"tokens_per_minute must be positive, not {tokens_per_minute}")
        self.path = Path(path)
        self.name = name
        self.poll_s = poll_s
        self._clock, self._sleep = clock, sleep
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._conn = sqlite3.connect(self.path, timeout=60.0, isolation_level=None, check_same_thread=False)
        # WAL without fsync per commit: a bucket's state is worth milliseconds, not durability
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=OFF")
        self._conn.execute(_SCHEMA)
        with self._transaction() as c:
            c.execute(
                "INSERT OR IGNORE INTO buckets (name, capacity, level, updated) VALUES (?, ?, ?, ?)",
                (name, float(tokens_per_minute), float(tokens_per_minute), self._clock()),
            )
            self.capacity = float(c.execute("SELECT capacity FROM buckets WHERE name = ?", (name,)).fetchone()[0])
        self.rate_per_s = self.capacity / 60.0

    def _transaction(self) -> "_Tx":
        return _Tx(self._conn, self._lock)

    def _refilled(self, c: sqlite3.Connection) -> tuple[float, float]:
        level, updated = c.execute("SELECT level, updated FROM buckets WHERE name = ?", (self.name,)).fetchone()
        now = self._clock()
        return min(self.capacity, level + max(0.0, now - updated) * self.rate_per_s), now

    def _take(self, tokens: float) -> float:
        """Take the tokens if possible; else the seconds to wait before they could be there."""
        with self._transaction() as c:
            level, now = self._refilled(c)
            need = min(tokens, self.capacity)  # an oversized request waits for a full bucket
            if level >= need:
                c.execute("UPDATE buckets SET level = ?, updated = ? WHERE name = ?", (level - tokens, now, self.name))
                return 0.0
            c.execute("UPDATE buckets SET level = ?, updated = ? WHERE name = ?", (level, now, self.name))
            return (need - level) / self.rate_per_s

    def try_acquire(self, tokens: int) -> bool:
        """Take `tokens` if they are there now; never waits."""
        return self._take(max(0, tokens)) <= 0.0

    def acquire(self, tokens: int, timeout_s: float | None = None) -> float:
        """Block until `tokens` are taken; returns the seconds waited. TimeoutError past timeout_s."""
        start = self._clock()
        while True:
            wait = self._take(max(0, tokens))
            if wait <= 0.0:
                return self._clock() - start
            if timeout_s is not None and self._clock() - start + wait > timeout_s:
                raise TimeoutError(f"rate limit {self.name!r}: {tokens} tokens not available within {timeout_s}s")
            self._sleep(min(max(wait, self.poll_s), 5.0))

    def settle(self, delta_tokens: int) -> None:
        """Correct a reservation: positive takes more tokens (may go into debt), negative returns some."""
        with self._transaction() as c:
            level, now = self._refilled(c)
            c.execute(
                "UPDATE buckets SET level = ?, updated = ? WHERE name = ?",
                (min(self.capacity, level - delta_tokens), now, self.name),
            )

    def available(self) -> float:
        with self._transaction() as c:
            return self._refilled(c)[0]

    def close(self) -> None:
        self._conn.close()


class _Tx:
    """BEGIN IMMEDIATE ... COMMIT (ROLLBACK on error): one writer at a time across processes
    (the SQLite lock) and threads (the connection's lock)."""

    def __init__(self, conn: sqlite3.Connection, lock: threading.Lock):
        self.conn, self.lock = conn, lock

    def __enter__(self) -> sqlite3.Connection:
        self.lock.acquire()
        try:
            self.conn.execute("BEGIN IMMEDIATE")
        except BaseException:
            self.lock.release()
            raise
        return self.conn

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            self.conn.execute("ROLLBACK" if exc_type else "COMMIT")
        finally:
            self.lock.release()
