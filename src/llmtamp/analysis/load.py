"""Read run records from a results store (SQLite) or a CSV into one in-memory table.

The analysis never writes to the store: SQLite is opened read-only. CSV input lets results produced
elsewhere be analysed; it needs only the columns in REQUIRED_COLUMNS, and every other column of the
run record that is missing counts as 0 (the report notes which ones were missing).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from llmtamp.errors import ConfigError, ParseError, ValidationError
from llmtamp.records import COUNTER_FIELDS, OUTCOMES, RunRecord, columns

REQUIRED_COLUMNS = ("planner", "domain", "model", "seed", "outcome", "run_time_s")
SQLITE_MAGIC = b"SQLite format 3\x00"
TABLE = "runs"


@dataclass
class RunTable:
    """All runs of one source, plus which run-record columns the source actually had."""

    records: list[RunRecord]
    present: frozenset[str]
    source: Path
    kind: str  # "sqlite" | "csv"

    def missing(self) -> list[str]:
        """Run-record columns the source lacks (their values were taken as 0)."""
        return [c for c in columns() if c not in self.present]


def load_runs(source: str | Path) -> RunTable:
    """Load a results store or a CSV, detected by content (SQLite magic header), and validate it."""
    path = Path(source)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file (expected a results store or a CSV)")
    with path.open("rb") as fh:
        head = fh.read(len(SQLITE_MAGIC))
    if head == SQLITE_MAGIC:
        header, rows = _read_sqlite(path)
        kind = "sqlite"
    else:
        header, rows = _read_csv(path)
        kind = "csv"
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise ValidationError(f"{path}: missing required column(s) {', '.join(missing)} (have: {', '.join(header)})")
    known = set(columns())
    present = frozenset(c for c in header if c in known)
    records = [_record(path, where, row, present) for where, row in rows]
    if not records:
        raise ValidationError(f"{path}: no runs (the {'table ' + TABLE if kind == 'sqlite' else 'CSV'} is empty)")
    _check_unique(path, records)
    return RunTable(records, present, path, kind)


def _read_sqlite(path: Path) -> tuple[list[str], list[tuple[str, dict[str, Any]]]]:
    from llmtamp.experiments.store import connect_readonly

    con = connect_readonly(path.resolve())  # a sweep may be writing (WAL): wait, never block it; read-only media too
    try:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        if TABLE not in tables:
            raise ValidationError(f"{path}: no table named {TABLE!r} (tables: {', '.join(sorted(tables)) or 'none'})")
        cur = con.execute(f"SELECT * FROM {TABLE}")
        header = [d[0] for d in cur.description]
        rows = []
        for i, values in enumerate(cur, start=1):
            row = dict(zip(header, values))
            rows.append((f"run_id={row['run_id']!r}" if row.get("run_id") else f"row {i}", row))
        return header, rows
    except sqlite3.Error as exc:
        raise ParseError(f"cannot read results store: {exc}", file=str(path)) from exc
    finally:
        con.close()


def _read_csv(path: Path) -> tuple[list[str], list[tuple[str, dict[str, Any]]]]:
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            header = [h.strip() for h in (reader.fieldnames or [])]
            reader.fieldnames = header
            rows = []
            for row in reader:
                if None in row:
                    raise ParseError("more fields than the header has", file=str(path), line=reader.line_num)
                rows.append((f"line {reader.line_num}", row))
    except UnicodeDecodeError as exc:
        raise ParseError(f"not a results store and not a UTF-8 CSV ({exc.reason})", file=str(path)) from exc
    except csv.Error as exc:
        raise ParseError(f"malformed CSV: {exc}", file=str(path)) from exc
    if not header:
        raise ValidationError(f"{path}: empty file (no CSV header and not a results store)")
    return header, rows


def _kinds() -> dict[str, str]:
    """Value kind of every run-record column, from the RunRecord annotations."""
    kinds = {f.name: str(f.type) for f in dataclasses.fields(RunRecord) if f.name != "counters"}
    kinds.update({name: "int" for name in COUNTER_FIELDS})
    return kinds


_KINDS = _kinds()
_TRUE = {"1", "true", "yes", "t", "y"}
_FALSE = {"0", "false", "no", "f", "n", ""}


def _coerce(kind: str, value: Any) -> Any:
    """Convert one raw cell (SQLite value or CSV text) to the run record's type; ValueError if it cannot."""
    blank = value is None or (isinstance(value, str) and not value.strip())
    if kind == "str":
        return "" if value is None else str(value).strip()
    if kind == "float | None":
        return None if blank else _finite(float(value))
    if blank:
        return {"int": 0, "float": 0.0, "bool": False}[kind]
    if kind == "bool":
        text = str(value).strip().lower()
        if text in _TRUE or text in _FALSE:
            return text in _TRUE
        raise ValueError(f"not a boolean: {value!r}")
    if kind == "int":
        number = float(value)
        if not number.is_integer():
            raise ValueError(f"not an integer: {value!r}")
        return int(number)
    return _finite(float(value))


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise ValueError(f"not a finite number: {x!r}")
    return x


def _record(path: Path, where: str, row: dict[str, Any], present: Iterable[str]) -> RunRecord:
    values: dict[str, Any] = {}
    for name in present:
        raw = row.get(name)
        if name in REQUIRED_COLUMNS and name != "model" and (raw is None or (isinstance(raw, str) and not raw.strip())):
            raise ValidationError(f"{path}: {where}: empty value in required column {name!r}")
        try:
            values[name] = _coerce(_KINDS[name], raw)
        except (TypeError, ValueError) as exc:
            raise ValidationError(f"{path}: {where}: column {name!r}: {exc}") from exc
    if values["outcome"] not in OUTCOMES:
        raise ValidationError(
            f"{path}: {where}: unknown outcome {values['outcome']!r} (expected one of {', '.join(OUTCOMES)})"
        )
    if values["run_time_s"] < 0:
        raise ValidationError(f"{path}: {where}: negative run_time_s {values['run_time_s']}")
    values["model"] = values["model"] or "none"  # a blank model means an engineered planner
    if "schema_version" not in present:
        values["schema_version"] = 1  # stores before the column: the first counter definitions
    return RunRecord.from_row(values)


def _check_unique(path: Path, records: list[RunRecord]) -> None:
    """Pairing by seed needs one run per (planner, domain, model, seed), the key a sweep resumes on."""
    seen: set[tuple] = set()
    for r in records:
        key = (r.planner, r.domain, r.model, r.seed)
        if key in seen:
            raise ValidationError(f"{path}: more than one run for planner={r.planner} domain={r.domain} "
                                  f"model={r.model} seed={r.seed}; runs must be unique to pair them by seed")
        seen.add(key)
