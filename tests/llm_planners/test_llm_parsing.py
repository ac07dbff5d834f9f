"""Response parsers: known answers read as intended, and fuzzed answers fail only in classified ways."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from llmtamp.llm_planners.parsing import (
    MissingSection,
    parse_action,
    parse_keyed_tuples,
    parse_number_tuples,
    parse_numbers,
    parse_plan_section,
)


def test_plan_section_last_header_wins_and_markup_is_removed():
    text = "Reasoning quotes --Plan--: first.\n--Plan--:\n(wrong)\n**--Plan--:**\n1. (move q0 q1)\n- ((pick a b))\n\n```\n(place a b) ; done\n```\n"
    lines = parse_plan_section(text)
    assert lines == ["(move q0 q1)", "((pick a b))", "(place a b) ; done"]
    assert [parse_action(x) for x in lines] == [("move", ("q0", "q1")), ("pick", ("a", "b")), ("place", ("a", "b"))]


def test_plan_section_stops_at_next_section_and_keeps_step_items():
    text = "--Plan--:\nStep 1: (move a b)\n--Poses--:\n(#p0 b1 s): (1 2 3)\n"
    assert parse_plan_section(text) == ["(move a b)"]


def test_missing_and_empty_plan_sections_differ():
    with pytest.raises(MissingSection):
        parse_plan_section("There is no plan: the goal is unreachable.")
    assert parse_plan_section("The goal already holds.\n--Plan--:\n") == []


def test_parse_action_rejects_non_actions():
    assert parse_action("move a b") is None
    assert parse_action("(move (a) b)") is None
    assert parse_action("()") is None
    assert parse_action("(MOVE A #B)") == ("move", ("a", "#b"))


def test_number_tuples_count_and_classify():
    text = "Placements:\n(0, 0.0, 0.1, 0.2)\n* 1 -0.5 2e-2 .3\n0 1 2\n(nan, 1, 2, 3)\nabout here\n"
    values, errors = parse_number_tuples(text, "Placements:", 4)
    assert values == [(0.0, 0.0, 0.1, 0.2), (1.0, -0.5, 0.02, 0.3)]
    assert len(errors) == 3 and "has 3 numbers" in errors[0]
    with pytest.raises(MissingSection):
        parse_number_tuples("(0 1 2 3)", "Placements:", 4)


def test_keyed_tuples():
    items, errors = parse_keyed_tuples("--Poses--:\n(#p0 b1 plate): (0.1, 0.2, 0.0)\n(#p1 b2): x\nbad line\n", "--Poses--:")
    assert items == [(("#p0", "b1", "plate"), (0.1, 0.2, 0.0))]
    assert len(errors) == 2


_pieces = st.sampled_from(
    ["--Plan--:", "--Poses--:", "Placements:", "Positions:", "**--Plan--:**", "(", ")", "((", "))", ",", ":", ";",
     "#p0", "nan", "inf", "1e309", "-0.5", "1.", ".5", "1e-3", "move", "a", "```", "1.", "- ", "Step 1:", "\n", " ", "\t"]
)
_texts = st.one_of(st.text(max_size=300), st.lists(st.one_of(_pieces, st.text(max_size=6)), max_size=60).map("".join))


@settings(max_examples=1200, deadline=None)
@given(_texts, st.integers(min_value=1, max_value=5))
def test_fuzz_parsers_fail_only_in_classified_ways(text, n):
    for header in ("--Plan--:", "Placements:"):
        try:
            lines = parse_plan_section(text) if header == "--Plan--:" else None
            if lines is not None:
                for line in lines:
                    a = parse_action(line)
                    assert a is None or (a[0] and all(isinstance(x, str) for x in a[1]))
            values, errors = parse_number_tuples(text, header, n)
            assert all(len(v) == n for v in values)
            assert all(isinstance(e, str) for e in errors)
            items, kerrors = parse_keyed_tuples(text, header)
            assert all(names for names, _ in items) and all(isinstance(e, str) for e in kerrors)
        except MissingSection:
            pass
    nums = parse_numbers(text)
    assert nums is None or all(math.isfinite(x) for x in nums)


@pytest.mark.timeout(30)
@pytest.mark.parametrize("tail", ["x", "-x", ":", " -- x"])
def test_hostile_long_lines_parse_in_linear_time(tail):
    # a word, 100k spaces and a character: the old header pattern backtracked for minutes on 6,000
    hostile = "Plan" + " " * 100_000 + tail
    text = f"reasoning\n{hostile}\n--Plan--:\n(move a b)\n{hostile}\nPlacements:\n(1, 2, 3)\n{hostile}\n"
    # "Plan<spaces>:" is itself a plan header (the last one wins); the others are plan lines
    assert parse_plan_section(text) == ([] if tail == ":" else ["(move a b)", hostile.strip()])
    values, errors = parse_number_tuples(text, "Placements:", 3)
    assert values == [(1.0, 2.0, 3.0)]
    parse_keyed_tuples(text, "Placements:")
    with pytest.raises(MissingSection):
        parse_plan_section(("Plan" + " " * 100_000 + "x\n") * 3)


def test_header_names_keep_their_decoration_rules():
    assert parse_plan_section("-- Plan --:\n(a)") == ["(a)"]
    assert parse_plan_section("**--Plan--:** (b)\n(c)") == ["(b)", "(c)"]
    with pytest.raises(MissingSection):
        parse_plan_section("--(Plan)--:\n(a)")


@pytest.mark.timeout(30)
@pytest.mark.parametrize("tail", ["x", ".x", "e", "e+", ".5e"])
def test_hostile_long_numbers_parse_in_linear_time(tail):
    # 100k digits and a bad tail: the old number pattern split the digits two ways and ran for minutes on 20,000
    token = "1" * 100_000 + tail
    assert parse_numbers(f"({token}, 2, 3)") is None
    values, errors = parse_number_tuples(f"Placements:\n({token}, 2, 3)\n(1, 2, 3)\n", "Placements:", 3)
    assert values == [(1.0, 2.0, 3.0)] and len(errors) == 1
    assert parse_numbers("0." + "5" * 100_000 + "e3") == (float("0." + "5" * 100_000 + "e3"),)
