"""Stream features llmtamp does not implement are refused with an error naming them, never ignored."""

from __future__ import annotations

import dataclasses

import pytest

from llmtamp import solve
from llmtamp.errors import ConfigError
from llmtamp.examples import scan_exogenous, shelf_fluent
from llmtamp.streams import StreamInfo


def test_a_fluent_test_whose_fact_feeds_another_stream_is_refused():
    p = shelf_fluent.make_problem(2)
    streams = p.stream_pddl.replace(":inputs (?b ?p) :domain (Pose ?b ?p)", ":inputs (?b ?p) :domain (and (Pose ?b ?p) (Reachable ?b))")
    with pytest.raises(ConfigError, match="'test-reachable' has :fluents"):
        solve(dataclasses.replace(p, stream_pddl=streams), max_time=10)


def test_an_exogenous_stream_certifying_a_fluent_predicate_is_refused():
    p = scan_exogenous.make_problem(1)
    streams = p.stream_pddl.replace(":certified (Grasp ?b ?p ?g)", ":certified (and (Grasp ?b ?p ?g) (HandEmpty))")
    with pytest.raises(ConfigError, match="'plan-grasp' has fluent domain conditions.*certifies a fluent predicate"):
        solve(dataclasses.replace(p, stream_pddl=streams), max_time=10)


def test_an_optimistic_generator_must_be_callable():
    with pytest.raises(ConfigError, match="opt_gen_fn"):
        StreamInfo(opt_gen_fn="?r")


def test_pddlstream_info_keywords_are_accepted():
    info = StreamInfo(p_success=None, overhead=None, negate=True, simultaneous=True, verbose=False)
    assert info.p_success > 0.99 and info.overhead >= 0
    assert StreamInfo(opt_fn=lambda a, b: 2.5).optimistic_value([1, 2]) == 2.5
