"""Optimistic facts beyond the complexity limit wait to be joined, as deep real samples do (run_state.expand);
a fact at the limit joins the streams with outputs (whose instances lie one level above it) only at the next.

A transfer stream whose domain is a Cartesian product (an amount, a wallet balance, a vault balance: no shared
variable) makes every new optimistic balance pair with every other fact; joining the ones past the limit at once
made PDDLStream's cashpoint example create ~10^5 instances per expansion and time out.
"""

from __future__ import annotations

import pytest

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.algorithms.run_state import RunState
from llmtamp.planners import FastDownwardPlanner
from llmtamp.streams import from_fn, from_gen_fn, from_test

DOMAIN = """
(define (domain transfer)
  (:requirements :strips)
  (:predicates (Amount ?a) (Wallet ?w) (Vault ?v) (Moved ?a ?w1 ?w2 ?v1 ?v2) (Holds ?w) (Stock ?k ?v)
               (Vaultname ?k) (Rich ?w) (Done))
  (:action withdraw
    :parameters (?k ?a ?w1 ?w2 ?v1 ?v2)
    :precondition (and (Vaultname ?k) (Moved ?a ?w1 ?w2 ?v1 ?v2) (Holds ?w1) (Stock ?k ?v1))
    :effect (and (Holds ?w2) (Stock ?k ?v2) (not (Holds ?w1)) (not (Stock ?k ?v1))))
  (:action finish
    :parameters (?w)
    :precondition (and (Holds ?w) (Rich ?w))
    :effect (Done)))
"""

STREAMS = """
(define (stream transfer)
  (:stream sample-amount
    :outputs (?a) :certified (Amount ?a))
  (:stream transfer
    :inputs (?a ?w1 ?v1) :domain (and (Amount ?a) (Wallet ?w1) (Vault ?v1))
    :outputs (?w2 ?v2) :certified (and (Wallet ?w2) (Vault ?v2) (Moved ?a ?w1 ?w2 ?v1 ?v2)))
  (:stream test-rich
    :inputs (?w) :domain (Wallet ?w) :certified (Rich ?w)))
"""


def make_problem() -> PDDLStreamProblem:
    """Two vaults of 30; the wallet holds 2 and must reach 50: two withdrawals of at least 24 each."""
    def amounts():
        for a in (10, 20, 25, 30):
            yield (a,)

    stream_map = {"sample-amount": from_gen_fn(amounts),
                  "transfer": from_fn(lambda a, w, v: (w + a, v - a) if v >= a else None),
                  "test-rich": from_test(lambda w: w >= 50)}
    init = [("Wallet", 2), ("Holds", 2), ("Vault", 30), ("Vaultname", "v1"), ("Vaultname", "v2"),
            ("Stock", "v1", 30), ("Stock", "v2", 30)]
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, ("Done",))


def test_expand_creates_no_instance_beyond_its_limit():
    state = RunState(make_problem(), planner=FastDownwardPlanner())
    try:
        for limit in range(4):
            state.facts.expand(limit)
            # an instance of a stream with outputs gives results one level above its domain facts
            deepest = max(i.creation_complexity + (1 if i.stream.outputs else 0)
                          for i in state.facts.instantiator.instances.values() if i.queued and i.stream.domain)
            assert deepest <= limit, f"expand({limit}) joined facts past its limit (results at {deepest})"
            assert state.facts.deferred  # the optimistic facts one level deeper wait for the next limit
    finally:
        state.planner.close()



@pytest.mark.parametrize("algorithm", ["adaptive", "bilevel"])
def test_transfer_problem_solves_with_few_instances(algorithm):
    """Before facts at the limit waited for the streams with outputs, expand(4) made >10^5 instances (timeout)."""
    from llmtamp.algorithms.adaptive import solve_adaptive
    from llmtamp.algorithms.bilevel import solve_bilevel

    state = RunState(make_problem(), planner=FastDownwardPlanner(), max_time=120)
    try:
        cand = (solve_adaptive if algorithm == "adaptive" else solve_bilevel)(state)
        assert cand is not None and len(cand.plan) == 4  # three withdrawals (10, 20, 20), then finish
        assert state.facts.instantiator.created < 2_000, state.facts.instantiator.created
    finally:
        state.planner.close()
