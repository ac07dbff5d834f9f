"""PDDLStream's optimistic levels over one run's fact store: which objects an uncalled instance offers, and the
refinement of a plan that rests on shared ones.

With `engine.optimistic_objects = pddlstream` an instance of a stream with outputs first offers objects shared by
all instances of its stream that agree on the inputs its `PartialInputs` selects (level 1: `#o<k>`, one per
output, PDDLStream's opt_index), and a plan resting on them refines the instances it used to objects of their own
(level 0); a custom `opt_gen_fn` gives values whose objects are interned by value. With `unique`, every instance
starts at level 0. The store (facts.py) adds the results this makes and joins their facts. Optimistic facts whose
every achiever is retired are retracted here too (`engine.retract_stale`), and joined again when one is live again.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Callable

from llmtamp.algorithms.clock import Deadline
from llmtamp.algorithms.instances import Fact, StreamInstance, StreamResult, substitute
from llmtamp.algorithms.objects import ObjectTable
from llmtamp.errors import RunEndingError
from llmtamp.streams.deadline import Overrun, call_user
from llmtamp.streams.definitions import StreamDef
from llmtamp.streams.info import PartialInputs

if TYPE_CHECKING:
    from llmtamp.algorithms.facts import FactStore


def offers(r: StreamResult) -> bool:
    """Whether optimistic result `r` is still offered: its instance is live and has not been refined since."""
    inst = r.instance
    return not (inst.disabled or inst.enumerated) and any(x is r for x in inst.optimistic_results)


def named_by(args: Sequence[str], inputs: Sequence[tuple[str, ...]]) -> list[int]:
    """Which of a shared object's instances (by their inputs) an action using it stands for: those whose inputs
    the action names all (a rover's configuration for its target), else those sharing an input with it (a
    placement's surface is named by the goal, not by the place action). Only the engine's stream plan knows
    exactly; this is what an LLM answer's reader can tell from the action alone."""
    named = set(args)
    every = [i for i, ins in enumerate(inputs) if set(ins) <= named]
    return every or [i for i, ins in enumerate(inputs) if set(ins) & named]


class OptimisticLevels:
    """The levels of one store's instances (`inst.opt_level`, set on first use) and the results they offer."""

    def __init__(self, store: FactStore) -> None:
        self.store = store

    def _opt_gen(self, stream: StreamDef) -> PartialInputs | Callable[..., Any]:
        info = self.store.task.info.get(stream.name)
        return info.opt_gen_fn if info is not None and info.opt_gen_fn is not None else PartialInputs()

    def level(self, inst: StreamInstance) -> int:
        """The instance's optimistic level: 1 while it offers shared objects, 0 once it offers its own."""
        if inst.opt_level is None:
            s = inst.stream
            gen = self._opt_gen(s)
            shared = self.store.shared_objects and s.outputs and not s.fluents and not self.store.is_negated(s) \
                and not (isinstance(gen, PartialInputs) and gen.unique)
            inst.opt_level = 1 if shared else 0
        return inst.opt_level

    def offer(self, inst: StreamInstance) -> list[StreamResult]:
        """Make `inst`'s optimistic results at its level (they replace those of an earlier level) and add them."""
        store = self.store
        s = inst.stream
        level = self.level(inst)
        gen = self._opt_gen(s)
        if isinstance(gen, PartialInputs):
            if level == 0:
                tuples = [tuple(store.table.new_optimistic(s.name, p) for p in s.outputs)]
            else:
                by_param = dict(zip(s.inputs, inst.inputs))
                selected = tuple((p, by_param[p]) for p in gen.inputs)
                tuples = [tuple(store.table.shared_optimistic(("partial", s.name, selected, p), s.name, p)
                                for p in s.outputs)]
        else:
            values = self._custom_optimistic(inst, gen)
            if level == 0:
                tuples = [tuple(store.table.new_optimistic(s.name, p, v, has_value=True) for v, p in zip(t, s.outputs))
                          for t in values]
            else:  # interned by value, as PDDLStream's OptimisticObject.from_opt
                tuples = list(dict.fromkeys(
                    tuple(store.table.shared_optimistic(("value", ObjectTable.key_of(v)), s.name, p, v, has_value=True)
                          for v, p in zip(t, s.outputs)) for t in values))
        c = max((store.complexity_of(f) for f in inst.domain_facts()), default=0) + 1
        results = [StreamResult(inst, outs, True, opt_level=level) for outs in tuples]
        inst.optimistic_results = results
        for r in results:
            for o in r.outputs:
                store.opt_origin.setdefault(o, r)
            store.add_optimistic(r, c)
        return results

    def _custom_optimistic(self, inst: StreamInstance, gen: Callable[..., Any]) -> list[tuple]:
        """The output tuples a custom opt_gen_fn gives for `inst`'s input values (it yields lists of tuples); a
        failing one offers nothing, reported as a stream error."""
        s = inst.stream
        values = [self.store.table.value(n) for n in inst.inputs]
        try:
            batches = call_user(lambda: [list(b) for b in gen(*values)])
        except Overrun:
            raise Deadline() from None
        except RunEndingError:
            raise
        except Exception as exc:
            self.store.stream_error(s.name, inst.inputs, f"opt_gen_fn: {type(exc).__name__}: {exc}")
            return []
        out = []
        for tup in (t for b in batches for t in b):
            if not isinstance(tup, (tuple, list)) or len(tup) != len(s.outputs):
                self.store.stream_error(s.name, inst.inputs,
                                        f"opt_gen_fn gave {tup!r}; expected a tuple of {len(s.outputs)} values")
                continue
            out.append(tuple(tup))
        return out

    def refine(self, steps: Sequence[Any], limit: float) -> bool:
        """Refine a stream plan that rests on shared objects (PDDLStream's optimistic_stream_evaluation); returns
        whether it did, and then the caller plans again.

        Walking the plan in order, each step's instance, and those it stands for once the shared objects of
        earlier steps are bound to the objects their refined instances now offer, drops one level (if its domain
        holds on the real facts within `limit` and the facts offered so far in this walk) and offers its own
        objects. Only a plan whose objects are all an instance's own is bound.
        """
        store = self.store
        if not any(store.table.is_shared(o) for st in steps for o in st.outputs):
            return False
        bindings: dict[str, list[str]] = {}
        offered: set[Fact] = set()
        changed = 0
        for st in steps:
            s = st.stream
            if st.planned or st.fluent_facts or store.is_negated(s) or s.kind == "function":
                continue
            for combo in itertools.product(*[bindings.get(a, [a]) for a in st.inputs]):
                mapping = dict(zip(s.inputs, combo))
                domain = substitute(s.domain, mapping)
                if not all(f in offered or store.evaluations.get(f, math.inf) <= limit for f in domain):
                    continue
                if s.kind == "rule":  # holds once its domain does
                    offered.update(substitute(s.certified, mapping))
                    continue
                inst = store.instantiator.get(s, combo)
                if inst.disabled or inst.enumerated:
                    continue
                if self.level(inst) > 0:
                    inst.opt_level = self.level(inst) - 1
                    changed += 1
                results = inst.optimistic_results
                if not results or results[0].opt_level != inst.opt_level:
                    results = self.offer(inst)
                for r in results:
                    offered.update(r.certified())
                    for opt, obj in zip(st.outputs, r.outputs):
                        bindings.setdefault(opt, []).append(obj)
        store.stats.refinements += 1
        store.events.emit("refine", steps=len(steps), instances=changed)
        return changed > 0

    # ---- retraction (engine.retract_stale) ----------------------------------------------------------------------
    def _stale(self, r: StreamResult) -> bool:
        return not offers(r) or any(f in self.store.retracted for f in r.instance.domain_facts())

    def retract_from(self, r: StreamResult, real: set[Fact]) -> None:
        """`r`'s instance was just disabled or enumerated: retract its optimistic facts and all that rest on them
        before its new real facts (`real`, kept) join: a real sample must not pair with the optimistic facts it
        replaces."""
        store = self.store
        work = [r]
        while work:
            x = work.pop()
            for f in x.certified():
                if f in store.evaluations or f in store.retracted or f in real:
                    continue
                if any(a is not x and not self._stale(a) for a in store.opt_achievers.get(f, ())):
                    continue
                store.retracted[f] = None
                store.instantiator.retract(f)
                work.extend(store.opt_dependents.get(f, ()))

    def reconcile_stale(self) -> None:
        """Bring `retracted` up to date with every instance's flags (set anywhere: algorithms re-enable and
        disable instances directly): retract the stale facts, join again the facts live again.

        PDDLStream rebuilds its optimistic layer every iteration from the live instances; this keeps the real
        joins incremental and changes only the optimistic facts whose liveness changed."""
        store = self.store
        live: set[Fact] = set()
        todo = [r for r in store.opt_results if offers(r)]
        while todo:  # results in creation order: one pass unless a fact has a later live achiever
            rest = []
            for r in todo:
                if all(f in store.evaluations or f in live for f in r.domain_facts()):
                    live.update(f for f in r.certified() if f not in store.evaluations)
                else:
                    rest.append(r)
            if len(rest) == len(todo):
                break
            todo = rest
        for f in list(store.retracted):
            if f in live:
                store.retracted.pop(f, None)
                store.join(f)
        for f in store.opt_achievers:
            if f not in live and f not in store.evaluations and f not in store.retracted:
                store.retracted[f] = None
                store.instantiator.retract(f)
