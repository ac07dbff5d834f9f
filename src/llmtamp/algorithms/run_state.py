"""Everything one solver run owns: parsed problem, object table, real and optimistic facts, instances, stats.

The algorithms (adaptive, bilevel, focused, incremental) drive this state; none of it is global, so runs can
execute in parallel in one process or many.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import logging
import math
import numbers
import time
from typing import Any

from llmtamp.algorithms.compile import compile_negated, failed_predicate, find_negated_tests
from llmtamp.algorithms.effort import ActionEffort, least_effort, stream_effort
from llmtamp.algorithms.exogenous import compile_exogenous
from llmtamp.algorithms.instances import Fact, Instantiator, StreamInstance, StreamResult
from llmtamp.algorithms.objects import ObjectTable
from llmtamp.algorithms.instrumentation import EventLog, Stats
from llmtamp.errors import ConfigError, RunEndingError, ValidationError, did_you_mean
from llmtamp.pddl.model import (
    AndEffect,
    And,
    Atom,
    Axiom,
    PredicateDef,
    Domain,
    Exists,
    Forall,
    ForallEffect,
    Formula,
    FuncTerm,
    Imply,
    Increase,
    Not,
    NumericFact,
    Or,
    Param,
    Problem,
    When,
    AddEffect,
    DelEffect,
    map_increases,
)
from llmtamp.pddl.parser import parse_domain
from llmtamp.pddl.walk import effect_leaves
from llmtamp.pddl.validate import ValidationResult, validate_plan
from llmtamp.planners.base import PlanResult, TaskPlanner
from llmtamp.streams.adapters import LastBatch, StreamFn, WildOutput, from_callable
from llmtamp.streams.definitions import StreamDef
from llmtamp.streams.info import StreamInfo
from llmtamp.streams.parser import parse_stream_files

log = logging.getLogger(__name__)
TOTAL_COST = FuncTerm("total-cost", ())


def _refuse_types(domain: Domain) -> None:
    """A PDDLStream problem's objects have no types, so a typed parameter could never be bound: say so."""
    typed = sorted({p.type for a in domain.actions for p in a.params if p.type != "object"}
                   | {p.type for ax in domain.axioms for p in ax.params if p.type != "object"})
    if typed:
        raise ValidationError(f"domain.pddl uses typed parameters ({', '.join(typed)}); the objects of a PDDLStream "
                              "problem are untyped: use unary predicates such as (Rover ?r) instead")


class Deadline(Exception):
    """Raised inside the run when its time is up."""


def _effect_atoms(e, adds: set[str], dels: set[str], costs: list) -> None:
    if isinstance(e, AddEffect):
        adds.add(e.atom.pred)
    elif isinstance(e, DelEffect):
        dels.add(e.atom.pred)
    elif isinstance(e, AndEffect):
        for p in e.parts:
            _effect_atoms(p, adds, dels, costs)
    elif isinstance(e, (When, ForallEffect)):
        _effect_atoms(e.effect, adds, dels, costs)
    elif isinstance(e, Increase):
        costs.append(e)


@dataclasses.dataclass
class ActiveSet:
    """The facts the next optimistic task may use, with their complexity and optimistic achiever."""

    limit: float
    complexity: dict[Fact, int]
    achiever: dict[Fact, StreamResult]
    effort: dict[Fact, float] | None = None  # least effort of each fact, when efforts are on (effort.py)


@dataclasses.dataclass
class Candidate:
    """A plan over real objects that passed validation."""

    plan: list[tuple[str, tuple[str, ...]]]
    cost: float


