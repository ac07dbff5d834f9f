"""Stream effort, as PDDLStream defines it: what relying on an optimistic stream result is expected to cost.

A stream's effort is its `StreamInfo(effort=...)`, or else, from its success probability p and overhead
(seconds per call), the expected cost of calls until one succeeds plus a replanning cost for each failure:
`overhead / p + (1 - p) * SEARCH_OVERHEAD / p`. p = 0 gives an infinite effort. With `unit_efforts`, every
finite effort is 1. A fact's effort is the least, over its optimistic achievers, of the achiever's effort
plus the efforts of its domain facts (real facts: 0); achievers at `max_effort` or above are dropped
(`least_effort`). With an `effort_weight`, a ground action of the optimistic task costs, beyond its own
cost, the weight times the summed effort of the distinct optimistic results its static preconditions rest
on (`ActionEffort`), so the planner prefers plans that need fewer and likelier samples.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Iterable

from llmtamp.algorithms.instances import Fact, StreamResult
from llmtamp.pddl.model import Atom, Domain, Formula
from llmtamp.pddl.walk import conjuncts
from llmtamp.streams.info import StreamInfo

SEARCH_OVERHEAD = 100.0  # PDDLStream's replanning cost of one failed call, in effort units


def stream_effort(info: StreamInfo | None, unit_efforts: bool = False) -> float:
    """The effort of one optimistic result of a stream with this info (module docstring)."""
    info = info or StreamInfo()
    if info.effort is not None:
        effort = info.effort
    elif info.p_success == 0:
        effort = math.inf
    else:
        p = info.p_success
        effort = info.overhead / p + (1.0 - p) * SEARCH_OVERHEAD / p
    return 1.0 if unit_efforts and effort < math.inf else effort


def least_effort(real: Iterable[Fact], results: list[StreamResult], effort_of: Callable[[StreamResult], float],
                 max_effort: float = math.inf) -> tuple[dict[Fact, float], dict[Fact, StreamResult]]:
    """Each reachable fact's least effort and its achiever (a generalized Dijkstra over the results' AND/OR
    graph: a result is applied once all its domain facts are reached). A result whose total effort is at
    least `max_effort` achieves nothing. Real facts have effort 0 and no achiever."""
    effort: dict[Fact, float] = {f: 0.0 for f in real}
    achiever: dict[Fact, StreamResult] = {}
    waiting: dict[Fact, list[int]] = {}
    missing: list[int] = []
    domains: list[list[Fact]] = []
    heap: list[tuple[float, int, Fact]] = []
    tie = itertools.count()

    def apply(i: int) -> None:
        r = results[i]
        total = effort_of(r) + sum(effort[d] for d in domains[i])
        if not total < max_effort:
            return
        for f in r.certified():
            if total < effort.get(f, math.inf):
                effort[f] = total
                achiever[f] = r
                heapq.heappush(heap, (total, next(tie), f))

    for i, r in enumerate(results):
        domain = list(dict.fromkeys(r.domain_facts()))
        domains.append(domain)
        missing.append(len(domain))
        for d in domain:
            waiting.setdefault(d, []).append(i)
    for f in list(effort):
        heapq.heappush(heap, (0.0, next(tie), f))
    for i in range(len(results)):
        if not missing[i]:
            apply(i)
    done: set[Fact] = set()
    while heap:
        e, _, f = heapq.heappop(heap)
        if f in done or e > effort[f]:
            continue
        done.add(f)
        for i in waiting.get(f, ()):
            missing[i] -= 1
            if not missing[i]:
                apply(i)
    return effort, achiever


def positive_atoms(f: Formula) -> list[Atom]:
    """The atoms a precondition requires outright (those in its top-level conjunction)."""
    return [p for p in conjuncts(f) if isinstance(p, Atom) and p.pred != "="]


class ActionEffort:
    """`effort(name, args)`: the weighted effort a ground action of the optimistic task is charged (module
    docstring), in the task's cost units. Supports are followed through `achiever` (a fact without one is real)."""

    def __init__(self, domain: Domain, achiever: dict[Fact, StreamResult],
                 effort_of: Callable[[StreamResult], float], weight: float):
        self.achiever = achiever
        self.effort_of = effort_of
        self.weight = weight
        self.atoms = {a.name: ([p.name for p in a.params], positive_atoms(a.precondition)) for a in domain.actions}
        self._support: dict[Fact, frozenset[int]] = {}
        self._results: dict[int, StreamResult] = {}

    def support(self, fact: Fact) -> frozenset[int]:
        """The optimistic results (by id) `fact` rests on, itself and its ancestors."""
        known = self._support.get(fact)
        if known is not None:
            return known
        r = self.achiever.get(fact)
        out: frozenset[int] = frozenset()
        if r is not None:
            self._results[id(r)] = r
            out = frozenset({id(r)}).union(*(self.support(d) for d in r.domain_facts()))
        self._support[fact] = out
        return out

    def __call__(self, name: str, args: tuple[str, ...]) -> float:
        entry = self.atoms.get(name.lower())
        if entry is None or not self.weight:
            return 0.0
        params, atoms = entry
        binding = dict(zip(params, args))
        used: set[int] = set()
        for a in atoms:
            used |= self.support((a.pred,) + tuple(binding.get(t, t) for t in a.args))
        return self.weight * sum(self.effort_of(self._results[i]) for i in used)


__all__ = ["SEARCH_OVERHEAD", "ActionEffort", "least_effort", "positive_atoms", "stream_effort"]
