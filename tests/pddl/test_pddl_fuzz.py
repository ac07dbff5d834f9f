"""Random truncations and mutations of valid corpus files must raise ParseError (located) and nothing else."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from llmtamp.errors import ParseError
from llmtamp.pddl import parse_domain, parse_problem

CORPUS = Path(__file__).parent / "corpus"
DOMAINS = sorted(CORPUS.glob("*_domain.pddl"))
PAIRS = [(d, p) for d in DOMAINS for p in sorted(CORPUS.glob(d.name.replace("_domain.pddl", "_*.pddl"))) if p != d]
# Pieces a careless edit (or an LLM) tends to produce; mutations splice them into valid files.
FRAGMENTS = [
    "(", ")", "()", "-", " - ", "?x", "?", ":", "=", "(=", "(not", "(and", "(or ", "(forall (?z)", "(exists (",
    "(when", "(imply", "(increase (total-cost)", "(total-cost)", "1.5", "-3", "nan", "inf", "1e999", "object",
    ":parameters", ":precondition", ":effect", ":types", ":objects", ":init", ":goal", ":metric", ":derived",
    ":action", "either", "; comment\n", "\n", "\t", "\x00", "\u00e9", "\u00a0", "(:requirements :typing)",
    "- number", "(- ", "minimize", "define", "(domain", "(problem", "(:domain", "\"", "#", "0",
]

# LLMTAMP_FUZZ_EXAMPLES=2000 fuzzes deeper than the default, which keeps the suite fast.
SETTINGS = settings(max_examples=int(os.environ.get("LLMTAMP_FUZZ_EXAMPLES", "50")), deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


PIECES = st.one_of(st.sampled_from(FRAGMENTS), st.text(max_size=4))


def _mutate(text: str, data: st.DataObject) -> str:
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        i = data.draw(st.integers(0, len(text)), label="at")
        kind = data.draw(st.sampled_from(["insert", "delete", "replace", "swap"]), label="kind")
        j = min(len(text), i + data.draw(st.integers(1, 12), label="width"))
        if kind == "insert":
            text = text[:i] + data.draw(PIECES) + text[i:]
        elif kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "replace":
            text = text[:i] + data.draw(PIECES) + text[j:]
        else:
            k = data.draw(st.integers(0, len(text)), label="other")
            a, b = sorted((i, k))
            text = text[:a] + text[b:j] + text[a:b] + text[j:] if j > b else text
    return text


def _parses_or_located_error(fn) -> None:
    try:
        fn()
    except ParseError as exc:
        assert exc.file is not None
        assert "\n" not in exc.located()
        if exc.line is not None:
            assert exc.line >= 1 and exc.col is not None and exc.col >= 1


@pytest.mark.parametrize("path", DOMAINS, ids=lambda p: p.stem)
@SETTINGS
@given(cut=st.floats(0.0, 1.0))
def test_truncated_domain_raises_parse_error(path, cut):
    text = path.read_text().rstrip()
    truncated = text[: int(cut * (len(text) - 1))]
    with pytest.raises(ParseError):
        parse_domain(truncated, str(path))


@pytest.mark.parametrize("domain_path,problem_path", PAIRS, ids=lambda p: p.stem)
@SETTINGS
@given(cut=st.floats(0.0, 1.0))
def test_truncated_problem_raises_parse_error(domain_path, problem_path, cut):
    domain = parse_domain(domain_path.read_text(), str(domain_path))
    text = problem_path.read_text().rstrip()
    truncated = text[: int(cut * (len(text) - 1))]
    with pytest.raises(ParseError):
        parse_problem(truncated, domain, str(problem_path))


@pytest.mark.parametrize("path", DOMAINS, ids=lambda p: p.stem)
@SETTINGS
@given(data=st.data())
def test_mutated_domain_parses_or_raises_parse_error(path, data):
    text = _mutate(path.read_text(), data)
    _parses_or_located_error(lambda: parse_domain(text, str(path)))


@pytest.mark.parametrize("domain_path,problem_path", PAIRS, ids=lambda p: p.stem)
@SETTINGS
@given(data=st.data())
def test_mutated_problem_parses_or_raises_parse_error(domain_path, problem_path, data):
    domain = parse_domain(domain_path.read_text(), str(domain_path))
    text = _mutate(problem_path.read_text(), data)
    _parses_or_located_error(lambda: parse_problem(text, domain, str(problem_path)))
    _parses_or_located_error(lambda: parse_problem(text, None, str(problem_path)))
