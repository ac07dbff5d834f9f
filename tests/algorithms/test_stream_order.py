"""engine.stream_order: `fail_first` samples values that are tested pairwise next to each other, so no expensive
step runs on a value that a later pairwise test rejects; `ratio` is the reference's order."""

from __future__ import annotations

import itertools

import pytest

from llmtamp import PDDLStreamProblem, solve
from llmtamp.algorithms.stream_plan import Step, order_stream_plan
from llmtamp.errors import ConfigError
from llmtamp.pddl.model import Atom
from llmtamp.settings import RunSettings
from llmtamp.settings.profiles import PAPER
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn, from_test
from llmtamp.streams.definitions import StreamDef

DOMAIN = """
(define (domain pair)
  (:constants a b)
  (:predicates (Block ?b) (Pose ?b ?p) (Kin ?b ?p ?q) (CFree ?b ?p ?b2 ?p2) (Done))
  (:action finish
    :parameters (?p ?q ?p2)
    :precondition (and (Kin a ?p ?q) (CFree a ?p b ?p2))
    :effect (Done)))
"""

STREAMS = """
(define (stream pair)
  (:stream sample-pose :inputs (?b) :domain (Block ?b) :outputs (?p) :certified (Pose ?b ?p))
  (:stream ik :inputs (?b ?p) :domain (Pose ?b ?p) :outputs (?q) :certified (Kin ?b ?p ?q))
  (:stream test-cfree :inputs (?b ?p ?b2 ?p2) :domain (and (Pose ?b ?p) (Pose ?b2 ?p2))
    :certified (CFree ?b ?p ?b2 ?p2)))
"""

INFO = {"test-cfree": StreamInfo(p_success=0.1)}


def _problem() -> PDDLStreamProblem:
    """Poses a0, a1, ... of a and b0, b1, ... of b; only a's poses from a3 on are clear of b; `ik` is needed for
    a's pose."""

    def poses(block):
        for i in itertools.count():
            yield (f"{block}{i}",)

    return PDDLStreamProblem(
        DOMAIN, STREAMS,
        {"sample-pose": from_gen_fn(poses), "ik": from_fn(lambda b, p: (f"q-{p}",)),
         "test-cfree": from_test(lambda b, p, b2, p2: int(p[1:]) >= 3)},
        init=[("Block", "a"), ("Block", "b")], goal=("Done",))


@pytest.mark.parametrize("algorithm", ["adaptive", "bilevel", "focused"])
def test_fail_first_runs_no_ik_on_a_pose_that_a_later_pairwise_test_rejects(algorithm):
    calls = {}
    for order in ("ratio", "fail_first"):
        s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info=INFO, stream_order=order)
        assert s.solved, (algorithm, order, s.reason)
        calls[order] = s.stats["evaluations_by_stream"]["ik"]
    # the plan order is sample-pose(a), ik(a), sample-pose(b), test-cfree(a, b): the ratio rule keeps it and
    # calls ik on a0, a1, a2 before test-cfree rejects them; fail_first tests a's pose against b's before ik
    assert calls["fail_first"] == 1 and calls["ratio"] > 1, calls


def _step(name: str, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> Step:
    params = tuple(f"?i{k}" for k in range(len(inputs)))
    stream = StreamDef(name, "stream" if outputs else "test", params,
                       tuple(Atom("Value", (p,)) for p in params), tuple(f"?o{k}" for k in range(len(outputs))))
    return Step(stream, inputs, outputs)


def test_fail_first_moves_a_tied_sampler_next_to_the_instance_it_is_tested_against():
    steps = [_step("sample-pose", ("a",), ("#pa",)), _step("sample-grasp", ("a",), ("#g",)),
             _step("sample-pose", ("b",), ("#pb",)), _step("test-cfree", ("#pa", "#pb"), ()),
             _step("test-grasp", ("#pa", "#g"), ())]
    info = {"test-cfree": StreamInfo(p_success=1e-3), "test-grasp": StreamInfo(p_success=1e-3)}
    names = lambda order: [f"{s.stream.name}{s.inputs}" for s in order_stream_plan(steps, info, order)]  # noqa: E731
    assert names("ratio") == ["sample-pose('a',)", "sample-grasp('a',)", "test-grasp('#pa', '#g')",
                              "sample-pose('b',)", "test-cfree('#pa', '#pb')"]
    # b's pose completes a pairwise test with a's (another instance of its stream): it goes before the grasp,
    # whose test joins two different streams' values and does not count
    assert names("fail_first") == ["sample-pose('a',)", "sample-pose('b',)", "test-cfree('#pa', '#pb')",
                                   "sample-grasp('a',)", "test-grasp('#pa', '#g')"]
    # nothing declared: the same order as the ratio rule
    assert order_stream_plan(steps, {}, "fail_first") == order_stream_plan(steps, {}, "ratio")
    with pytest.raises(ConfigError, match="stream order"):
        order_stream_plan(steps, info, "random")


def test_stream_order_is_a_setting_with_the_reference_order_in_the_paper_profile():
    assert RunSettings().engine.stream_order == "fail_first"
    assert PAPER["engine.stream_order"] == "ratio"
    assert RunSettings().replace({"engine.stream_order": "ratio"}).engine.stream_order == "ratio"
    with pytest.raises(ConfigError, match="stream_order"):
        RunSettings().replace({"engine.stream_order": "random"})