class RunState:
    def __init__(
        self,
        problem,
        *,
        planner: TaskPlanner,
        stream_info: dict[str, StreamInfo] | None = None,
        max_time: float = math.inf,
        unit_costs: bool = False,
        unit_efforts: bool = False,
        max_effort: float = math.inf,
        effort_weight: float | None = None,
        events: EventLog | None = None,
        stream_overrides: dict[str, Any] | None = None,
        progress=None,
        retract_stale: bool = True,
    ):
        self.start = time.perf_counter()
        self.progress = progress  # called with the Stats now and then (e.g. the harness heartbeat)
        self.max_time = max_time
        self.planner = planner
        self.events = events or EventLog()
        self.stats = Stats()
        # as PDDLStream reads a program: predicates only the stream files use, and functions they define, need no
        # declaration in the domain
        unbound = parse_stream_files(problem.stream_pddl)
        domain = parse_domain(problem.domain_pddl, "domain.pddl", pddlstream=True, extra_predicates=dict(unbound.undeclared),
                              extra_functions={s.name: len(s.inputs) for s in unbound.streams if s.kind == "function"})
        _refuse_types(domain)
        self.stream_file = parse_stream_files(problem.stream_pddl, domain)
        streams = list(self.stream_file.streams)
        if unit_costs:
            domain = dataclasses.replace(
                domain, actions=tuple(dataclasses.replace(a, effect=map_increases(a.effect, lambda e: AndEffect(()))) for a in domain.actions)
            )
            streams = [s for s in streams if s.kind != "function"]
        adds: set[str] = set()
        dels: set[str] = set()
        for a in domain.actions:
            _effect_atoms(a.effect, adds, dels, [])
        domain, streams = compile_exogenous(domain, streams, adds | dels)
        self.streams = {s.name: s for s in streams}
        self.info = {k.lower(): v for k, v in (stream_info or {}).items()}
        unknown = set(self.info) - set(self.streams)
        if unknown:
            raise ConfigError(f"stream_info names unknown streams: {', '.join(sorted(unknown))}")
        # effort of each stream's optimistic results (effort.py); with max_effort or an effort_weight the
        # optimistic task keeps each fact's least-effort achiever and drops those at max_effort or above
        self.effort = {name: stream_effort(self.info.get(name), unit_efforts) for name in self.streams}
        self.max_effort = max_effort
        self.effort_weight = effort_weight
        self.uses_effort = max_effort < math.inf or effort_weight is not None
        for label, m in (("stream_map", problem.stream_map), ("stream_overrides", stream_overrides or {})):
            if not isinstance(m, dict):
                raise ConfigError(f"{label} must be a dict of stream name -> callable, got {type(m).__name__}")
            declared = [d.name for d in self.stream_file.streams]
            unknown_fns = {str(k).lower() for k in m} - set(declared)
            if unknown_fns and label == "stream_map":  # PDDLStream ignores them too (one map for several files)
                log.warning("stream_map keys that no stream file declares are ignored: %s",
                            ", ".join(k + did_you_mean(k, declared) for k in sorted(unknown_fns)))
            elif unknown_fns:
                raise ConfigError(f"{label} names streams the stream file does not declare: {', '.join(sorted(unknown_fns))}")
        self.fns = self._bind_callables({**{k.lower(): v for k, v in problem.stream_map.items()}, **{k.lower(): v for k, v in (stream_overrides or {}).items()}})
        self.table = ObjectTable(problem.constant_map, tuple(c.name for c in domain.constants))
        self.goal = self._goal_formula(problem.goal, domain)
        self.goal_objects = self._goal_objects(self.goal)
        never = {n for n, i in self.info.items() if i.p_success == 0}  # never assumed to pass: evaluated for real
        self.negated = {s.name for s in find_negated_tests(domain, streams, self.goal) if s.name not in never or s.fluents}
        self.fluent_tests = {s.name for s in streams if s.fluents}
        for name in sorted(self.fluent_tests - self.negated):
            raise ConfigError(f"stream {name!r} has :fluents, but its certified facts are also certified by another "
                              "stream or used in stream domains; llmtamp supports fluent tests whose facts only "
                              "actions, axioms and the goal use")
        self.fluent_instances: dict[tuple, StreamInstance] = {}
        self.fluent_failures = 0
        self.source_domain = domain
        self.constraint_facts: set[Fact] = set()  # initial facts of learned failure constraints (bilevel)
        self.set_domain(compile_negated(domain, [self.streams[n] for n in sorted(self.negated)]))
        # facts
        self.evaluations: dict[Fact, int] = {}  # real facts -> complexity
        self.real_achiever: dict[Fact, StreamResult | None] = {}
        self.failed: set[Fact] = set()
        self.numeric: dict[tuple, float] = {}
        self.numeric_real: set[tuple] = set()
        self.opt_results: list[StreamResult] = []
        self.opt_origin: dict[str, StreamResult] = {}  # optimistic object -> the result that introduced it
        self.opt_complexity: dict[Fact, int] = {}
        # engine.retract_stale: optimistic facts whose every achiever is disabled or enumerated (or rests on such
        # a fact) are kept out of the joins until an achiever is live again (`retract_stale`)
        self.retract_stale = retract_stale
        self.retracted: dict[Fact, None] = {}  # a dict: joined again in a reproducible order
        self.opt_achievers: dict[Fact, list[StreamResult]] = {}
        self.opt_dependents: dict[Fact, list[StreamResult]] = {}  # optimistic fact -> results resting on it
        # negated tests run on demand; instantiation checks the deadline (joins can grow quadratically)
        self.instantiator = Instantiator([s for s in streams if s.name not in self.negated], tick=self.check_time)
        self.waiting: dict[Fact, list[StreamInstance]] = {}  # optimistic fact -> functions/rules to redo when real
        self.join_limit: float = 0  # facts above it wait in `deferred` until a limit reaches them
        self.deferred: list[tuple[int, int, Fact]] = []
        self._tie = itertools.count()
        self.init_facts: list[Fact] = []
        self._add_initial(problem.init, domain)
        for inst in self.instantiator.start():
            self._on_new_instance(inst)

    # ---- set-up -------------------------------------------------------------------------------------------
    def set_domain(self, domain: Domain) -> None:
        """Install the (compiled, possibly constrained) domain and re-derive which predicates are fluent."""
        self.domain = domain
        adds: set[str] = set()
        dels: set[str] = set()
        costs: list = []
        for a in domain.actions:
            _effect_atoms(a.effect, adds, dels, costs)
        self.fluent_preds = adds | dels
        self.uses_costs = bool(costs)
        self.static_preds = {p.name for p in domain.predicates} - self.fluent_preds - domain.derived_names

    def _bind_callables(self, stream_map: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name, s in self.streams.items():
            if s.kind == "rule":
                continue
            fn = stream_map.get(name)
            if fn is None:
                raise ConfigError(f"stream_map has no callable for {s.kind} {name!r}")
            if s.kind in ("function", "predicate"):
                if not callable(fn):
                    raise ConfigError(f"{s.kind} {name!r} must map to a plain callable")
                out[name] = fn
            elif isinstance(fn, StreamFn):
                out[name] = fn
            elif callable(fn):
                out[name] = from_callable(fn)  # PDDLStream's own adapters return plain callables
            else:
                raise ConfigError(f"stream {name!r} maps to {type(fn).__name__}, not a callable or adapter")
        return out

    def _term(self, v: Any) -> str:
        if isinstance(v, str) and v.startswith("?"):
            return v.lower()
        return self.table.name(v)

    def _goal_objects(self, f: Formula) -> set[str]:
        """Objects the goal names (they must be declared even when no fact mentions them)."""
        if isinstance(f, Atom):
            return {a for a in f.args if not a.startswith("?")}
        if isinstance(f, Not):
            return self._goal_objects(f.arg)
        if isinstance(f, (And, Or)):
            return set().union(*(self._goal_objects(p) for p in f.parts))
        if isinstance(f, Imply):
            return self._goal_objects(f.cond) | self._goal_objects(f.then)
        return self._goal_objects(f.body)  # Exists, Forall

    def _goal_formula(self, g, domain: Domain) -> Formula:
        if not isinstance(g, (tuple, list)) or not g:
            raise ValidationError(f"goal must be a non-empty tuple formula, got {g!r}")
        head = str(g[0]).lower()
        arity = {"not": 1, "imply": 2, "exists": 2, "forall": 2}.get(head)
        if arity is not None and len(g) != arity + 1:
            raise ValidationError(f"goal '{head}' takes {arity} argument(s), got {g!r}")
        if head in ("exists", "forall") and (not isinstance(g[1], (list, tuple)) or not all(isinstance(v, str) for v in g[1])):
            raise ValidationError(f"{head} takes a list of '?variables', got {g[1]!r}")
        if head == "and":
            return And(tuple(self._goal_formula(p, domain) for p in g[1:]))
        if head == "or":
            return Or(tuple(self._goal_formula(p, domain) for p in g[1:]))
        if head == "not":
            return Not(self._goal_formula(g[1], domain))
        if head == "imply":
            return Imply(self._goal_formula(g[1], domain), self._goal_formula(g[2], domain))
        if head in ("exists", "forall"):
            params = tuple(Param(str(v).lower()) for v in g[1])
            if not all(p.name.startswith("?") for p in params):
                raise ValidationError(f"{head} variables must start with '?': {g[1]!r}")
            return (Exists if head == "exists" else Forall)(params, self._goal_formula(g[2], domain))
        args = tuple(self._term(a) for a in g[1:])
        if head != "=":
            decl = domain.predicate(head)
            if decl is None:
                raise ValidationError(f"goal uses undeclared predicate {head!r}")
            if len(decl.params) != len(args):
                raise ValidationError(f"goal atom {head!r} takes {len(decl.params)} arguments")
        return Atom(head, args)

    def _add_initial(self, init: list[tuple], domain: Domain) -> None:
        functions = {f.name: len(f.params) for f in domain.functions}
        if not isinstance(init, (list, tuple)):
            raise ValidationError(f"init must be a list of fact tuples, got {type(init).__name__}")
        for fact in init:
            if not isinstance(fact, (tuple, list)) or not fact:
                raise ValidationError(f"init fact must be a tuple, got {fact!r}")
            head = str(fact[0]).lower()
            if head == "=":
                if len(fact) != 3 or not isinstance(fact[1], (tuple, list)) or not fact[1] or isinstance(fact[2], bool) \
                        or not isinstance(fact[2], numbers.Real):
                    raise ValidationError(f"numeric init fact must be ('=', (function, args...), number), got {fact!r}")
                term, value = fact[1], fact[2]
                name = str(term[0]).lower()
                if name not in functions:
                    raise ValidationError(f"init sets undeclared function {name!r}")
                if len(term) - 1 != functions[name]:
                    raise ValidationError(f"init fact {fact!r}: {name} takes {functions[name]} arguments")
                key = (name,) + tuple(self._term(a) for a in term[1:])
                self.numeric[key] = float(value)
                self.numeric_real.add(key)
                continue
            decl = domain.predicate(head)
            if decl is None:
                raise ValidationError(f"init fact uses undeclared predicate {head!r}: {fact!r}")
            if len(decl.params) != len(fact) - 1:
                raise ValidationError(f"init fact {fact!r}: {head} takes {len(decl.params)} arguments")
            f = (head,) + tuple(self.table.name(a) for a in fact[1:])
            if f[0] in domain.derived_names:
                raise ValidationError(f"init fact {fact!r} sets a derived predicate")
            self.init_facts.append(f)
            self.add_real_fact(f, 0, None)

    # ---- time ---------------------------------------------------------------------------------------------
    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        return self.max_time - self.elapsed()

    def check_time(self) -> None:
        if self.remaining() <= 0:
            raise Deadline()

    # ---- facts and instances --------------------------------------------------------------------------------
    def complexity_of(self, fact: Fact) -> int:
        c = self.evaluations.get(fact)
        if c is not None:
            return c
        return self.opt_complexity.get(fact, 0)

    def add_real_fact(self, fact: Fact, complexity: int, result: StreamResult | None) -> None:
        old = self.evaluations.get(fact)
        if old is not None and old <= complexity:
            return
        self.evaluations[fact] = complexity
        self.real_achiever[fact] = result
        self.retracted.pop(fact, None)
        for inst in self.waiting.pop(fact, ()):  # instances that were optimistic only through this fact
            self._on_new_instance(inst)
        self._join(fact)

    def _join(self, fact: Fact) -> None:
        """Join `fact` as far as the limit reached so far allows; the rest of it waits in `deferred`.

        A fact at complexity c completes instances at c (streams without outputs) and at c + 1 (streams with
        outputs): each part is joined only when a limit reaches it, as any instance it completes would lie
        beyond the limit anyway, and joining every deep fact at once grows the instances quadratically (or,
        through a Cartesian-product domain, cubically)."""
        c = self.complexity_of(fact)
        if c > self.join_limit:
            heapq.heappush(self.deferred, (c, next(self._tie), fact))
            return
        with_outputs = c + 1 <= self.join_limit
        for inst in self.instantiator.add_fact(fact, self.complexity_of, with_outputs):
            self._on_new_instance(inst)
        if not with_outputs:
            heapq.heappush(self.deferred, (c + 1, next(self._tie), fact))

    def release(self, limit: float) -> None:
        """Join the facts (or the parts of them, see `_join`) deferred so far that `limit` reaches."""
        self.join_limit = max(self.join_limit, limit)
        while self.deferred and self.deferred[0][0] <= limit:
            _, _, fact = heapq.heappop(self.deferred)
            if (fact in self.evaluations or fact in self.opt_complexity) and fact not in self.retracted:
                self._join(fact)

    def _wait_for_real(self, inst: StreamInstance) -> bool:
        """Whether some domain fact of `inst` is still only optimistic; if so, `inst` is revisited when it is real.

        A function or rule must not be evaluated on facts whose certifying streams (tests) have not run.
        """
        for f in inst.domain_facts():
            if f not in self.evaluations:
                self.waiting.setdefault(f, []).append(inst)
                return True
        return False

    def _on_new_instance(self, inst: StreamInstance) -> None:
        s = inst.stream
        if s.kind not in ("function", "rule"):
            return
        real = not self._wait_for_real(inst)
        if s.kind == "function":
            key = (s.name,) + inst.inputs
            if key in self.numeric_real:
                return
            if real:
                self._evaluate_function(inst, key)
            elif key not in self.numeric:
                info = self.info.get(s.name, StreamInfo())
                self.numeric[key] = info.optimistic_value([self.table.value(n) for n in inst.inputs])
        else:
            c = max((self.complexity_of(f) for f in inst.domain_facts()), default=0)
            result = StreamResult(inst, (), not real, 0, c)
            if real:
                for f in result.certified():
                    self.add_real_fact(f, c, result)
            elif inst.optimistic_result is None:
                inst.optimistic_result = result
                self._add_optimistic(result, c)

    def _evaluate_function(self, inst: StreamInstance, key: tuple) -> None:
        """A cost function on real inputs; one that fails or is negative makes its instance fail (no action
        may use it), reported as a stream error, not a dead run."""
        values = [self.table.value(n) for n in inst.inputs]
        t0 = time.perf_counter()
        error = None
        try:
            raw = self.fns[inst.stream.name](*values)
            value = math.inf if raw is None or raw is False else float(raw)
            if not value >= 0:
                error = f"returned {raw!r}; costs must be >= 0"
        except RunEndingError:
            raise  # a provider failure or limit ends the run, wherever the LLM was called from
        except Exception as exc:  # a user function failing must not crash the run
            error = f"{type(exc).__name__}: {exc}"
        self.stats.sampling_time_s += time.perf_counter() - t0
        if error is not None:
            self._stream_error(inst.stream.name, inst.inputs, error, "function_error")
            value = math.inf
        self.numeric[key] = value
        self.numeric_real.add(key)

    def _stream_error(self, name: str, inputs: tuple, error: str, event: str = "stream_error") -> None:
        """Count and surface a failing user callable: a warning the first time per stream, an event each time."""
        self.stats.stream_errors += 1
        if name not in self.stats.first_errors:
            self.stats.first_errors[name] = error
            log.warning("stream %s(%s) failed: %s (counted as a failed call)", name, " ".join(inputs), error)
        self.events.emit(event, stream=name, inputs=list(inputs), error=error)

    def instance(self, stream: StreamDef, inputs: tuple[str, ...]) -> StreamInstance:
        return self.instantiator.get(stream, inputs)

    def instance_for(self, step, mapping: dict[str, str]) -> StreamInstance:
        """The instance a stream-plan step stands for under `mapping` (per state for a fluent test)."""
        inputs = tuple(mapping.get(a, a) for a in step.inputs)
        if not step.fluent_facts:
            return self.instantiator.get(step.stream, inputs)
        facts = tuple(sorted((f[0],) + tuple(mapping.get(a, a) for a in f[1:]) for f in step.fluent_facts))
        key = (step.stream.name, inputs, facts)
        inst = self.fluent_instances.get(key)
        if inst is None:
            inst = self.fluent_instances[key] = StreamInstance(step.stream, inputs, fluent_facts=facts)
        return inst

    def _block_in_state(self, inst: StreamInstance) -> None:
        """A fluent test failed in a state: from now on it counts as failed in every state holding those facts.

        (As in PDDLStream: a state with more facts of its predicates is assumed to fail too.) Adds the axiom
        `failed--TEST(inputs) <- record-k(inputs, others) and the facts`, over variables, and its record fact.
        """
        s = inst.stream
        record = f"{failed_predicate(s)}--{self.fluent_failures}"
        self.fluent_failures += 1
        others = sorted({a for f in inst.fluent_facts for a in f[1:]} - set(inst.inputs))
        var = {o: f"?o{j}" for j, o in enumerate(others)}
        for j, a in reversed(list(enumerate(inst.inputs))):
            var[a] = f"?i{j}"
        head = tuple(Param(f"?i{j}") for j in range(len(inst.inputs)))
        extra = tuple(Param(var[o]) for o in others)
        body: Formula = And((Atom(record, tuple(p.name for p in head + extra)),)
                            + tuple(Atom(f[0], tuple(var[a] for a in f[1:])) for f in inst.fluent_facts))
        if extra:
            body = Exists(extra, body)
        d = self.domain
        self.set_domain(dataclasses.replace(
            d, predicates=d.predicates + (PredicateDef(record, head + extra),),
            axioms=d.axioms + (Axiom(failed_predicate(s), head, body),)))
        self.constraint_facts.add((record,) + inst.inputs + tuple(others))
        self.events.emit("fluent_failure", stream=s.name, inputs=list(inst.inputs), facts=len(inst.fluent_facts))

    def is_negated(self, stream: StreamDef) -> bool:
        return stream.name in self.negated

    def expand(self, limit: float) -> int:
        """Give every pending instance up to `limit` its optimistic result; returns how many were expanded.

        Instances of `eager` streams whose inputs are all real are evaluated for real instead.
        """
        n = 0
        if self.retract_stale:
            self._reconcile_stale()
        self.release(limit)
        for inst in self.instantiator.pop_pending(limit):
            s = inst.stream
            if s.kind in ("function", "rule") or self.is_negated(s) or inst.disabled or inst.enumerated:
                continue
            if self.retracted and any(f in self.retracted for f in inst.domain_facts()):
                inst.queued = False  # rests on a stale fact: queued again if that fact is joined again
                continue
            info = self.info.get(s.name)
            effort = self.effort[s.name]
            real_inputs = all(self.is_real(a) for a in inst.inputs)
            if ((info is not None and info.eager) or effort == math.inf) and real_inputs:
                self.call(inst)
                continue
            if effort >= self.max_effort:
                continue  # never assumed optimistically (p_success=0: only a real evaluation certifies its facts)
            if inst.optimistic_result is None:
                outs = tuple(self.table.new_optimistic(s.name, p) for p in s.outputs)
                r = StreamResult(inst, outs, True)
                inst.optimistic_result = r
                for o in outs:
                    self.opt_origin[o] = r
                c = max((self.complexity_of(f) for f in inst.domain_facts()), default=0) + 1
                self._add_optimistic(r, c)
                n += 1
        return n

    def _add_optimistic(self, r: StreamResult, c: int) -> None:
        self.opt_results.append(r)
        if self.retract_stale:
            for f in r.domain_facts():
                if f not in self.evaluations:
                    self.opt_dependents.setdefault(f, []).append(r)
            for f in r.certified():
                if f not in self.evaluations:
                    self.opt_achievers.setdefault(f, []).append(r)
        for f in r.certified():
            if f not in self.evaluations and f not in self.opt_complexity:
                self.opt_complexity[f] = c
                self._join(f)

    def _stale(self, r: StreamResult) -> bool:
        inst = r.instance
        return inst.disabled or inst.enumerated or any(f in self.retracted for f in inst.domain_facts())

    def _retract_from(self, r: StreamResult, real: set[Fact]) -> None:
        """`r`'s instance was just disabled or enumerated: retract its optimistic facts and all that rest on them
        before its new real facts (`real`, kept) join: a real sample must not pair with the optimistic facts it
        replaces."""
        work = [r]
        while work:
            x = work.pop()
            for f in x.certified():
                if f in self.evaluations or f in self.retracted or f in real:
                    continue
                if any(a is not x and not self._stale(a) for a in self.opt_achievers.get(f, ())):
                    continue
                self.retracted[f] = None
                self.instantiator.retract(f)
                work.extend(self.opt_dependents.get(f, ()))

    def _reconcile_stale(self) -> None:
        """Bring `retracted` up to date with every instance's flags (set anywhere: algorithms re-enable and
        disable instances directly): retract the stale facts, join again the facts live again.

        PDDLStream rebuilds its optimistic layer every iteration from the live instances; this keeps the real
        joins incremental and changes only the optimistic facts whose liveness changed."""
        live: set[Fact] = set()
        todo = [r for r in self.opt_results if not (r.instance.disabled or r.instance.enumerated)]
        while todo:  # results in creation order: one pass unless a fact has a later live achiever
            rest = []
            for r in todo:
                if all(f in self.evaluations or f in live for f in r.domain_facts()):
                    live.update(f for f in r.certified() if f not in self.evaluations)
                else:
                    rest.append(r)
            if len(rest) == len(todo):
                break
            todo = rest
        for f in list(self.retracted):
            if f in live:
                self.retracted.pop(f, None)
                self._join(f)
        for f in self.opt_achievers:
            if f not in live and f not in self.evaluations and f not in self.retracted:
                self.retracted[f] = None
                self.instantiator.retract(f)

    def call(self, inst: StreamInstance, disable: bool = False) -> list[StreamResult]:
        """One real call of a stream instance (inputs must be real); returns its new results."""
        s = inst.stream
        if disable:
            inst.disabled = True
        if inst.enumerated:
            return []
        self.check_time()
        if s.kind == "rule":  # a rule is no callable: its facts hold once its domain does
            inst.enumerated = True
            inst.num_calls += 1
            r = StreamResult(inst, (), False, 0, max((self.evaluations.get(f, 0) for f in inst.domain_facts()), default=0))
            inst.results.append([r])
            inst.successes += 1
            for f in r.certified():
                self.add_real_fact(f, r.complexity, r)
            return [r]
        values = [self.table.value(n) for n in inst.inputs]
        fn = self.fns[s.name]  # every stream but a rule (returned above) has a callable (_bind_callables)
        call_index = inst.num_calls
        t0 = time.perf_counter()
        error = None
        batch: list[tuple] = []
        try:
            if s.kind == "predicate":
                batch = [()] if fn(*values) else []
                inst.enumerated = True
            else:
                if inst.generator is None:
                    fluents = [(f[0],) + tuple(self.table.value(a) for a in f[1:]) for f in inst.fluent_facts]
                    inst.generator = fn.make(*values, fluents=fluents) if s.fluents else fn.make(*values)
                batch = next(inst.generator)
                if fn.kind in ("fn", "list_fn", "test") or isinstance(batch, LastBatch):
                    inst.enumerated = True
        except StopIteration:
            inst.enumerated = True
        except RunEndingError:
            raise  # a provider failure or limit inside an LLM sampler ends the run (runs.py classifies it)
        except Exception as exc:  # user stream code failing is a failed call, reported, not a crash
            error = f"{type(exc).__name__}: {exc}"
            inst.enumerated = True
            self._stream_error(s.name, inst.inputs, error)
        dt = time.perf_counter() - t0
        wild: list = []
        if isinstance(batch, WildOutput):
            batch, wild = list(batch.values or []), list(batch.facts or [])
        self.stats.sampling_time_s += dt
        self.stats.stream_evaluations += 1
        self.stats.evaluations_by_stream[s.name] += 1
        if self.progress is not None and (self.stats.stream_evaluations % 50 == 0 or dt > 0.5):
            self.progress(self.stats)  # and after every slow call (an LLM sampler), so a kill loses little
        inst.num_calls += 1
        info = self.info.get(s.name)
        if info is not None and info.max_calls is not None and inst.num_calls >= info.max_calls:
            inst.enumerated = True
        results: list[StreamResult] = []
        known, fresh = inst.output_tuples(), set()  # duplicates of earlier calls or within this batch are dropped
        domain_c = max((self.evaluations.get(f, 0) for f in inst.domain_facts()), default=0)
        complexity = domain_c + (0 if inst.stream.is_test else call_index + 1)
        for tup in batch:
            if not isinstance(tup, tuple) or len(tup) != len(s.outputs):
                error = f"returned {tup!r}; expected a tuple of {len(s.outputs)} values"
                self._stream_error(s.name, inst.inputs, error)
                continue
            names = tuple(self.table.name(v) for v in tup)
            if names in known or names in fresh:
                continue
            fresh.add(names)
            r = StreamResult(inst, names, False, call_index, complexity)
            results.append(r)
        inst.results.append(results)
        if results:
            inst.successes += 1
            self.stats.successes_by_stream[s.name] += 1
            if s.outputs:
                self.stats.samples_used += len(results)
                self.stats.outputs_by_stream[s.name] += len(results)
        if self.retract_stale and inst.optimistic_result is not None and (inst.disabled or inst.enumerated):
            self._retract_from(inst.optimistic_result, {f for r in results for f in r.certified()})
        if s.fluents:
            if not results:
                self._block_in_state(inst)
        elif self.is_negated(s):
            if not results:
                self.failed.add((failed_predicate(s),) + inst.inputs)
        else:
            for r in results:
                for f in r.certified():
                    self.add_real_fact(f, complexity, r)
        for fact in wild:
            self._add_wild_fact(s.name, inst.inputs, fact, complexity)
        self.events.emit(
            "stream", stream=s.name, inputs=list(inst.inputs), call=call_index,
            results=[list(r.outputs) for r in results], time_s=round(dt, 6), **({"error": error} if error else {}),
        )
        return results

    def _add_wild_fact(self, stream: str, inputs: tuple, fact: Any, complexity: int) -> None:
        """A fact a wild stream reported beside its outputs: a real fact over a declared predicate."""
        decl = self.domain.predicate(str(fact[0]).lower()) if isinstance(fact, (tuple, list)) and fact else None
        if decl is None or len(decl.params) != len(fact) - 1 or decl.name in self.domain.derived_names:
            self._stream_error(stream, inputs, f"wild fact {fact!r} is not an atom over a declared, non-derived predicate")
            return
        self.add_real_fact((decl.name,) + tuple(self.table.name(v) for v in fact[1:]), complexity, None)

    # ---- the optimistic task -----------------------------------------------------------------------------
    def active(self, limit: float) -> ActiveSet:
        comp, achiever, levels = self._levels(limit)
        if not self.uses_effort:
            return ActiveSet(limit, comp, achiever)
        real = [f for f in comp if f not in achiever]
        effort, achiever = least_effort(real, [r for r, _ in levels], self.result_effort, self.max_effort)
        return ActiveSet(limit, {f: c for f, c in comp.items() if f in effort}, achiever, effort)

    def _levels(self, limit: float) -> tuple[dict[Fact, int], dict[Fact, StreamResult], list[tuple[StreamResult, int]]]:
        """The facts within `limit` at their complexity, the optimistic result first achieving each, and every
        usable optimistic result within the limit with its complexity. A result's complexity is computed now:
        each call of its instance raises it, and with it that of every result resting on its facts."""
        comp = {f: c for f, c in self.evaluations.items() if c <= limit}
        achiever: dict[Fact, StreamResult] = {}
        levels: list[tuple[StreamResult, int]] = []
        for r in self.opt_results:
            inst = r.instance
            if inst.disabled or inst.enumerated:
                continue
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

    def instance_levels(self) -> dict[int, int]:
        """Each usable optimistic result's instance (by id) -> the level `active` gives its result now."""
        return {id(r.instance): c for r, c in self._levels(math.inf)[2]}

    def result_effort(self, r: StreamResult) -> float:
        """The effort of an optimistic result (one per instance here, so its stream's effort)."""
        return self.effort[r.stream.name]

    def build_problem(self, facts, real_only: bool = False) -> Problem:
        atoms = sorted(set(facts) | self.failed | self.constraint_facts)
        names: set[str] = set(self.goal_objects)
        for f in atoms:
            names.update(f[1:])
        constants = {c.name for c in self.domain.constants}
        objects = tuple(Param(n) for n in sorted(names - constants))
        init: list = [Atom(f[0], f[1:]) for f in atoms]
        metric = None
        if self.uses_costs:
            metric = ("minimize", TOTAL_COST)
            init.append(NumericFact(TOTAL_COST, 0.0))
            known = names | constants
            for key in sorted(self.numeric):
                if real_only and key not in self.numeric_real:
                    continue
                if all(a in known for a in key[1:]) and math.isfinite(self.numeric[key]):
                    init.append(NumericFact(FuncTerm(key[0], key[1:]), self.numeric[key]))
        return Problem("optimistic", self.domain.name, objects, tuple(init), self.goal, metric)

    def plan(self, problem: Problem, domain: Domain | None = None, active: ActiveSet | None = None) -> PlanResult:
        """One planner call; for an optimistic task (`active`) with an effort_weight, a planner that takes
        `action_costs` (Fast Downward) charges each ground action its stream effort too (effort.py)."""
        self.check_time()
        t0 = time.perf_counter()
        domain = domain or self.domain
        extra: dict[str, Any] = {}
        if self.effort_weight and active is not None and getattr(self.planner, "takes_action_costs", False):
            extra["action_costs"] = ActionEffort(domain, active.achiever, self.result_effort, self.effort_weight)
        result = self.planner.solve(domain, problem, time_limit=max(self.remaining(), 0.01), **extra)
        self.stats.planner_calls += 1
        self.stats.planner_outcomes[result.outcome] += 1
        self.stats.search_time_s += time.perf_counter() - t0
        if self.progress is not None:
            self.progress(self.stats)
        self.events.emit(
            "planner", outcome=result.outcome, objects=len(problem.objects), facts=len(problem.init),
            length=len(result.plan or []), cost=result.cost, time_s=round(result.time_s, 4),
            **({"message": result.message[:500]} if result.message else {}),
        )
        if result.outcome == "error":
            log.warning("task planner error: %s", result.message[:500])
        return result

    # ---- solutions ------------------------------------------------------------------------------------------
    def real_problem(self) -> Problem:
        return self.build_problem(self.evaluations.keys(), real_only=True)

    def validate(self, plan: list[tuple[str, tuple[str, ...]]], domain: Domain | None = None) -> ValidationResult:
        self._evaluate_plan_costs(plan, domain or self.domain)
        return validate_plan(domain or self.domain, self.real_problem(), plan)

    def _evaluate_plan_costs(self, plan, domain: Domain) -> None:
        """Evaluate the cost functions a bound plan needs that instantiation has not reached (deferred samples)."""
        for name, args in plan:
            action = domain.action(name)
            if action is None or len(action.params) != len(args):
                continue  # validation reports it
            binding = dict(zip((p.name for p in action.params), args))
            for leaf, _, params in effect_leaves(action.effect):
                if not isinstance(leaf, Increase) or not isinstance(leaf.value, FuncTerm) or params:
                    continue
                stream = self.streams.get(leaf.value.name)
                inputs = tuple(binding.get(a, a) for a in leaf.value.args)
                key = (leaf.value.name,) + inputs
                if stream is None or stream.kind != "function" or key in self.numeric_real:
                    continue
                inst = self.instantiator.get(stream, inputs)
                if all(f in self.evaluations for f in inst.domain_facts()):
                    self._evaluate_function(inst, key)

    def to_values(self, plan: list[tuple[str, tuple[str, ...]]]) -> list[tuple[str, tuple]]:
        out = []
        for name, args in plan:
            action = self.source_domain.action(name)
            out.append((action.name if action else name, tuple(self.table.value(a) for a in args)))
        return out

    def is_real(self, name: str) -> bool:
        return not self.table.is_optimistic(name)

    def pending_beyond(self, limit: float) -> bool:
        """Whether raising the complexity limit could still change the optimistic task. Changes nothing: the
        parts of facts `_join` deferred (their streams with outputs) count only if joining them would complete
        an instance, so a fact no such stream can use does not keep a run from giving up."""
        if self.instantiator.min_pending < math.inf:
            return True
        parts = []
        for _, _, fact in self.deferred:
            if fact in self.retracted or not (fact in self.evaluations or fact in self.opt_complexity):
                continue  # dead, or rejoined by _reconcile_stale itself when live again
            joined = self.instantiator.facts.get(fact)
            if joined is None:
                return True  # a whole fact beyond the join limit
            if joined is False:
                parts.append(fact)
        if parts and self.instantiator.would_complete(parts):
            return True
        if any(c > limit for c in self.evaluations.values()):
            return True
        # at the complexities active() gives them: the instantiation-time ones (complexity_of) miss the rise
        # from calls made since, so a task short of a result one level up looked final and the run gave up
        return any(c > limit for c in self.instance_levels().values())


__all__ = ["RunState", "ActiveSet", "Candidate", "Deadline"]
