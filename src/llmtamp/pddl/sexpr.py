"""S-expression reader that remembers where every token came from, so errors can say file:line:col."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Union

from llmtamp.errors import ParseError
from llmtamp.text import without_bom

# Deeper nesting than any real domain needs; the recursive readers and evaluators stay far from Python's stack limit.
MAX_DEPTH = 128
_TOKEN_END = frozenset(" \t\r\n\f\v();?")


class Sym(str):
    """An atom token (lower-cased by the caller when needed) with its source position."""

    line: int
    col: int

    def __new__(cls, text: str, line: int = 0, col: int = 0) -> Sym:
        obj = super().__new__(cls, text)
        obj.line = line
        obj.col = col
        return obj


class SList(list):
    """A parenthesised list with the position of its opening parenthesis."""

    def __init__(self, items: Iterable[object] = (), line: int = 0, col: int = 0) -> None:
        super().__init__(items)
        self.line = line
        self.col = col

    def tail(self, start: int = 1) -> SList:
        """self[start:] as an SList at this list's position, so errors about the part point at the whole."""
        return SList(self[start:], self.line, self.col)


SExpr = Union[Sym, SList]  # what the reader produces: an atom or a parenthesised list of SExprs


def read_sexprs(text: str, file: str | None = None) -> list[SExpr]:
    """Parse every top-level s-expression in `text`; `;` starts a comment to end of line."""
    text = without_bom(text)
    stack: list[SList] = []
    top: list[SExpr] = []
    line, col = 1, 1
    i, n = 0, len(text)
    # For the error message only: the first list that is still open when a later line starts at or left of its
    # column; in indented PDDL that is where a ')' went missing.
    suspect: SList | None = None
    line_start = True
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
            col = 1
            i += 1
            line_start = True
            continue
        if ch in " \t\r\f\v":
            i += 1
            col += 1
            continue
        if ch == ";":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if line_start:
            line_start = False
            if suspect is None and ch != ")":
                suspect = next((s for s in reversed(stack) if s.line < line and s.col >= col), None)
        if ch == "(":
            if len(stack) >= MAX_DEPTH:
                raise ParseError(f"parentheses nested deeper than {MAX_DEPTH} levels", file, line, col)
            stack.append(SList(line=line, col=col))
            i += 1
            col += 1
            continue
        if ch == ")":
            if not stack:
                raise ParseError("unexpected ')'", file, line, col)
            done = stack.pop()
            (stack[-1] if stack else top).append(done)
            i += 1
            col += 1
            continue
        start, start_col = i, col
        i += 1  # a token has at least one character; '?' also ends one, as in Fast Downward: (at?x) is (at ?x)
        col += 1
        while i < n and text[i] not in _TOKEN_END:
            i += 1
            col += 1
        token = text[start:i]
        if not token.isprintable():
            raise ParseError(f"invalid character in token {token!r}", file, line, start_col)
        if '"' in token:  # else `(:objects "a b)` declares an object named '"a'
            raise ParseError(f"unexpected '\"' in {token!r}: PDDL has no quoted strings", file, line,
                             start_col + token.index('"'))
        (stack[-1] if stack else top).append(Sym(token, line, start_col))
    if stack:
        unclosed = stack[-1]
        hint = ""
        if suspect is not None and suspect is not unclosed:
            hint = f"; judging by the indentation, the '(' at {suspect.line}:{suspect.col} lacks its ')'"
        raise ParseError(f"unclosed '(' (missing ')'){hint}", file, unclosed.line, unclosed.col)
    return top


def where(node: object) -> tuple[int | None, int | None]:
    return getattr(node, "line", None), getattr(node, "col", None)


def keyword_values(node: SList, start: int, allowed: tuple[str, ...], file: str | None) -> dict[str, SExpr]:
    """The `:key value` pairs of node[start:], each key one of `allowed` and given once (lower-cased keys)."""
    out: dict[str, SExpr] = {}
    i = start
    while i < len(node):
        tok = node[i]
        if not isinstance(tok, Sym):
            raise ParseError("expected a keyword, got a list", file, *where(tok))
        key = tok.lower()
        if key not in allowed:
            raise ParseError(f"unexpected {key!r} (expected one of {', '.join(allowed)})", file, tok.line, tok.col)
        if key in out:
            raise ParseError(f"duplicate {key}", file, tok.line, tok.col)
        if i + 1 >= len(node):
            raise ParseError(f"missing value after {key}", file, tok.line, tok.col)
        out[key] = node[i + 1]
        i += 2
    return out
