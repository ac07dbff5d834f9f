"""A derived-predicate example: a message reaches a target through a chain of deployed relays.

Sites are sampled 2D positions; `test-in-range` certifies that two positions are close enough to talk. The
recursive derived predicate `Reaches` follows in-range hops through occupied sites, so the planner must
deploy relays at sampled sites that bridge the gap from the base to the target (each relay once).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import StreamInfo, from_gen_fn, from_test

DOMAIN = """
(define (domain relay-derived)
  (:requirements :strips :derived-predicates :negative-preconditions)
  (:predicates (Relay ?r) (Site ?s) (InRange ?s1 ?s2) (Idle ?r) (Occupied ?s) (Deployed ?r ?s)
               (Base ?s) (Target ?s) (Reaches ?s1 ?s2) (Connected))
  (:derived (Reaches ?a ?b)
    (or (InRange ?a ?b)
        (exists (?c) (and (InRange ?a ?c) (Occupied ?c) (Reaches ?c ?b)))))
  (:derived (Connected) (exists (?a ?b) (and (Base ?a) (Target ?b) (Reaches ?a ?b))))
  (:action deploy
    :parameters (?r ?s)
    :precondition (and (Relay ?r) (Site ?s) (Idle ?r) (not (Occupied ?s)))
    :effect (and (Deployed ?r ?s) (Occupied ?s) (not (Idle ?r)))))
"""

STREAMS = """
(define (stream relay-derived)
  (:stream sample-site
    :inputs (?r) :domain (Relay ?r)
    :outputs (?s) :certified (Site ?s))
  (:stream test-in-range
    :inputs (?s1 ?s2) :domain (and (Site ?s1) (Site ?s2))
    :certified (InRange ?s1 ?s2)))
"""

RANGE = 2.0
STREAM_INFO = {"test-in-range": StreamInfo(p_success=0.3)}


def make_problem(gap: float = 5.0, relays: int = 3, seed: int = 0) -> PDDLStreamProblem:
    """Base at (0, 0), target at (gap, 0); `relays` relays, each with its own sampler of sites in the corridor."""
    rng = np.random.default_rng(seed)
    base, target = (0.0, 0.0), (float(gap), 0.0)

    def sample_site(relay: str) -> Iterator[tuple[tuple[float, float]]]:
        while True:
            yield ((round(float(rng.uniform(0.0, gap)), 3), round(float(rng.uniform(-1.0, 1.0)), 3)),)

    init: list[tuple] = [("Site", base), ("Site", target), ("Base", base), ("Target", target)]
    for i in range(relays):
        init += [("Relay", f"r{i}"), ("Idle", f"r{i}")]
    stream_map = {"sample-site": from_gen_fn(sample_site),
                  "test-in-range": from_test(lambda a, b: a != b and math.dist(a, b) <= RANGE)}
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, ("Connected",))


def check_plan(problem: PDDLStreamProblem, plan: list[tuple[str, tuple]]) -> None:
    """Independent replay: each relay deployed once, on a free site, and the hops link base to target."""
    base = next(f[1] for f in problem.init if f[0] == "Base")
    target = next(f[1] for f in problem.init if f[0] == "Target")
    used, sites = set(), []
    for name, (relay, site) in plan:
        assert name == "deploy" and relay not in used and site not in sites, f"bad deploy {relay} {site}"
        used.add(relay)
        sites.append(site)
    frontier, seen = [base], {base}
    while frontier:
        here = frontier.pop()
        for nxt in sites + [target]:
            if nxt not in seen and math.dist(here, nxt) <= RANGE:
                seen.add(nxt)
                frontier.append(nxt)
    assert target in seen, f"the relays at {sites} do not connect {base} to {target}"
