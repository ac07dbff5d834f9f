"""`pending_beyond` must see optimistic results at the complexity `active` gives them.

A problem of ours, a chain of three samplers: a spot, a configuration reaching it, a path to that
configuration. Each call of the spot sampler raises the level of its optimistic spot, and with it the level
of the configuration and path resting on it; the levels recorded when those results were created do not
rise. PDDLStream's continuous_tamp/dual showed the failure: after the real poses of one skeleton collided,
the optimistic task lacked the motion to a fresh pose (one level up), FD proved it unsolvable, and
`pending_beyond` (reading the creation-time levels) said nothing lay beyond: BILEVEL gave up.
"""

from __future__ import annotations

import itertools

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.algorithms.levels import active_set, pending_beyond
from llmtamp.algorithms.run_state import RunState
from llmtamp.planners.fast_downward import FastDownwardPlanner
from llmtamp.streams import from_fn, from_gen_fn

DOMAIN = """
(define (domain chain)
  (:requirements :strips)
  (:predicates (Spot ?s) (Reach ?s ?q) (Path ?q ?t) (Done))
  (:action go
    :parameters (?s ?q ?t)
    :precondition (and (Spot ?s) (Reach ?s ?q) (Path ?q ?t))
    :effect (Done)))
"""

STREAMS = """
(define (stream chain)
  (:stream sample-spot :outputs (?s) :certified (Spot ?s))
  (:stream reach :inputs (?s) :domain (Spot ?s) :outputs (?q) :certified (Reach ?s ?q))
  (:stream path :inputs (?s ?q) :domain (Reach ?s ?q) :outputs (?t) :certified (Path ?q ?t)))
"""


def _state() -> RunState:
    stream_map = {"sample-spot": from_gen_fn(lambda: ((n,) for n in itertools.count(1))),
                  "reach": from_fn(lambda s: (s * 10,)), "path": from_fn(lambda s, q: ((s, q),))}
    return RunState(PDDLStreamProblem(DOMAIN, STREAMS, stream_map, [], ("Done",)), planner=FastDownwardPlanner())


def test_pending_beyond_sees_levels_raised_by_calls():
    state = _state()
    try:
        for limit in range(4):
            state.facts.expand(limit)
        spot = state.facts.instance(state.task.streams["sample-spot"], ())
        opt_spot = spot.optimistic_results[0].outputs[0]
        assert any(f[0] == "path" for f in active_set(state.facts, 3).complexity)  # spot 1, reach 2, path 3
        state.facts.call(spot)  # the real spot 1; the optimistic spot now stands for the next one, a level up
        state.facts.expand(3)
        reach = state.facts.instance(state.task.streams["reach"], (opt_spot,))
        opt_conf = reach.optimistic_results[0].outputs[0]

        def paths_from(limit):
            return {f for f in active_set(state.facts, limit).complexity if f[0] == "path" and f[1] == opt_conf}

        # the path resting on the optimistic spot lies at 4 now: raising the limit changes the task
        assert not paths_from(3) and paths_from(4)
        assert pending_beyond(state.facts, 3)
    finally:
        state.planner.close()
