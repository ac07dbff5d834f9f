"""Deferred stream evaluation (StreamInfo(defer_fn=...) with solve(replan_actions=...), algorithms/defer.py): a
result needed only after a replanning action stays unevaluated and the plan holds it as a StreamAction."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from llmtamp import solve
from llmtamp.algorithms.run_state import StreamAction
from llmtamp.errors import ConfigError
from llmtamp.settings.engine import EngineSettings
from llmtamp.streams import (
    DeferQuery,
    StreamInfo,
    defer_shared,
    defer_unique,
    get_defer_all_unbound,
    get_defer_any_unbound,
    never_defer,
)
from llmtamp.streams.defer import as_defer_fn
from llmtamp.streams.info import as_stream_info

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from pddlstream_replay import replay  # noqa: E402

# a pick-and-place of one block on a line: move to the block's grasp configuration, pick, move, place
DOMAIN = """
(define (domain carry)
  (:predicates (Conf ?q) (Pose ?p) (Kin ?q ?p) (Motion ?q1 ?t ?q2) (Goal ?p)
               (AtConf ?q) (AtPose ?p) (Holding) (HandEmpty) (Placed))
  (:action move :parameters (?q1 ?t ?q2)
    :precondition (and (Motion ?q1 ?t ?q2) (AtConf ?q1))
    :effect (and (AtConf ?q2) (not (AtConf ?q1))))
  (:action pick :parameters (?p ?q)
    :precondition (and (Kin ?q ?p) (AtConf ?q) (AtPose ?p) (HandEmpty))
    :effect (and (Holding) (not (AtPose ?p)) (not (HandEmpty))))
  (:action place :parameters (?p ?q)
    :precondition (and (Kin ?q ?p) (Goal ?p) (AtConf ?q) (Holding))
    :effect (and (AtPose ?p) (HandEmpty) (Placed) (not (Holding)))))
"""
STREAMS = """
(define (stream carry)
  (:stream inv-kin :inputs (?p) :domain (Pose ?p) :outputs (?q) :certified (and (Conf ?q) (Kin ?q ?p)))
  (:stream motion :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2)) :outputs (?t)
    :certified (Motion ?q1 ?t ?q2)))
