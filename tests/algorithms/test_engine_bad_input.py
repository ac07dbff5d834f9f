"""Bad input gives a clear, classified error before the run, or a classified failure during it; never a crash."""

from __future__ import annotations

import dataclasses
import json

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.errors import ConfigError, LlmTampError, ParseError, ValidationError
from llmtamp.examples import blocksworld, pick_place_1d
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn

BASE = pick_place_1d.make_problem(2)


def _solve(problem, **kw):
    return solve(problem, max_time=30, stream_info=kw.pop("stream_info", pick_place_1d.STREAM_INFO), **kw)


@pytest.mark.parametrize(
    "changes, error, message",
    [
        ({"stream_map": {k: v for k, v in BASE.stream_map.items() if k != "inverse-kinematics"}}, ConfigError, "no callable for stream 'inverse-kinematics'"),
        ({"stream_map": {**BASE.stream_map, "sample-region": 3}}, ConfigError, "maps to int, not a callable"),
        ({"stream_map": {**BASE.stream_map, "distance": from_fn(lambda a, b: (1.0,))}}, ConfigError, "must map to a plain callable"),
        ({"stream_map": None}, ConfigError, "stream_map must be a dict"),
        ({"goal": ()}, ValidationError, "non-empty tuple formula"),
        ({"goal": "In b0 goal"}, ValidationError, "non-empty tuple formula"),
        ({"goal": ("not",)}, ValidationError, "'not' takes 1 argument"),
        ({"goal": ("exists", ["?p"])}, ValidationError, "'exists' takes 2 argument"),
        ({"goal": ("exists", "?p", ("AtPose", "b0", "?p"))}, ValidationError, "list of '?variables'"),
        ({"goal": ("forall", ["p"], ("AtPose", "b0", "p"))}, ValidationError, "must start with '?'"),
        ({"goal": ("In", "b0")}, ValidationError, "takes 2 arguments"),
        ({"goal": ("Inside", "b0", "goal")}, ValidationError, "undeclared predicate 'inside'"),
        ({"goal": ("and", ("In", "b0", "goal"), 5)}, ValidationError, "got 5"),
        ({"init": None}, ValidationError, "init must be a list"),
        ({"init": BASE.init + ["HandEmpty"]}, ValidationError, "must be a tuple"),
        ({"init": BASE.init + [()]}, ValidationError, "must be a tuple"),
        ({"init": BASE.init + [("AtPose", "b0")]}, ValidationError, "takes 2 arguments"),
        ({"init": BASE.init + [("Glued", "b0")]}, ValidationError, "undeclared predicate 'glued'"),
        ({"init": BASE.init + [("In", "b0", "goal")]}, ValidationError, "sets a derived predicate"),
        ({"init": BASE.init + [("=",)]}, ValidationError, "numeric init fact must be"),
        ({"init": BASE.init + [("=", "distance", 3.0)]}, ValidationError, "numeric init fact must be"),
        ({"init": BASE.init + [("=", ("Distance", 0.0, 0.0), "far")]}, ValidationError, "numeric init fact must be"),
        ({"init": BASE.init + [("=", ("Distance", 0.0), 1.0)]}, ValidationError, "takes 2 arguments"),
        ({"domain_pddl": "(define (domain x)"}, ParseError, "domain.pddl:1:"),
        ({"stream_pddl": "(define (stream x) (:stream))"}, ParseError, "stream.pddl:1:"),
    ],
)
def test_bad_problems_are_rejected_with_a_clear_error(changes, error, message):
    with pytest.raises(error) as info:
        _solve(dataclasses.replace(BASE, **changes))
    assert message in str(info.value)
    assert isinstance(info.value, LlmTampError)


def test_an_init_value_of_an_undeclared_function_is_ignored_with_a_warning(caplog):
    # PDDLStream programs do this (continuous_tamp/idtmp sets (Cost) that its domain never declares): nothing
    # can read the value, so it is left out, and the log says so
    s = _solve(dataclasses.replace(BASE, init=BASE.init + [("=", ("Speed", 0.0), 1.0)]))
    assert s.solved
    assert "functions no domain or stream file declares are ignored: speed" in caplog.text


def test_bad_options_are_config_errors():
    with pytest.raises(ConfigError, match="unknown algorithm 'astar'"):
        _solve(BASE, algorithm="astar")
    with pytest.raises(ConfigError, match="unknown streams: sample-grasp"):
        _solve(BASE, stream_info={"sample-grasp": StreamInfo()})
    with pytest.raises(ConfigError, match="stream_overrides names streams"):
        _solve(BASE, stream_overrides={"nope": from_fn(lambda: ())})


