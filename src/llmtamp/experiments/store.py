"""The results store: one SQLite file (WAL) with a `runs` table of run records, one row per run.

The sweep driver is the only writer. Each row is inserted in its own transaction, so a SIGKILL at
any moment leaves every finished run and no partial row; `synchronous=FULL` makes a committed run
survive a power cut too. A second table, `planned`, lists the runs a sweep intends, so `status` can
report progress of a sweep that is still running. Readers (status, export, analysis) may open the
file while a sweep writes. `ResultsStore` reads and writes stores of this version; `read_rows` reads the
runs of a store of any version (the analysis reads them all), through the same read-only connection.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import os
import sqlite3
import stat
import urllib.parse
from collections import Counter
from pathlib import Path
from types import TracebackType
from typing import Any, Iterable, Iterator

from llmtamp.errors import ConfigError, StoreError, ValidationError
from llmtamp.records import SCHEMA_VERSION, RunKey, RunRecord, RunSpec, columns

_KEY_MATCH = " AND ".join(f"{c} = ?" for c in RunKey._fields)  # the run key's columns in SQL
_SQL_TYPES = {"str": "TEXT", "int": "INTEGER", "float": "REAL", "bool": "INTEGER", "float | None": "REAL"}
# columns a later schema added, with the value the runs of a store without them had: such a store is read as if it
# held them, and opening it to write adds them (a sweep resumes an older store rather than refusing it)
ADDED_COLUMNS = {"clock": "'real'"}  # schema 4: every run before it ran on the wall clock


def column_types() -> dict[str, str]:
    """Python type name of every store column ('str', 'int', 'float', 'bool', 'float | None')."""
    types = {f.name: str(f.type) for f in dataclasses.fields(RunRecord)}
    return {c: types.get(c, "int") for c in columns()}  # counters are flattened ints


def connect_readonly(path: Path) -> sqlite3.Connection:
    """A read-only connection to a store (the analysis reads through it too); on a read-only medium SQLite cannot
    make a WAL store's -shm file, so the store is then read as immutable (refused if its -wal file holds rows not
    yet checkpointed)."""
    uri = "file:" + urllib.parse.quote(str(path.absolute())) + "?mode=ro"
    try:
        conn = sqlite3.connect(uri, uri=True, timeout=30)
        try:
            conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return conn
        except sqlite3.OperationalError as exc:  # no -shm on a read-only medium (anything else: see below)
            conn.close()
            wal = path.with_name(path.name + "-wal")
            if wal.exists() and wal.stat().st_size > 0:
                raise StoreError(f"{path}: cannot read its write-ahead log {wal.name} ({exc}); "
                                 "open it where the directory is writable") from None
        except sqlite3.DatabaseError:
            return conn  # not a database at all: the caller's first read says so
        return sqlite3.connect(uri + "&immutable=1", uri=True, timeout=30)
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path}: cannot open the results store: {exc}") from None


def read_rows(path: str | Path) -> tuple[list[str], list[dict[str, Any]]]:
    """The columns and the rows (in insertion order) of the `runs` table of a store of any schema version,
    read-only; a file without that table is a ValidationError, an unreadable one a StoreError naming it."""
    path = Path(path)
    conn = connect_readonly(path)
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        if "runs" not in tables:
            raise ValidationError(f"{path}: no table named 'runs' (tables: {', '.join(sorted(tables)) or 'none'})")
        cur = conn.execute("SELECT * FROM runs")
        header = [d[0] for d in cur.description]
        return header, [dict(zip(header, values)) for values in cur]
    except sqlite3.Error as exc:
        raise StoreError(f"{path}: cannot read the results store: {exc}") from None
    finally:
        conn.close()


class ResultsStore:
    """A results database. Open with `ResultsStore(path)` to write, `ResultsStore(path, readonly=True)` to read."""

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        self._check_file(must_exist=readonly)
        if readonly:
            self.conn = connect_readonly(self.path)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self._guard("cannot open"):
                self.conn = sqlite3.connect(self.path, timeout=30, isolation_level=None)
        exists = self._check_columns(missing_ok=not readonly)
        try:
            with self._guard("cannot open"):
                if exists:
                    self._check_integrity()  # before any write: a corrupt file is refused, never rewritten
                    if not readonly:
                        self._check_text()
                        self._upgrade()
                if not readonly:
                    self.conn.execute("PRAGMA journal_mode=WAL")
                    self.conn.execute("PRAGMA synchronous=FULL")  # per connection: a committed run survives power loss
                    if not exists:
                        self._create()
        except BaseException:
            self.conn.close()
            raise

    def _check_file(self, must_exist: bool) -> None:
        """Refuse, before SQLite opens it, a path that is no regular file: opening a FIFO would wait for a writer
        forever, and a symlink loop or a folder would end in SQLite's vague "unable to open database file"."""
        try:
            mode = os.stat(self.path).st_mode
        except FileNotFoundError:
            if must_exist:
                raise ConfigError(f"results store {self.path} does not exist") from None
            return
        except OSError as exc:  # a symlink loop, a path through a file, no permission
            raise ConfigError(f"results store {self.path}: {exc.strerror or exc}") from None
        if stat.S_ISDIR(mode):
            raise ConfigError(f"results store {self.path} is a directory")
        if not stat.S_ISREG(mode):
            raise ConfigError(f"results store {self.path} is not a regular file (a FIFO, socket or device)")

    def _check_integrity(self) -> None:
        problems = [r[0] for r in self.conn.execute("PRAGMA quick_check(5)")]
        if problems != ["ok"]:
            raise StoreError(f"{self.path}: the store is corrupt ({'; '.join(problems)}); it was left untouched: "
                             "restore a copy or use a new store")

    def _check_text(self) -> None:
        """Decode every stored row once, so a store whose text is not UTF-8 is refused before the WAL switch (a
        write) rather than by the sweep's first read after it."""
        tables = self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table' AND name IN ('runs', 'planned')")
        for (table,) in tables.fetchall():
            for _ in self.conn.execute(f"SELECT * FROM {table}"):
                pass

    @contextlib.contextmanager
    def _guard(self, action: str) -> Iterator[None]:
        """SQLite failures (corrupt pages, a full disk, a read-only file) as one StoreError naming the file."""
        try:
            yield
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: {action} the results store: {exc}") from None

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "ResultsStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _create(self) -> None:
        cols = ", ".join(
            f'"{c}" {_SQL_TYPES[t]}' + (" PRIMARY KEY" if c == "run_id" else "") for c, t in column_types().items()
        )
        with self._transaction():
            self.conn.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols})")
            self.conn.execute(
                "CREATE TABLE IF NOT EXISTS planned (run_id TEXT PRIMARY KEY, sweep_id TEXT, planner TEXT, "
                "domain TEXT, model TEXT, seed INTEGER, spec_json TEXT)"
            )
            self.conn.execute(f"CREATE INDEX IF NOT EXISTS runs_key ON runs ({', '.join(RunKey._fields)})")
            self.conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        with self._guard("cannot write"), _Transaction(self.conn):
            yield

    def _check_columns(self, missing_ok: bool) -> bool:
        """True if the file already holds a store of this schema, or of an older one that lacks only some
        ADDED_COLUMNS (`_upgrade` adds them); refuses (never touches) anything else."""
        try:
            have = [r[1] for r in self.conn.execute("PRAGMA table_info(runs)")]
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            raise StoreError(f"{self.path}: not a results store, or unreadable ({exc})") from None
        if not have:
            others = sorted(r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'"))
            if missing_ok and not others:  # a new or empty file
                return False
            self.conn.close()
            held = f"; it holds other tables ({', '.join(others[:5])}) and was left untouched" if others else ""
            raise ConfigError(f"{self.path}: not a results store (no 'runs' table){held}")
        missing, extra = sorted(set(columns()) - set(have)), sorted(set(have) - set(columns()))
        if extra or not set(missing) <= set(ADDED_COLUMNS):
            self.conn.close()
            raise ConfigError(f"{self.path}: runs table does not match this version's record "
                              f"(missing {missing}, unexpected {extra})")
        return True

    def _upgrade(self) -> None:
        """Add the ADDED_COLUMNS an older store lacks, each holding the value its runs had."""
        types = column_types()
        with self._transaction():  # read inside the write lock: another process may have added them meanwhile
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(runs)")}
            for name in [c for c in ADDED_COLUMNS if c not in have]:
                self.conn.execute(f'ALTER TABLE runs ADD COLUMN "{name}" {_SQL_TYPES[types[name]]} '
                                  f"NOT NULL DEFAULT {ADDED_COLUMNS[name]}")

    # writing (driver only)

    def plan(self, specs: Iterable[RunSpec]) -> None:
        """Record the runs a sweep intends (idempotent), so status can show a total."""
        rows = [(s.run_id, s.sweep_id, s.planner.name, s.domain.name, s.model, s.seed, s.to_json()) for s in specs]
        with self._transaction():
            self.conn.executemany("INSERT OR IGNORE INTO planned VALUES (?, ?, ?, ?, ?, ?, ?)", rows)

    def add(self, record: RunRecord) -> bool:
        """Insert one run atomically; False (and nothing written) if a run with its key is already stored."""
        row = record.to_row()
        names = columns()
        quoted = ", ".join(f'"{c}"' for c in names)
        with self._transaction():
            exists = self.conn.execute(
                f"SELECT 1 FROM runs WHERE run_id = ? OR ({_KEY_MATCH})", (record.run_id, *record.key())).fetchone()
            if exists:
                return False
            self.conn.execute(
                f"INSERT INTO runs ({quoted}) VALUES ({', '.join('?' * len(names))})",
                [row[c] for c in names],
            )
        return True

    def drop_errors(self, keys: Iterable[RunKey]) -> int:
        """Delete the stored runs with outcome `error` among `keys`; returns how many."""
        with self._transaction():
            cur = self.conn.executemany(
                f"DELETE FROM runs WHERE outcome = 'error' AND {_KEY_MATCH}", list(keys))
        return cur.rowcount

    # reading

    def completed_keys(self) -> set[RunKey]:
        """The key of every stored run."""
        with self._guard("cannot read"):
            return {RunKey(*r) for r in self.conn.execute(f"SELECT {', '.join(RunKey._fields)} FROM runs")}

    def records(self, sweep_id: str | None = None) -> list[RunRecord]:
        return [RunRecord.from_row(r) for r in self.rows(sweep_id)]

    def rows(self, sweep_id: str | None = None) -> list[dict[str, Any]]:
        """Stored rows in insertion order, optionally for one sweep."""
        with self._guard("cannot read"):
            cur = self.conn.execute(
                "SELECT * FROM runs" + (" WHERE sweep_id = ?" if sweep_id else "") + " ORDER BY rowid",
                (sweep_id,) if sweep_id else (),
            )
            names = [d[0] for d in cur.description]
            return [dict(zip(names, r)) for r in cur]

    def status(self) -> dict[str, Any]:
        """`{"total": planned or stored, "done": stored, "by_outcome": {outcome: n}}`."""
        with self._guard("cannot read"):
            by_outcome = Counter(dict(self.conn.execute("SELECT outcome, COUNT(*) FROM runs GROUP BY outcome")))
            done = sum(by_outcome.values())
            not_planned = self.conn.execute(
                "SELECT COUNT(*) FROM runs WHERE run_id NOT IN (SELECT run_id FROM planned)").fetchone()[0]
            planned = self.conn.execute("SELECT COUNT(*) FROM planned").fetchone()[0]
        return {"total": planned + not_planned, "done": done, "by_outcome": dict(sorted(by_outcome.items()))}

    # export

    def export_csv(self, path: str | Path) -> int:
        """Write every run as one CSV row with the store's columns; returns the number of rows."""
        rows = self.rows()
        with _replacing(self._export_target(path)) as tmp, open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns())
            writer.writeheader()
            writer.writerows(rows)
        return len(rows)

    def export_parquet(self, path: str | Path) -> int:
        """Write every run to a typed Parquet file (cost_usd stays null where unknown)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        pa_types = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(),
                    "float | None": pa.float64()}
        types = column_types()
        schema = pa.schema([(c, pa_types[types[c]]) for c in columns()])
        rows = self.rows()
        for row in rows:
            row["valid"] = bool(row["valid"])
        with _replacing(self._export_target(path)) as tmp:
            pq.write_table(pa.Table.from_pylist(rows, schema=schema), tmp)
        return len(rows)

    def _export_target(self, path: str | Path) -> Path:
        """The file an export writes: `path`, or the file a symlink `path` points to (followed, so the link stays a
        link); refused where writing would replace a folder, a device, FIFO or socket, or this store's own files."""
        target = Path(path)
        if target.name in ("", ".", ".."):
            raise ConfigError(f"export: {path} is a folder; give a file name")
        try:
            real = target.resolve()
            mode = os.stat(real).st_mode if real.exists() else stat.S_IFREG
        except (RuntimeError, OSError) as exc:  # a symlink loop (RuntimeError before Python 3.13), no permission
            raise ConfigError(f"export: {path}: {getattr(exc, 'strerror', None) or exc}") from None
        if stat.S_ISDIR(mode):
            raise ConfigError(f"export: {path} is a folder; give a file name")
        if not stat.S_ISREG(mode):
            raise ConfigError(f"export: {path} is not a regular file (a device, FIFO or socket); export writes files")
        own = {self.path.resolve().with_name(self.path.resolve().name + suffix) for suffix in ("", "-wal", "-shm")}
        if real in own:
            raise ConfigError(f"export: {path} is the results store itself (or one of its files)")
        return real


@contextlib.contextmanager
def _replacing(path: str | Path) -> Iterator[Path]:
    """A temporary file beside `path` (parents made) that replaces it when the block ends without error, so an
    export that fails half-way leaves the previous file, not a truncated one; a replaced file keeps its mode."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.partial")
    try:
        yield tmp
        with contextlib.suppress(FileNotFoundError):
            os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
        tmp.replace(target)
    finally:
        tmp.unlink(missing_ok=True)


class _Transaction:
    """BEGIN IMMEDIATE ... COMMIT, rolled back on error (the connection runs in autocommit mode)."""

    def __init__(self, conn: sqlite3.Connection):
        self.conn = conn

    def __enter__(self) -> None:
        self.conn.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.conn.execute("ROLLBACK" if exc_type else "COMMIT")
