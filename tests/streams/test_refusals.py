"""Stream features llmtamp does not implement are refused with an error naming them, never ignored."""

from __future__ import annotations

import dataclasses

import pytest

from llmtamp import solve
from llmtamp.errors import ConfigError
from llmtamp.examples import courier_fluent, scan_exogenous, shelf_fluent
from llmtamp.streams import StreamInfo, from_fn


def test_a_fluent_test_whose_fact_feeds_another_stream_is_refused():
    p = shelf_fluent.make_problem(2)
    streams = p.stream_pddl.replace(":inputs (?b ?p) :domain (Pose ?b ?p)", ":inputs (?b ?p) :domain (and (Pose ?b ?p) (Reachable ?b))")
    with pytest.raises(ConfigError, match="'test-reachable' has :fluents"):
        solve(dataclasses.replace(p, stream_pddl=streams), max_time=10)


@pytest.mark.parametrize(
    "old, new, message",
    [
        (":certified (Route ?a ?b ?r)))", ":certified (Route ?a ?b ?r))\n  (:stream check :inputs (?a ?b ?r) "
         ":domain (Route ?a ?b ?r) :outputs (?x) :certified (Spot ?x)))", "stream 'check' takes its fact 'route'"),
        (":certified (Route ?a ?b ?r)))", ":certified (and (Route ?a ?b ?r) (Spot ?r))))", "must name every input"),
    ],
)
def test_a_fluent_stream_whose_facts_other_streams_need_is_refused(old, new, message):
    p = courier_fluent.make_problem()
    stream_map = {**p.stream_map, "check": from_fn(lambda a, b, r: (a,))}
    with pytest.raises(ConfigError, match=message):
        solve(dataclasses.replace(p, stream_pddl=p.stream_pddl.replace(old, new), stream_map=stream_map), max_time=10)


@pytest.mark.parametrize("make", [courier_fluent.make_problem, shelf_fluent.make_problem])
def test_fluents_naming_an_undeclared_predicate_are_refused(make):
    p = make()
    name = "CrateAt" if make is courier_fluent.make_problem else "AtPose"
    streams = p.stream_pddl.replace(f":fluents ({name})", f":fluents ({name}x)")
    with pytest.raises(ConfigError, match=f"names {name.lower()}x, which the domain does not declare"):
        solve(dataclasses.replace(p, stream_pddl=streams), max_time=10)


def test_a_fluent_stream_whose_fact_an_axiom_uses_is_refused():
    p = courier_fluent.make_problem()
    domain = p.domain_pddl.replace("(Route ?a ?b ?r))", "(Route ?a ?b ?r) (Linked ?a))\n  (:derived (Linked ?a) "
                                   "(exists (?b ?r) (Route ?a ?b ?r)))", 1)
    with pytest.raises(ConfigError, match="axioms cannot use its fact 'route'"):
        solve(dataclasses.replace(p, domain_pddl=domain), max_time=10)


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
