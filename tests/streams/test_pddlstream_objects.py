"""The objects a PDDLStream program hands over are read as PDDLStream means them, or refused by name.

The stand-in classes below are ours: they carry the attribute names PDDLStream's own classes carry (its
PDDLProblem namedtuple, StreamInfo/FunctionInfo, PartialInputs, WildOutput), which is all solve() looks at.
"""

from __future__ import annotations

from collections import namedtuple

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import as_problem
from llmtamp.errors import ConfigError
from llmtamp.streams import StreamInfo
from llmtamp.streams.adapters import WildOutput, from_callable
from llmtamp.streams.info import PartialInputs, as_stream_info

DOMAIN = """
(define (domain hop)
  (:predicates (At ?x) (Num ?x) (Next ?x ?y))
  (:action hop :parameters (?x ?y) :precondition (and (At ?x) (Next ?x ?y))
    :effect (and (At ?y) (not (At ?x)) (increase (total-cost) 1))))
"""
STREAMS = """
(define (stream hop)
  (:stream next :inputs (?x) :domain (Num ?x) :outputs (?y) :certified (and (Num ?y) (Next ?x ?y)))
  (:stream big :inputs (?x) :domain (Num ?x) :certified (Big ?x)))
"""
GOAL = ("exists", ["?y"], ("and", ("At", "?y"), ("Big", "?y")))
ProblemTuple = namedtuple("PDDLProblem", ["domain_pddl", "constant_map", "stream_pddl", "stream_map", "init", "goal"])


def _streams(next_fn=None):
    return {"next": next_fn or (lambda x: iter([[(x + 1,)]])), "big": lambda x: x >= 2}


class _PartialInputs:  # PDDLStream's PartialInputs attributes
    def __init__(self, inputs="", unique=False):
        self.inputs, self.unique, self.test, self.stream = tuple(inputs.split()), unique, lambda *a: True, None


class _Info:  # PDDLStream's StreamInfo attributes, with its constructor defaults
    def __init__(self, **kw):
        self.p_success, self.overhead, self.effort, self.estimate = None, None, None, False
        self.eager, self.eager_skeleton, self.defer_fn = False, False, lambda *a, **k: False
        self.opt_gen_fn, self.negate, self.simultaneous, self.verbose = _PartialInputs(), False, False, True
        self.__dict__.update(kw)


class _Wild:  # PDDLStream's WildOutput attributes
    def __init__(self, values=(), facts=(), actions=(), replan=False):
        self.values, self.facts, self.actions, self.replan, self.enumerated = list(values), list(facts), list(actions), replan, False


@pytest.mark.parametrize("form", ["namedtuple", "tuple"])
def test_pddlstream_problem_tuples_are_solved(form):
    fields = (DOMAIN, {}, STREAMS, _streams(), [("At", 0), ("Num", 0)], GOAL)
    problem = ProblemTuple(*fields) if form == "namedtuple" else fields
    s = solve(problem, algorithm="adaptive", max_time=60)
    assert s.solved and s.plan == [("hop", (0, 1)), ("hop", (1, 2))]


def test_a_tuple_of_the_wrong_shape_is_refused():
    with pytest.raises(ConfigError, match="6-field PDDLProblem"):
        as_problem((DOMAIN, {}, STREAMS))


def test_debug_stream_map_only_without_streams():
    plain = as_problem((DOMAIN, {}, None, "debug", [("At", 0)], ("At", 0)))
    assert plain.stream_map == {}
    with pytest.raises(ConfigError, match=r"'debug' \(PDDLStream's debug streams\).*next, big"):
        as_problem((DOMAIN, {}, STREAMS, "debug", [("At", 0)], GOAL))


def test_pddlstream_info_objects_become_stream_info():
    info = as_stream_info("big", _Info(p_success=0, eager=True, opt_gen_fn=_PartialInputs(unique=True)))
    assert isinstance(info, StreamInfo) and info.p_success == 0 and info.eager is True
    fn_info = as_stream_info("dist", _Info(opt_fn=lambda a, b: 3.0))
    assert fn_info.optimistic_value([1, 2]) == 3.0
    s = solve((DOMAIN, {}, STREAMS, _streams(), [("At", 0), ("Num", 0)], GOAL), algorithm="focused", max_time=60,
              stream_info={"big": _Info(eager=True), "next": _Info(overhead=1, p_success=0.5)})
    assert s.solved and len(s.plan) == 2


@pytest.mark.parametrize("fields, message", [
    ({"opt_gen_fn": object()}, "neither a PartialInputs nor a callable"),
    ({"effort": lambda *xs: 1.0}, "effort function"),
    ({"eager_skeleton": True}, "eager_skeleton"),
    ({"estimate": True}, "estimate is not supported"),
    ({"shared": True}, "does not implement: shared"),
])
def test_info_fields_we_do_not_implement_are_refused_by_name(fields, message):
    with pytest.raises(ValueError, match=message):
        as_stream_info("next", _Info(**fields))


def test_a_refused_value_is_named_without_its_address():
    class BeliefUpdate:
        pass

    with pytest.raises(ValueError) as info:
        as_stream_info("GE", _Info(opt_gen_fn=BeliefUpdate()))
    assert "opt_gen_fn=BeliefUpdate" in str(info.value) and " at 0x" not in str(info.value)


def test_pddlstream_opt_gen_fns_are_read():
    def belief_update(*args):
        return iter([])

    assert as_stream_info("GE", _Info(opt_gen_fn=belief_update)).opt_gen_fn is belief_update
    assert as_stream_info("GE", _Info(opt_gen_fn=_PartialInputs("?x", unique=True))).opt_gen_fn == PartialInputs("?x", True)


def test_pddlstream_wild_outputs_are_read():
    batches = list(from_callable(lambda x: iter([_Wild([(x + 1,)], [("Num", 9)])])).make(1))
    assert batches == [WildOutput([(2,)], [("Num", 9)])]
    s = solve((DOMAIN, {}, STREAMS, _streams(lambda x: iter([_Wild([(x + 1,)])])), [("At", 0), ("Num", 0)], GOAL),
              algorithm="incremental", max_time=60)
    assert s.solved and s.stats["stream_errors"] == 0


@pytest.mark.parametrize("wild, message", [(_Wild(actions=[("a",)]), "actions"), (_Wild(replan=True), "replan")])
def test_wild_output_features_we_do_not_implement_are_refused(wild, message):
    with pytest.raises(TypeError, match=message):
        list(from_callable(lambda x: iter([wild])).make(1))