"""


def _problem(calls: list):
    def motion(q1, q2):
        calls.append((q1, q2))
        return (q1, q2),

    stream_map = {"inv-kin": lambda p: (p + 10,), "motion": motion}
    init = [("Conf", 0), ("AtConf", 0), ("HandEmpty",), ("Pose", 1), ("AtPose", 1), ("Pose", 2), ("Goal", 2)]
    return (DOMAIN, {}, STREAMS, stream_map, init, ("Placed",))


class _PDDLStreamInfo:  # PDDLStream's StreamInfo attributes, as its constructor leaves them
    def __init__(self, defer_fn):
        self.p_success, self.overhead, self.effort, self.estimate = None, None, None, False
        self.eager, self.eager_skeleton, self.defer_fn, self.simultaneous = False, False, defer_fn, False


def _pddlstream_defer_fns():
    """Functions shaped as PDDLStream's defer functions are (their module, names and closure variables; bodies
    of our own, which llmtamp never calls)."""
    def get_defer_any_unbound(unique=False):
        def defer_any_unbound(result, bound_objects=frozenset()):
            return unique
        return defer_any_unbound

    def get_defer_all_unbound(inputs="", unique=False):
        inputs = tuple(inputs.split())

        def defer_all_unbound(result, bound_objects=frozenset()):
            return bool(inputs) and unique
        return defer_all_unbound

    fns = {"never": lambda *a, **k: False, "shared": lambda *a, **k: True, "unique": lambda r, *a, **k: r.is_refined(),
           "any": get_defer_any_unbound(), "all": get_defer_all_unbound(inputs="?q2", unique=True)}
    for fn in fns.values():
        fn.__module__ = "pddlstream.language.external"
    return fns


def test_pddlstream_defer_functions_become_ours():
    fns = _pddlstream_defer_fns()
    assert as_defer_fn("s", fns["never"]) is never_defer
    assert as_defer_fn("s", fns["shared"]) is defer_shared
    assert as_defer_fn("s", fns["unique"]) is defer_unique
    bound_free = DeferQuery("motion", ("?q1", "?q2"), ("v0", "#q1"), refined=True)
    any_unbound = as_defer_fn("s", fns["any"])
    assert any_unbound(bound_free) and not any_unbound(bound_free, bound_objects={"#q1"})
    all_unbound = as_defer_fn("s", fns["all"])  # inputs='?q2', unique=True
    assert all_unbound(bound_free) and not all_unbound(DeferQuery("motion", ("?q1", "?q2"), ("v0", "#q1"), False))
    assert as_stream_info("motion", _PDDLStreamInfo(fns["unique"])).defer_fn is defer_unique


def test_our_defer_functions():
    q = DeferQuery("motion", ("?q1", "?q2"), ("v0", "v1"), refined=False)
    assert not never_defer(q) and defer_shared(q) and not defer_unique(q)
    assert not get_defer_any_unbound()(q)  # both inputs real
    assert get_defer_all_unbound("")(q)  # no inputs named: always (PDDLStream's "empty implies defer_shared")
    with pytest.raises(ConfigError, match="no input \\?x"):
        get_defer_all_unbound("?x")(q)


@pytest.mark.parametrize("defer_fn", [never_defer, defer_shared, defer_unique, get_defer_any_unbound(),
                                      get_defer_all_unbound("?q2")])
@pytest.mark.parametrize("algorithm", ["adaptive", "focused"])
def test_without_replan_actions_a_defer_fn_changes_nothing(algorithm, defer_fn):
    base_calls: list = []
    base = solve(_problem(base_calls), algorithm=algorithm, max_time=60)
    calls: list = []
    s = solve(_problem(calls), algorithm=algorithm, max_time=60, stream_info={"motion": StreamInfo(defer_fn=defer_fn)})
    assert s.solved and s.plan == base.plan and calls == base_calls
    assert not any(isinstance(step, StreamAction) for step in s.plan)


@pytest.mark.parametrize("algorithm", ["adaptive", "focused"])
def test_a_result_needed_after_the_replan_action_is_a_stream_step(algorithm):
    calls: list = []
    problem = _problem(calls)
    s = solve(problem, algorithm=algorithm, max_time=60, stream_info={"motion": StreamInfo(defer_fn=defer_unique)},
              replan_actions={"pick"})
    assert s.solved, s.reason
    names = [step.name if isinstance(step, StreamAction) else step[0] for step in s.plan]
    assert names == ["move", "pick", "motion", "move", "place"]
    deferred = s.plan[2]
    assert isinstance(deferred, StreamAction) and deferred.inputs == (11, 12)
    assert (11, 12) not in calls  # left to the plan's executor: not called while solving
    placeholder, = deferred.outputs
    assert s.plan[3][1] == (11, placeholder, 12)  # the later action uses the optimistic output
    assert s.actions == [step for i, step in enumerate(s.plan) if i != 2]
    r = replay(problem, s.plan, s.certificate)  # the replay makes the stream call at that step
    assert r.valid, r.message


def test_a_never_deferred_stream_is_evaluated_with_replan_actions():
    calls: list = []
    s = solve(_problem(calls), algorithm="focused", max_time=60, replan_actions=("pick",))
    assert s.solved and len(s.plan) == 4 and (11, 12) in calls


def test_results_needed_before_the_replan_step_are_evaluated():
    calls: list = []  # replanning after the last action: every result is needed before it
    s = solve(_problem(calls), algorithm="adaptive", max_time=60, replan_actions={"place"},
              stream_info={"motion": StreamInfo(defer_fn=defer_shared)})
    assert s.solved and len(s.plan) == 4 and (11, 12) in calls


def test_replan_actions_are_checked_and_read_from_sets():
    with pytest.raises(ConfigError, match="no action grab"):
        solve(_problem([]), algorithm="focused", max_time=60, replan_actions={"grab"})
    from llmtamp.settings import RunSettings

    engine = RunSettings(engine=EngineSettings()).replace({"engine.replan_actions": {"pick", "move"}}).engine
    assert engine.replan_actions == ("move", "pick")


def test_the_replay_evaluates_a_stream_step_on_its_own_inputs():
    problem = _problem([])
    s = solve(problem, algorithm="focused", max_time=60, stream_info={"motion": StreamInfo(defer_fn=defer_shared)},
              replan_actions={"pick"})
    wrong = list(s.plan)
    wrong[2] = StreamAction("motion", (11, 13), wrong[2].outputs)  # its trajectory ends elsewhere
    r = replay(problem, wrong, s.certificate)
    assert not r.valid and "step 3" in r.message


@pytest.mark.parametrize("algorithm", ["adaptive", "focused", "incremental", "bilevel"])
def test_exogenous_results_are_stream_steps_where_their_conditions_first_hold(algorithm):
    from llmtamp.examples import scan_exogenous

    problem = scan_exogenous.make_problem(2)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    grasps = [i for i, step in enumerate(s.plan) if isinstance(step, StreamAction)]
    assert len(grasps) == 2 and all(s.plan[i].name == "plan-grasp" for i in grasps)
    for i in grasps:  # right after the block's scan, before the action using the grasp
        assert s.plan[i - 1] == ("scan", (s.plan[i].inputs[0],))
    scan_exogenous.check_plan(problem, s.plan)
    assert len(s.actions) == len(s.plan) - 2
    off = solve(problem, algorithm=algorithm, max_time=60, exogenous_steps=False)
    assert off.solved and not any(isinstance(step, StreamAction) for step in off.plan)


EXO_DOMAIN = """
(define (domain observe)
  (:predicates (Conf ?q) (Pose ?p) (Kin ?q ?p) (Motion ?q1 ?t ?q2) (AtConf ?q) (Seen ?p) (Held ?p))
  (:action look :parameters (?p) :precondition (Pose ?p) :effect (Seen ?p))
  (:action move :parameters (?q1 ?t ?q2) :precondition (and (Motion ?q1 ?t ?q2) (AtConf ?q1))
    :effect (and (AtConf ?q2) (not (AtConf ?q1))))
  (:action grab :parameters (?p ?q) :precondition (and (Kin ?q ?p) (AtConf ?q)) :effect (Held ?p)))
