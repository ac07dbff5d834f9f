"""Reading PDDL and plan files from disk, so unreadable or undecodable files fail like malformed ones: with a
located ParseError instead of an OSError or UnicodeDecodeError traceback."""

from __future__ import annotations

from pathlib import Path

from llmtamp.errors import ParseError
from llmtamp.pddl.model import Domain, Problem
from llmtamp.pddl.parser import parse_domain, parse_problem


def read_source(path: str | Path) -> str:
    """The file's text (UTF-8); a missing file, a directory or a bad byte is a ParseError naming the file."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ParseError(f"cannot read file: {exc.strerror or exc}", name) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        col = exc.start - (before.rfind(b"\n") + 1) + 1
        raise ParseError(f"invalid UTF-8 byte 0x{data[exc.start]:02x}", name, line, col) from None


def load_domain(path: str | Path) -> Domain:
    return parse_domain(read_source(path), str(path))


def load_problem(path: str | Path, domain: Domain | None = None) -> Problem:
    return parse_problem(read_source(path), domain, str(path))
