"""The compact letter display against a brute-force checker on random significance relations."""

from __future__ import annotations

import random
from itertools import combinations

import pytest
from analysis_fixtures import check_cld

from llmtamp.analysis.cld import compact_letters, letters_text


def test_hand_examples():
    # a chain: 1 differs only from 3
    assert compact_letters(["p1", "p2", "p3"], [("p1", "p3")]) == {"p1": ["a"], "p2": ["a", "b"], "p3": ["b"]}
    # nothing differs: one letter; everything differs: one letter each, best first
    assert compact_letters(["x", "y"], []) == {"x": ["a"], "y": ["a"]}
    assert compact_letters(["x", "y", "z"], [("x", "y"), ("y", "z"), ("x", "z")]) == {
        "x": ["a"], "y": ["b"], "z": ["c"]}
    assert compact_letters(["solo"], []) == {"solo": ["a"]}
    assert compact_letters([], []) == {}


def test_known_hard_case_needs_overlapping_letters():
    # 4-cycle of non-differences (1-2, 2-3, 3-4, 4-1 same; 1-3 and 2-4 differ): a greedy left-to-right
    # display gets this wrong; four letters are needed, one per edge.
    items = ["p1", "p2", "p3", "p4"]
    different = {frozenset(("p1", "p3")), frozenset(("p2", "p4"))}
    letters = compact_letters(items, [tuple(p) for p in different])
    check_cld(items, different, letters)
    assert sum(len(v) for v in letters.values()) == 8


def test_random_relations_brute_force():
    rng = random.Random(1234)
    for _ in range(1500):
        n = rng.randrange(1, 10)
        items = [f"p{i}" for i in range(n)]
        density = rng.choice((0.1, 0.3, 0.5, 0.7, 0.9))
        different = {frozenset(p) for p in combinations(items, 2) if rng.random() < density}
        letters = compact_letters(items, [tuple(sorted(p)) for p in different])
        check_cld(items, different, letters)


def test_checker_catches_a_wrong_display():
    items = ["p1", "p2", "p3"]
    different = {frozenset(("p1", "p3"))}
    with pytest.raises(AssertionError, match="do not differ"):
        check_cld(items, different, {"p1": ["a"], "p2": ["a"], "p3": ["b"]})
    with pytest.raises(AssertionError, match="differ but share"):
        check_cld(items, different, {"p1": ["a"], "p2": ["a"], "p3": ["a"]})
    with pytest.raises(AssertionError, match="redundant"):
        check_cld(items, different, {"p1": ["a", "b"], "p2": ["a", "b", "c"], "p3": ["c"]})


def test_many_letters_and_bad_input():
    items = [f"p{i}" for i in range(60)]
    letters = compact_letters(items, list(combinations(items, 2)))
    assert letters["p0"] == ["a"] and letters["p26"] == ["A"] and letters["p52"] == ["a1"]
    assert letters_text(["a", "b"]) == "ab" and letters_text(["z", "a1"]) == "z,a1"
    with pytest.raises(ValueError):
        compact_letters(["x", "x"], [])
    with pytest.raises(ValueError):
        compact_letters(["x"], [("x", "ghost")])
