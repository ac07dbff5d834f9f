"""Parsers for LLM answers, shared by every LLM component.

Answers are free text with reasoning, then one or more sections introduced by a header line
(`--Plan--:`, `--Poses--:`, `Placements:` ...). Headers are matched by their letters only, so markdown
decoration (`**--Plan--:**`, `### Plan:`) does not matter; the *last* occurrence of a header wins, because
models often quote the header while reasoning before the final answer (samplers may read every occurrence
instead: `protocol.sampler_drafts`). A section runs until the next
header line or the end of the text; code fences and blank lines inside it are skipped.

Nothing here raises anything but `MissingSection` (a ParseError: the header is absent, which the
components count as `no_plan` or `no_samples`); malformed lines come back as format-error strings
that name the line, so they can be fed back to the model and counted.
"""

from __future__ import annotations

import math
import re

from llmtamp.errors import ParseError

_MARKUP = " \t*#`>_"
# a header name: a letter, then letters, digits and " _+/-" (one character class: matching is linear)
_HEADER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9 _+/-]*")
_LIST_MARK = re.compile(r"^(?:[-*+•]\s+|\d+\s*[.)]\s+|step\s+\d+\s*[:.)]\s*)", re.IGNORECASE)
# a number: each digit run can be matched one way only (`\d+\.?\d*` split long runs two ways: quadratic)
_NUMBER = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$")
_MAX_LINE = 400  # longer lines are quoted shortened in error messages


class MissingSection(ParseError):
    """The answer has no section with the requested header."""

    def __init__(self, header: str):
        self.header = header
        super().__init__(f"the answer has no {header!r} section")


def _key(text: str) -> str:
    return re.sub(r"[^a-z0-9]", "", text.lower())


def _clean(line: str) -> str:
    return line.strip().strip(_MARKUP).strip()


def _header_of(line: str) -> tuple[str, str] | None:
    """(key, rest after the colon) when `line` is a section header line, else None."""
    # `-- NAME --: rest`, split with string operations: a single regex with optional dashes and spaces around
    # the name backtracked quadratically on a line of a word and thousands of spaces
    head, colon, rest = _clean(line).partition(":")
    if not colon:
        return None
    name = head.lstrip("-").lstrip().rstrip().rstrip("-").rstrip()
    if len(name) > 40 or not _HEADER_NAME.fullmatch(name):
        return None
    return _key(name), rest.strip().strip(_MARKUP).strip()


def quote(line: str) -> str:
    """A line for an error message: stripped and shortened."""
    s = line.strip()
    return s if len(s) <= _MAX_LINE else s[: _MAX_LINE - 3] + "..."


def section_lines(text: str, header: str, every: bool = False) -> list[str]:
    """The non-empty lines of the last `header` section of `text` (raises MissingSection); `every`: of all
    its sections, in order (several drafts in one answer, which the reference's sampler reader all read)."""
    if not isinstance(text, str):
        raise MissingSection(header)
    want = _key(header)
    lines = text.splitlines()
    starts: list[tuple[int, str]] = []
    for i, line in enumerate(lines):
        h = _header_of(line)
        if h is not None and h[0] == want:
            starts.append((i, h[1]))
    if not starts:
        raise MissingSection(header)
    out: list[str] = []
    for start, first_rest in starts if every else starts[-1:]:
        out += _section_body(lines, start, first_rest)
    return out


def _section_body(lines: list[str], start: int, first_rest: str) -> list[str]:
    out = [first_rest] if first_rest else []
    for line in lines[start + 1:]:
        h = _header_of(line)
        if h is not None and not re.match(r"^[(\[\d+.-]", h[1]):
            break  # the next section (or a prose line such as "Note: ..."); "Step 1: (a b)" stays an item
        s = line.strip()
        if not s or s.startswith("```"):
            continue
        out.append(s)
    return out


