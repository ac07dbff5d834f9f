"""The optimistic task of a complexity limit: which facts it holds, at which level, and who achieves them.

Read from the fact store (facts.py) at each planning iteration; nothing here changes the store.
"""

from __future__ import annotations

import dataclasses
import math

from llmtamp.algorithms.effort import least_effort
from llmtamp.algorithms.facts import FactStore
from llmtamp.algorithms.instances import Fact, StreamResult
from llmtamp.algorithms.optimistic import offers


@dataclasses.dataclass
class ActiveSet:
    """The facts the next optimistic task may use, with their complexity and optimistic achiever."""

    limit: float
    complexity: dict[Fact, int]
    achiever: dict[Fact, StreamResult]
    effort: dict[Fact, float] | None = None  # least effort of each fact, when efforts are on (effort.py)


def active_set(facts: FactStore, limit: float) -> ActiveSet:
    comp, achiever, levels = _levels(facts, limit)
    if not facts.uses_effort:
        return ActiveSet(limit, comp, achiever)
    real = [f for f in comp if f not in achiever]
    effort, achiever = least_effort(real, [r for r, _ in levels], facts.result_effort, facts.max_effort)
    return ActiveSet(limit, {f: c for f, c in comp.items() if f in effort}, achiever, effort)


def _levels(facts: FactStore, limit: float) -> tuple[dict[Fact, int], dict[Fact, StreamResult], list[tuple[StreamResult, int]]]:
    """The facts within `limit` at their complexity, the optimistic result first achieving each, and every
    usable optimistic result within the limit with its complexity. A result's complexity is computed now:
    each call of its instance raises it, and with it that of every result resting on its facts."""
    comp = {f: c for f, c in facts.evaluations.items() if c <= limit}
    achiever: dict[Fact, StreamResult] = {}
    levels: list[tuple[StreamResult, int]] = []
    for r in facts.opt_results:
        if not offers(r):
            continue
        inst = r.instance
        dc = 0
        ok = True
        for f in inst.domain_facts():
            c = comp.get(f)
            if c is None:
                ok = False
                break
            if c > dc:
                dc = c
        if not ok:
            continue
        c = dc + (0 if inst.stream.is_test else inst.num_calls + 1)
        if c > limit:
            continue
        levels.append((r, c))
        for f in r.certified():
            if f not in comp:
                comp[f] = c
                achiever[f] = r
    return comp, achiever, levels


def instance_levels(facts: FactStore) -> dict[int, int]:
    """Each usable optimistic result's instance (by id) -> the level `active_set` gives its result now."""
    return {id(r.instance): c for r, c in _levels(facts, math.inf)[2]}


def pending_beyond(facts: FactStore, limit: float) -> bool:
    """Whether raising the complexity limit could still change the optimistic task. Changes nothing: the
    parts of facts `FactStore._join` deferred (their streams with outputs) count only if joining them would
    complete an instance, so a fact no such stream can use does not keep a run from giving up."""
    if facts.instantiator.min_pending < math.inf:
        return True
    parts = []
    for _, _, fact in facts.deferred:
        if fact in facts.retracted or not (fact in facts.evaluations or fact in facts.opt_complexity):
            continue  # dead, or rejoined by optimistic.reconcile_stale itself when live again
        joined = facts.instantiator.facts.get(fact)
        if joined is None:
            return True  # a whole fact beyond the join limit
        if joined is False:
            parts.append(fact)
    if parts and facts.instantiator.would_complete(parts):
        return True
    if any(c > limit for c in facts.evaluations.values()):
        return True
    # at the complexities active_set() gives them: the instantiation-time ones (complexity_of) miss the rise
    # from calls made since, so a task short of a result one level up looked final and the run gave up
    return any(c > limit for c in instance_levels(facts).values())


__all__ = ["ActiveSet", "active_set", "instance_levels", "pending_beyond"]
