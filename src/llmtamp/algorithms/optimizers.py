"""PDDLStream's `:optimizer`: the components a plan uses, combined into one call of the optimizer's procedure.

An `(:optimizer NAME ...)` block is read as component streams (streams/parser.py): each `:variables` entry a
stream whose outputs are optimistic until solved, each `:constraint` a test that certifies its fact
optimistically. The planner combines them freely. When the focused family binds a stream plan,
`combine_optimizers` replaces the components of one optimizer by one step per connected cluster (PDDLStream's
combine_optimizers, recover_optimizers.py): a stream of its own (`NAME#k`) whose inputs are the values the
cluster rests on, whose outputs are its variables, and whose one call is the procedure

    procedure(outputs, facts, hint) -> OptimizerOutput(assignments, facts, infeasible) | [tuple, ...] | iterator

`outputs` are the cluster's variables as `?o0, ?o1, ...`, `facts` its certified facts over those and over the
input values, then `('minimize', (FUNCTION, args...))` for each term of an `:objective` function the plan's
costs use on them. An assignment (one tuple, in `outputs` order) certifies all of `facts`; extra `facts` hold as
a wild stream's do. Without an assignment the cluster failed, and for each `infeasible` set of indices into
`facts` (default: all of them) the planner may no longer use those facts together: as PDDLStream's
`unsatisfiable` axiom, but over the plan's actions instead of stream actions (`block_together`). Each action
that uses a fact of such a predicate in its precondition records it (`used--P`); a derived `blocked--k` holds once
every fact of the set is recorded (the set's names come from a record fact `blocked--k--of` of the task's init),
and the goal gains `(not (blocked--k))`. A set none of whose facts an action
precondition names directly disables the component instance that certifies its last fact instead.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from llmtamp.algorithms.stream_plan import Step
from llmtamp.errors import ConfigError
from llmtamp.pddl.model import (
    AddEffect, And, AndEffect, Atom, Axiom, Exists, Formula, FuncTerm, Increase, Not, Param, PredicateDef,
)
from llmtamp.pddl.walk import effect_leaves
from llmtamp.streams.adapters import StreamFn
from llmtamp.streams.definitions import OptimizerDef, StreamDef
from llmtamp.streams.procedures import MINIMIZE, answers, batch, ground

if TYPE_CHECKING:
    from llmtamp.algorithms.facts import FactStore
    from llmtamp.algorithms.run_state import RunState

class Cluster:
    """One combined call: its stream (`NAME#k`), the facts it hands the procedure (over `?i`/`?o` parameters),
    and which component instance certifies each fact (to disable on infeasibility)."""

    def __init__(self, store: FactStore, optimizer: OptimizerDef, index: int, inputs: tuple[str, ...],
                 outputs: tuple[str, ...], facts: list[tuple], n_certified: int, domain: tuple[Atom, ...],
                 certifiers: list[int], components: list[tuple[StreamDef, tuple[str, ...]]], plan_facts: list[tuple]):
        self.store = store
        self.optimizer = optimizer
        self.facts = facts
        self.certifiers = certifiers  # per certified fact, the index of the component certifying it
        self.plan_facts = plan_facts  # the facts over the plan's names (optimistic ones for the outputs)
        self.components = components  # (component stream, its inputs in the plan: optimistic names)
        certified = tuple(Atom(f[0], tuple(f[1:])) for f in facts[:n_certified])
        self.stream = StreamDef(f"{optimizer.name}#{index}", "stream" if outputs else "test", inputs, domain,
                                outputs, certified)
        store.cluster_fns[self.stream.name] = StreamFn(self.make, "optimizer", store.task.procedures[optimizer.name])

    def make(self, *input_values: Any, **kw: Any) -> Iterator[Any]:
        values = dict(zip(self.stream.inputs, input_values))
        procedure = self.store.task.procedures[self.optimizer.name]
        arity = len(self.stream.outputs)
        gave = False
        for outcome, last in answers(procedure, list(self.stream.outputs), ground(self.facts, values), {}):
            out = batch(outcome, arity, last)
            if out:
                gave = True
            elif not gave:
                self.block(outcome.infeasible or [frozenset(range(len(self.facts)))])
            yield out

    def block(self, infeasible: list[frozenset[int]]) -> None:
        """Keep the planner from using each infeasible set of facts together again (see the module docstring)."""
        for subset in infeasible:
            facts = [self.plan_facts[i] for i in sorted(subset) if 0 <= i < len(self.plan_facts)]
            if not facts:
                continue
            blocked = block_together(self.store, facts)
            if blocked:
                self.store.events.emit("optimizer_infeasible", optimizer=self.optimizer.name,
                                       cluster=self.stream.name, blocked=[list(f) for f in blocked])
                continue
            owner = self.certifiers[max(i for i in subset if 0 <= i < len(self.plan_facts))]
            stream, inputs = self.components[owner]
            inst = self.store.instance(stream, inputs)
            if not inst.disabled:
                inst.disabled = True
                self.store.events.emit("optimizer_infeasible", optimizer=self.optimizer.name, cluster=self.stream.name,
                                       disabled=f"{stream.name}({' '.join(inputs)})")


USED_PREFIX = "used--"
BLOCKED_PREFIX = "blocked--"


def block_together(store: FactStore, facts: list[tuple]) -> list[tuple]:
    """Forbid plans whose actions use all of `facts` (over the plan's names) in their preconditions; returns the
    facts blocked. Facts of predicates that no action precondition names as a conjunct are left out of the set (it
    blocks more plans, this one too); with none left nothing is added (an empty list)."""
    domain = store.domain
    used_preds = {a.pred for act in domain.actions for a in _conjuncts(act.precondition)}
    facts = [f for f in facts if f[0] in used_preds]
    if not facts:
        return []
    new_preds = sorted({f[0] for f in facts} - {p.name[len(USED_PREFIX):] for p in domain.predicates
                                                if p.name.startswith(USED_PREFIX)})
    actions = list(domain.actions)
    predicates = list(domain.predicates)
    if new_preds:
        for i, act in enumerate(actions):
            records = tuple(AddEffect(Atom(USED_PREFIX + a.pred, a.args)) for a in _conjuncts(act.precondition)
                            if a.pred in new_preds)
            if records:
                actions[i] = dataclasses.replace(act, effect=AndEffect((act.effect,) + records))
        arity = {p.name: len(p.params) for p in domain.predicates}
        for pred in new_preds:
            predicates.append(PredicateDef(USED_PREFIX + pred, tuple(Param(f"?x{j}") for j in range(arity[pred]))))
    # the names enter through a record fact of the task's init (a domain's axiom may name constants only)
    name = f"{BLOCKED_PREFIX}{len(store.goal_guards)}"
    names = list(dict.fromkeys(a for f in facts for a in f[1:]))
    var = {n: f"?v{j}" for j, n in enumerate(names)}
    params = tuple(Param(var[n]) for n in names)
    record = Atom(name + "--of", tuple(var[n] for n in names))
    body: Formula = And((record,) + tuple(Atom(USED_PREFIX + f[0], tuple(var[a] for a in f[1:])) for f in facts))
    predicates += [PredicateDef(name, ()), PredicateDef(record.pred, params)]
    store.set_domain(dataclasses.replace(domain, actions=tuple(actions), predicates=tuple(predicates),
                                         axioms=domain.axioms + (Axiom(name, (), Exists(params, body) if params else body),)))
    store.constraint_facts.add((record.pred,) + tuple(names))
    store.goal_guards.append(Not(Atom(name, ())))
    return facts


def _conjuncts(formula: Formula) -> list[Atom]:
    """The atoms of a precondition's top-level conjunction."""
    if isinstance(formula, Atom):
        return [formula]
    if isinstance(formula, And):
        return [a for part in formula.parts for a in _conjuncts(part)]
    return []


def combine_optimizers(state: RunState, steps: list[Step], action_plan: list[tuple[str, tuple[str, ...]]]) -> list[Step]:
    """`steps` with the components of each optimizer replaced by one step per connected cluster (components
    joined by the optimistic objects they share; a term of an objective function in the plan's costs goes to each
    cluster whose variables it names). A cluster step sits where its last component was; when a cluster would depend on its
    own outputs through another stream, the steps are left as they are (each component is then called alone)."""

    task = state.task
    groups: dict[str, list[int]] = {}
    for i, st in enumerate(steps):
        if st.stream.optimizer is not None and not st.planned:
            groups.setdefault(st.stream.optimizer, []).append(i)
    if not groups:
        return steps
    terms = _cost_terms(state, action_plan)
    replaced: dict[int, Step | None] = {}
    for name, members in groups.items():
        optimizer = task.optimizers[name]
        produced = {o for i in members for o in steps[i].outputs}
        for ks in _connected([steps[i] for i in members], produced):
            idx = [members[k] for k in ks]
            cluster = _cluster(state, optimizer, [steps[i] for i in idx], terms)
            for i in idx[:-1]:
                replaced[i] = None
            replaced[idx[-1]] = cluster
    combined: list[Step] = []
    for i, st in enumerate(steps):
        new = replaced[i] if i in replaced else st
        if new is not None:
            combined.append(new)
    if _cyclic(combined):
        state.events.emit("optimizer_cycle", steps=[repr(s) for s in combined])
        return steps
    return combined


def is_cluster(state: RunState, step: Step) -> bool:
    """Whether `step` is a combined optimizer call (its stream one of this run's clusters)."""
    return step.stream.name in state.facts.cluster_fns


def _connected(members: list[Step], produced: set[str]) -> list[list[int]]:
    """The members joined by the variables (`produced`) they share, each part in plan order."""
    parent = list(range(len(members)))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    owner: dict[str, int] = {}
    for k, st in enumerate(members):
        for a in st.inputs + st.outputs:
            if a in produced:
                if a in owner:
                    parent[find(k)] = find(owner[a])
                else:
                    owner[a] = k
    parts: dict[int, list[int]] = {}
    for k in range(len(members)):
        parts.setdefault(find(k), []).append(k)
    return list(parts.values())


def _cost_terms(state: RunState, action_plan: list[tuple[str, tuple[str, ...]]]) -> list[tuple]:
    """The function terms the plan's action costs use, over the plan's names."""
    out: list[tuple] = []
    for name, args in action_plan:
        action = state.facts.domain.action(name)
        if action is None:
            continue
        binding = dict(zip((p.name for p in action.params), args))
        for leaf, _, params in effect_leaves(action.effect):
            if isinstance(leaf, Increase) and isinstance(leaf.value, FuncTerm) and not params:
                term = (leaf.value.name,) + tuple(binding.get(a, a) for a in leaf.value.args)
                if term not in out:
                    out.append(term)
    return out


def _cluster(state: RunState, optimizer: OptimizerDef, members: list[Step], terms: list[tuple]) -> Step:
    store = state.facts
    outputs = [o for st in members for o in st.outputs]
    param: dict[str, str] = {o: f"?o{k}" for k, o in enumerate(outputs)}
    inputs: list[str] = []

    def name_of(a: str) -> str:
        if a not in param:
            param[a] = f"?i{len(inputs)}"
            inputs.append(a)
        return param[a]

    facts: list[tuple] = []
    plan_facts: list[tuple] = []
    certifiers: list[int] = []
    domain: list[tuple] = []
    certified_here: set[tuple] = set()
    for c, st in enumerate(members):
        for f in st.certified():
            certified_here.add(f)
            g = (f[0],) + tuple(name_of(a) for a in f[1:])
            if g not in facts:
                facts.append(g)
                plan_facts.append(f)
                certifiers.append(c)
        domain += st.domain_facts()
    n_certified = len(facts)
    mine = set(outputs)
    for term in terms:
        if term[0] in optimizer.objectives and mine & set(term[1:]):
            facts.append((MINIMIZE, (term[0],) + tuple(name_of(a) for a in term[1:])))
    outside = []
    for f in domain:  # the facts the cluster rests on: its components' domains, less what the cluster certifies
        if f not in certified_here and not (set(f[1:]) & mine):
            atom = Atom(f[0], tuple(name_of(a) for a in f[1:]))
            if atom not in outside:
                outside.append(atom)
    key = (optimizer.name, tuple((st.stream.name, st.inputs, st.outputs) for st in members), tuple(facts[n_certified:]))
    cluster = store.clusters.get(key)
    if cluster is None:
        cluster = Cluster(store, optimizer, len(store.clusters), tuple(param[a] for a in inputs),
                          tuple(param[o] for o in outputs), facts, n_certified, tuple(outside), certifiers,
                          [(st.stream, st.inputs) for st in members], plan_facts)
        store.clusters[key] = cluster
    else:  # the same cluster planned again: if it failed on these inputs, block it again
        inst = store.instantiator.instances.get((cluster.stream.name, tuple(inputs)))
        if inst is not None and inst.enumerated and not inst.all_results():
            cluster.block([frozenset(range(len(facts)))])
    return Step(cluster.stream, tuple(inputs), tuple(outputs))


def _cyclic(steps: list[Step]) -> bool:
    produced_by = {o: i for i, s in enumerate(steps) for o in s.outputs}
    preds = [{produced_by[a] for a in s.needs if a in produced_by} for s in steps]
    done: set[int] = set()
    while len(done) < len(steps):
        ready = [i for i in range(len(steps)) if i not in done and preds[i] <= done]
        if not ready:
            return True
        done.update(ready)
    return False


def refuse_optimizers(task: Any, algorithm: str) -> None:
    """INCREMENTAL evaluates every stream on real values, one instance at a time; PDDLStream's incremental has
    no combining step (its component streams hand the OptimizerOutput on as if it were an output list and
    fail), so a program with an :optimizer is refused by name rather than solved differently."""
    if task.optimizers:
        names = ", ".join(sorted(task.optimizers))
        raise ConfigError(f"{algorithm} does not run optimizers (:optimizer {names}); use adaptive or focused, which "
                          "combine a plan's optimizer components into one call")