def _strip_item(line: str) -> str:
    s = _clean(line)
    s = _LIST_MARK.sub("", s)
    return s.strip().strip(_MARKUP).strip()


def parse_plan_section(text: str) -> list[str]:
    """The action lines of the last `--Plan--:` section, list markers and markup removed.

    Raises MissingSection when there is no plan section; an empty list is an empty plan.
    """
    out = []
    for line in section_lines(text, "--Plan--:"):
        s = _strip_item(line)
        if s:
            out.append(s)
    return out


def parse_action(line: str) -> tuple[str, tuple[str, ...]] | None:
    """`(pick a o1 #p0)` -> ('pick', ('a', 'o1', '#p0')); doubled parentheses and `;` comments are
    accepted; None when the line is not one parenthesised ground action."""
    s = line.split(";", 1)[0].strip()
    while s.startswith("((") and s.endswith("))"):
        s = s[1:-1].strip()
    if not (s.startswith("(") and s.endswith(")")):
        return None
    body = s[1:-1].replace(",", " ").split()
    if not body or any(("(" in t or ")" in t) for t in body):
        return None
    return body[0].lower(), tuple(t.lower() for t in body[1:])


def parse_numbers(text: str) -> tuple[float, ...] | None:
    """`(0.1, -2, 3e-2)` or `0.1 -2 0.03` -> floats; None if any token is not a finite number."""
    s = text.strip().strip(_MARKUP).strip()
    if s.startswith("(") and s.endswith(")") or s.startswith("[") and s.endswith("]"):
        s = s[1:-1]
    tokens = s.replace(",", " ").split()
    if not tokens:
        return None
    values = []
    for t in tokens:
        if not _NUMBER.match(t):
            return None
        v = float(t)
        if not math.isfinite(v):
            return None
        values.append(v)
    return tuple(values)


def parse_number_tuples(text: str, header: str, n_fields: int, every: bool = False) -> tuple[list[tuple[float, ...]], list[str]]:
    """Tuples of exactly `n_fields` numbers, one per line of the last `header` section (`every`: of all of
    them), and one format-error message per line that is not such a tuple. Raises MissingSection without the
    header."""
    values: list[tuple[float, ...]] = []
    errors: list[str] = []
    for line in section_lines(text, header, every):
        item = _strip_item(line)
        nums = parse_numbers(item)
        if nums is None:
            errors.append(f"could not read {quote(line)!r}: expected {n_fields} numbers")
        elif len(nums) != n_fields:
            errors.append(f"{quote(line)!r} has {len(nums)} numbers, expected {n_fields}")
        else:
            values.append(nums)
    return values, errors


def parse_keyed_tuples(text: str, header: str) -> tuple[list[tuple[tuple[str, ...], tuple[float, ...]]], list[str]]:
    """Lines `(#p0 b1 plate): (x y yaw)` of the last `header` section as (name tokens, numbers), plus
    format-error messages for lines that do not read that way. Raises MissingSection without the header."""
    items: list[tuple[tuple[str, ...], tuple[float, ...]]] = []
    errors: list[str] = []
    for line in section_lines(text, header):
        item = _strip_item(line)
        m = re.match(r"^\(([^()]*)\)\s*[:=]\s*(.+)$", item)
        if not m:
            errors.append(f"could not read {quote(line)!r}: expected (NAME ARGS ...): (NUMBERS)")
            continue
        names = tuple(t.lower() for t in m.group(1).replace(",", " ").split())
        nums = parse_numbers(m.group(2))
        if not names:
            errors.append(f"{quote(line)!r} names no value")
        elif nums is None:
            errors.append(f"could not read the numbers of {quote(line)!r}")
        else:
            items.append((names, nums))
    return items, errors


__all__ = [
    "MissingSection",
    "parse_action",
    "parse_keyed_tuples",
    "parse_number_tuples",
    "parse_numbers",
    "parse_plan_section",
    "quote",
    "section_lines",
]
