"""Reading PDDL and plan files from disk, so unreadable or undecodable files fail like malformed ones: with a
located ParseError instead of an OSError or UnicodeDecodeError traceback."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from llmtamp.errors import ParseError
from llmtamp.pddl.model import Domain, Problem
from llmtamp.pddl.parser import parse_domain, parse_problem


MAX_SOURCE_BYTES = 512 * 1024 * 1024  # far beyond any real PDDL or plan file; keeps memory bounded


def read_source(path: str | Path, max_bytes: int = MAX_SOURCE_BYTES) -> str:
    """The file's text (UTF-8). A missing file, a directory, a device or pipe (/dev/zero would never end), a file
    over `max_bytes` or a bad byte is a ParseError naming the file; a FIFO is refused without waiting for a writer."""
    name = str(path)
    try:
        # non-blocking: opening a FIFO for reading would otherwise wait, past any time limit, for a writer
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise ParseError("not a regular file", name)
            if st.st_size > max_bytes:
                raise ParseError(f"file is {st.st_size} bytes, over the limit of {max_bytes}", name)
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ParseError(f"cannot read file: {exc.strerror or exc}", name) from None
    if len(data) > max_bytes:  # grew while being read
        raise ParseError(f"file is over the limit of {max_bytes} bytes", name)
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