def _bw_with(**fns):
    p = blocksworld.make_problem(2)
    return dataclasses.replace(p, stream_map={**p.stream_map, **fns})


def _boom(*args):
    raise RuntimeError("sensor offline")


_RAISES = ({"find-spot": from_gen_fn(_boom)}, "RuntimeError: sensor offline")
_WRONG_ARITY = ({"find-spot": from_gen_fn(lambda b: iter([("s1", "extra")]))}, "expected a tuple of 1 values")
_NOT_A_TUPLE = ({"find-spot": from_gen_fn(lambda b: iter(["s1"]))}, "TypeError")
_TEST_RAISES = ({"test-stackable": _boom}, "RuntimeError: sensor offline")


# a raising generator on every algorithm; the other faults each on a different algorithm (keeps the suite short)
@pytest.mark.parametrize(
    "algorithm, fns, error",
    [(a, *_RAISES) for a in ALGORITHMS]
    + [("adaptive", *_WRONG_ARITY), ("bilevel", *_NOT_A_TUPLE), ("focused", *_TEST_RAISES), ("incremental", *_WRONG_ARITY)],
)
def test_failing_streams_are_classified_failures(algorithm, fns, error, tmp_path):
    log = tmp_path / "events.jsonl"
    s = solve(_bw_with(**fns), algorithm=algorithm, max_time=30, event_log=log)
    assert s.plan is None and s.reason == "gave_up"  # the finite space ends; the stream's failure is no crash
    assert s.stats["stream_errors"] >= 1
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert any(error in e.get("error", "") for e in events if e["event"] == "stream"), [e for e in events if e["event"] == "stream"]
    assert events[-1]["event"] == "end" and events[-1]["reason"] == "gave_up"


def test_a_stream_failing_once_does_not_stop_the_others():
    """IK raises on the first sampled pose; other sampled poses still work, so the run still solves."""
    initial = {f[2] for f in BASE.init if f[0] == "AtPose"}
    calls = []

    def ik(block, pose):
        if pose not in initial:
            calls.append(pose)
            if len(calls) == 1:
                raise ValueError("singular")
        return (pose,)

    p = dataclasses.replace(BASE, stream_map={**BASE.stream_map, "inverse-kinematics": from_fn(ik)})
    s = _solve(p, algorithm="incremental")
    assert s.solved and s.stats["stream_errors"] == 1


def test_a_negative_cost_function_fails_its_instance_not_the_run():
    """Moves whose cost is negative cannot be used; the run goes on and says why (PDDLStream's temporal case)."""
    initial = {f[2] for f in BASE.init if f[0] == "AtPose"}

    def distance(q1, q2):
        return -5.0 if q1 in initial and q2 in initial and q1 != q2 else 1.0 + abs(q2 - q1)

    p = dataclasses.replace(BASE, stream_map={**BASE.stream_map, "distance": distance})
    s = _solve(p, algorithm="adaptive")
    assert s.solved and s.stats["stream_errors"] >= 1
    assert "costs must be >= 0" in s.stats["first_errors"]["distance"]


@pytest.mark.parametrize("huge", [1e300, 10**400, 2**31])
def test_a_cost_no_task_can_hold_fails_its_instance_not_the_run(huge):
    """A cost over Fast Downward's integer range made solve() raise a PlanningError; now, like a negative one, it
    makes only its instance unusable."""
    initial = {f[2] for f in BASE.init if f[0] == "AtPose"}

    def distance(q1, q2):
        return huge if q1 in initial and q2 in initial and q1 != q2 else 1.0 + abs(q2 - q1)

    p = dataclasses.replace(BASE, stream_map={**BASE.stream_map, "distance": distance})
    s = _solve(p, algorithm="adaptive")
    assert s.solved and s.stats["stream_errors"] >= 1
    assert "costs must be at most" in s.stats["first_errors"]["distance"] or "OverflowError" in s.stats["first_errors"]["distance"]


def test_a_stream_that_never_succeeds_on_an_infinite_space_ends_by_timeout():
    p = dataclasses.replace(BASE, stream_map={**BASE.stream_map, "test-cfree": lambda *a: False})
    s = solve(p, algorithm="focused", max_time=2.0, stream_info=pick_place_1d.STREAM_INFO)
    assert s.plan is None and s.reason == "timeout"
