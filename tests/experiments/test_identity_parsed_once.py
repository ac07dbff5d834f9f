"""The planner and domain names are parsed once, where the user's text enters (the CLI's flags, a sweep spec's
grid, RunSpec's own names), and travel as PlannerId/DomainId from there: the run, the domain builder, the LLM
wiring and the record's finish parse nothing again. Counted by wrapping the two parse functions."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from llmtamp.cli import main
from llmtamp.experiments.spec import check_runnable, parse_spec
from llmtamp.experiments.sweep import run_sweep
from llmtamp.identity import DomainId, PlannerId
from llmtamp.llm.scripted import ScriptedModel
from llmtamp.records import RunSpec
from llmtamp.runs import execute


@pytest.fixture
def parses(monkeypatch) -> Counter:
    counts: Counter = Counter()
    for cls in (PlannerId, DomainId):
        original = cls.parse.__func__  # type: ignore[attr-defined]

        def counting(c, name, _original=original, _kind=cls.__name__):
            counts[_kind] += 1
            return _original(c, name)

        monkeypatch.setattr(cls, "parse", classmethod(counting))
    return counts


def test_llmtamp_solve_parses_each_name_once(parses, capsys):
    assert main(["solve", " Blocked ", "--planner", "adaptive", "--time-limit", "60", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert (record["planner"], record["domain"], record["outcome"]) == ("adaptive", "blocked", "solved")
    assert parses == {"PlannerId": 1, "DomainId": 1}


def test_a_run_of_parsed_identities_parses_nothing(parses, tmp_path):
    spec = RunSpec(PlannerId("adaptive", "model", "direct"), DomainId("blocked", 1), 0, time_limit_s=30,
                   model="scripted:two", artifacts_dir=str(tmp_path),
                   llm_model=ScriptedModel(["no abstraction here", "nor here"]))  # the LLM wiring runs too
    record = execute(spec)
    assert record.planner == "adaptive-direct-model" and record.llm_calls == 2
    assert parses == {}


def test_the_python_api_parses_its_names_once(parses):
    spec = RunSpec("adaptive", "packing-03", 0)
    assert (spec.planner, spec.domain) == (PlannerId("adaptive"), DomainId("packing", 3))
    assert spec.key() == ("adaptive", "packing-3", "none", 0)
    assert parses == {"PlannerId": 1, "DomainId": 1}


def test_a_sweep_parses_each_listed_name_once_not_once_per_run(parses, tmp_path):
    spec = parse_spec({"run_fn": "llmtamp.experiments.trivial:trivial", "time_limit_s": 5,
                       "grid": [{"planners": ["adaptive", "bilevel"], "domains": ["blocked"], "seeds": 3}]})
    assert parses == {"PlannerId": 2, "DomainId": 1}
    check_runnable(spec)  # builds the scene of each domain, from its DomainId
    result = run_sweep(spec, tmp_path / "r.sqlite", progress=False)
    assert result.total == result.ran == 6 and len(result.records) == 6
    assert {r.key() for r in result.records} == {(p, "blocked", "none", s) for p in ("adaptive", "bilevel")
                                                 for s in range(3)}
    assert parses == {"PlannerId": 2, "DomainId": 1}