"""
EXO_STREAMS = """
(define (stream observe)
  (:stream inv-kin :inputs (?p) :domain (and (Pose ?p) (Seen ?p)) :outputs (?q) :certified (and (Conf ?q) (Kin ?q ?p)))
  (:stream motion :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2)) :outputs (?t)
    :certified (Motion ?q1 ?t ?q2)))
"""


@pytest.mark.parametrize("algorithm", ["adaptive", "focused", "incremental"])
def test_an_exogenous_stream_feeds_another_streams_domain(algorithm):
    """PDDLStream's examples/advanced/exogenous: IK on a pose seen only after `look` feeds motion planning; the
    motion to that configuration is usable only where the pose was seen, and both are stream steps there."""
    problem = (EXO_DOMAIN, {}, EXO_STREAMS, {"inv-kin": lambda p: (p + 10,), "motion": lambda a, b: ((a, b),)},
               [("Conf", 0), ("AtConf", 0), ("Pose", 1)], ("Held", 1))
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    assert [getattr(step, "name", step[0]) for step in s.plan] == ["look", "inv-kin", "motion", "move", "grab"]
    assert s.plan[1] == StreamAction("inv-kin", (1,), (11,)) and s.plan[2] == StreamAction("motion", (0, 11), ((0, 11),))
    assert replay(problem, s.plan, s.certificate).valid


@pytest.mark.parametrize("algorithm", ["adaptive", "focused"])
def test_an_exogenous_result_makes_a_replan_step_without_replan_actions(algorithm):
    """PDDLStream lowers the replan step to where an exogenous result first applies: motion to the seen pose's
    configuration, which defer_shared lets wait, is then a stream step with an optimistic output, not called."""
    calls: list = []

    def motion(a, b):
        calls.append((a, b))
        return ((a, b),)

    problem = (EXO_DOMAIN, {}, EXO_STREAMS, {"inv-kin": lambda p: (p + 10,), "motion": motion},
               [("Conf", 0), ("AtConf", 0), ("Pose", 1)], ("Held", 1))
    s = solve(problem, algorithm=algorithm, max_time=60, stream_info={"motion": StreamInfo(defer_fn=defer_shared)})
    assert s.solved, s.reason
    assert s.plan[1] == StreamAction("inv-kin", (1,), (11,))
    step = s.plan[2]
    assert isinstance(step, StreamAction) and step.inputs == (0, 11) and step.outputs != ((0, 11),)
    assert (0, 11) not in calls and s.plan[3][1] == (0, step.outputs[0], 11)
    assert replay(problem, s.plan, s.certificate).valid
