"""Record/replay cache of LLM answers in one SQLite file.

Key: SHA-256 of the canonical request (see `Request.canonical`). Value: the completion (text,
thoughts, usage, finish reason, response id), the original latency and the quota wait the call met
(429 backoff, shared rate limiter), so a replayed study reports the original time and tokens. Only successful answers are stored; errors never are.

Modes: `off` (never read or write), `record` (always call the provider, store the answer),
`replay` (answer only from the cache; a miss is ProviderError kind `cache_miss`), `auto` (read if
present, else call and store). Several processes may share one file (WAL mode, busy timeout).
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from pathlib import Path

from llmtamp.errors import ConfigError
from llmtamp.llm.secrets import redact
from llmtamp.llm.types import Completion, Request
from llmtamp.vocabulary import CacheMode, names

CACHE_MODES = names(CacheMode)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS responses (
    key TEXT PRIMARY KEY,
    request TEXT NOT NULL,
    completion TEXT NOT NULL,
    latency_s REAL NOT NULL,
    quota_wait_s REAL NOT NULL DEFAULT 0,
    created REAL NOT NULL
)
"""


class ResponseCache:
    """SQLite-backed answers keyed by request hash; safe to share between threads and processes."""

    def __init__(self, path: str | Path, mode: str = "auto"):
        if mode not in CACHE_MODES:
            raise ConfigError(f"cache mode must be one of {CACHE_MODES}, not {mode!r}")
        self.path = Path(path)
        self.mode = mode
        self._lock = threading.Lock()
        self._conn: sqlite3.Connection | None = None
        if mode != "off":
            if mode == "replay" and not self.path.exists():
                raise ConfigError(f"replay cache {self.path} does not exist")
            if self.path.is_dir():
                raise ConfigError(f"LLM cache {self.path} is a directory")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            try:
                self._conn = sqlite3.connect(self.path, timeout=30.0, check_same_thread=False)
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=NORMAL")  # WAL stays consistent; no fsync per answer
                self._conn.execute(_SCHEMA)
                self._conn.commit()
            except sqlite3.DatabaseError as exc:
                raise ConfigError(f"cannot open LLM cache {self.path}: {exc}") from None

    @property
    def reads(self) -> bool:
        return self.mode in ("replay", "auto")

    @property
    def writes(self) -> bool:
        return self.mode in ("record", "auto")

    def get(self, request: Request) -> tuple[Completion, float, float] | None:
        """The stored completion, its original latency and quota wait, or None."""
        if self._conn is None or not self.reads:
            return None
        with self._lock:
            row = self._conn.execute(
                "SELECT completion, latency_s, quota_wait_s FROM responses WHERE key = ?", (request.key(),)
            ).fetchone()
        if row is None:
            return None
        return Completion.from_dict(json.loads(row[0])), float(row[1]), float(row[2])

    def put(self, request: Request, completion: Completion, latency_s: float, quota_wait_s: float = 0.0) -> None:
        if self._conn is None or not self.writes:
            return
        payload = redact(json.dumps(completion.to_dict(), ensure_ascii=False, sort_keys=True))
        with self._lock:
            self._conn.execute(
                "INSERT OR REPLACE INTO responses (key, request, completion, latency_s, quota_wait_s, created)"
                " VALUES (?, ?, ?, ?, ?, ?)",
                (request.key(), redact(request.canonical()), payload, float(latency_s), float(quota_wait_s), time.time()),
            )
            self._conn.commit()

    def __len__(self) -> int:
        if self._conn is None:
            return 0
        with self._lock:
            return int(self._conn.execute("SELECT COUNT(*) FROM responses").fetchone()[0])

    def close(self) -> None:
        if self._conn is not None:
            with self._lock:
                self._conn.close()
                self._conn = None
