"""parse(write(x)) == x on every corpus domain and problem, and the writer is a fixpoint after one pass."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from llmtamp.pddl import parse_domain, parse_problem, write_domain, write_problem
from llmtamp.pddl.files import load_domain, load_problem

CORPUS = Path(__file__).parent / "corpus"
ENTRIES = json.loads((CORPUS / "index.json").read_text())["problems"]
DOMAIN_FILES = sorted({e["domain"] for e in ENTRIES})


def test_index_lists_every_corpus_file():
    listed = set(DOMAIN_FILES) | {e["problem"] for e in ENTRIES}
    assert listed == {p.name for p in CORPUS.glob("*.pddl")}


@pytest.mark.parametrize("name", DOMAIN_FILES)
def test_domain_round_trip(name):
    domain = load_domain(CORPUS / name)
    text = write_domain(domain)
    again = parse_domain(text, "written")
    assert again == domain
    assert write_domain(again) == text


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda e: e["problem"])
def test_problem_round_trip(entry):
    domain = load_domain(CORPUS / entry["domain"])
    problem = load_problem(CORPUS / entry["problem"], domain)
    text = write_problem(problem)
    assert parse_problem(text, domain, "written") == problem
    assert parse_problem(text, None, "written") == problem  # without the domain nothing is checked, same model


def test_round_trip_keeps_what_the_model_carries():
    domain = load_domain(CORPUS / "logistics_typed_domain.pddl")
    assert ("truck", "locatable") in domain.types and ("depot", "place") in domain.types
    assert [(c.name, c.type) for c in domain.constants] == [("hub", "depot")]
    roads = load_domain(CORPUS / "roads_costs_domain.pddl")
    problem = load_problem(CORPUS / "roads_costs_p2.pddl", roads)
    facts = {str(f.term): f.value for f in problem.init if hasattr(f, "term")}
    assert facts["(road-length a b)"] == 1.5 and facts["(total-cost)"] == 0
    assert problem.metric is not None and problem.metric[0] == "minimize"
    assert parse_problem(write_problem(problem), roads) == problem


def test_names_are_case_insensitive_and_comments_ignored():
    text = (CORPUS / "blocks_axioms_p3.pddl").read_text()
    domain = load_domain(CORPUS / "blocks_axioms_domain.pddl")
    shouted = "; a comment (with parentheses\n" + text.upper().replace("(:GOAL", "; (:goal\n(:GOAL")
    assert parse_problem(shouted, domain) == parse_problem(text, domain)
