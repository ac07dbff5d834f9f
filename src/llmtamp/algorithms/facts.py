"""The fact store of one run: real and optimistic facts, the stream instances they join into, and the calls.

Real facts carry their complexity (the initial facts 0, a stream's results one more than its domain, and
more for later calls of the same instance); optimistic facts are what an uncalled instance would certify,
over optimistic objects. Facts join into instances lazily, as far as the complexity limit reached so far
(`release`); optimistic facts whose every achiever is retired are retracted (`retract_stale`, optimistic.py). The store also
holds the domain as the run constrains it (fluent failures, BILEVEL's failure constraints). levels.py reads
it to build the optimistic task of a complexity limit.

Optimistic objects come at PDDLStream's two levels (`engine.optimistic_objects = pddlstream`; optimistic.py
makes them and refines a plan on shared ones, `levels.refine`); a shared result costs SEARCH_OVERHEAD more
effort. With `unique`, every instance starts with its own objects.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import logging
import math
from typing import TYPE_CHECKING, Any, Callable

from llmtamp import timebase
from llmtamp.algorithms.clock import Clock, Deadline
from llmtamp.algorithms.compile import failed_predicate
from llmtamp.algorithms.effort import SEARCH_OVERHEAD
from llmtamp.algorithms.instances import Fact, Instantiator, StreamInstance, StreamResult
from llmtamp.algorithms.instrumentation import EventLog, Stats
from llmtamp.algorithms.objects import ObjectTable
from llmtamp.algorithms.optimistic import OptimisticLevels
from llmtamp.algorithms.task import NumericInit, Task, fluent_predicates
from llmtamp.errors import ConfigError, RunEndingError
from llmtamp.pddl.model import And, Atom, Axiom, Domain, Exists, FuncTerm, Formula, Increase, Param, PredicateDef
from llmtamp.pddl.walk import effect_leaves
from llmtamp.planners.fast_downward import FD_MAX_COST
from llmtamp.streams.adapters import LastBatch, StreamFn, WildOutput
from llmtamp.streams.deadline import Overrun, call_user
from llmtamp.streams.definitions import StreamDef
from llmtamp.streams.info import StreamInfo

if TYPE_CHECKING:
    from llmtamp.algorithms.optimizers import Cluster
    from llmtamp.algorithms.stream_plan import Step

OPTIMISTIC_OBJECTS = ("pddlstream", "unique")  # engine.optimistic_objects

log = logging.getLogger(__name__)


class FactStore:
    def __init__(self, task: Task, table: ObjectTable, *, clock: Clock, stats: Stats, events: EventLog,
                 progress: Callable[[Stats], None] | None = None, max_effort: float = math.inf,
                 uses_effort: bool = False, retract_stale: bool = True, optimistic_objects: str = "unique",
                 unit_efforts: bool = False, eager_tests: bool = False):
        if optimistic_objects not in OPTIMISTIC_OBJECTS:
            raise ConfigError(f"engine.optimistic_objects: unknown value {optimistic_objects!r} "
                              f"(expected one of {', '.join(OPTIMISTIC_OBJECTS)})")
        self.task = task
        self.table = table
        self.clock = clock
        self.stats = stats
        self.events = events
        self.progress = progress  # called with the Stats now and then (e.g. the harness heartbeat)
        # with max_effort or an effort_weight the optimistic task keeps each fact's least-effort achiever and
        # drops those at max_effort or above (effort.py)
        self.max_effort = max_effort
        self.uses_effort = uses_effort
        self.shared_objects = optimistic_objects == "pddlstream"
        # a shared result's extra effort: one more planning round (PDDLStream's opt_index * search_overhead;
        # unit efforts count every finite effort 1, that too)
        self.replan_effort = 0.0 if unit_efforts else SEARCH_OVERHEAD
        self.levels = OptimisticLevels(self)  # which objects an uncalled instance offers (optimistic.py)
        self.fluent_instances: dict[tuple, StreamInstance] = {}
        # facts certified by calls of fluent streams with outputs: each holds in the state it was called for, so
        # none joins the real facts the planner sees; a bound plan is validated with them (RunState.validate)
        self.state_certified: dict[Fact, StreamResult] = {}
        self.block_records: dict[tuple, str] = {}  # a fluent failure's shape -> its record predicate
        self.constraint_facts: set[Fact] = set()  # initial facts of learned failure constraints (bilevel)
        # optimizer clusters combined from stream plans (optimizers.py): by their components, and the callable
        # of each cluster's stream
        self.clusters: dict[tuple, Cluster] = {}
        self.cluster_fns: dict[str, StreamFn] = {}
        # conditions the optimistic task's goal gains: (not (blocked--k)) per set of optimizer facts found
        # infeasible together (optimizers.block_together)
        self.goal_guards: list[Formula] = []
        self.set_domain(task.domain)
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
        # engine.eager_tests: a test whose inputs are all real is called when a limit reaches it (`expand`) instead
        # of being assumed true in the optimistic task, as StreamInfo(eager=True) makes it for the streams it names
        self.eager_tests = eager_tests
        self.retracted: dict[Fact, None] = {}  # a dict: joined again in a reproducible order
        self.opt_achievers: dict[Fact, list[StreamResult]] = {}
        self.opt_dependents: dict[Fact, list[StreamResult]] = {}  # optimistic fact -> results resting on it
        # negated tests run on demand; instantiation checks the deadline (joins can grow quadratically)
        self.instantiator = Instantiator(task.instantiated_streams(), tick=clock.check)
        self.waiting: dict[Fact, list[StreamInstance]] = {}  # optimistic fact -> functions/rules to redo when real
        self.join_limit: float = 0  # facts above it wait in `deferred` until a limit reaches them
        self.deferred: list[tuple[int, int, Fact]] = []
        self._tie = itertools.count()
        for item in task.init:
            if isinstance(item, NumericInit):
                self.numeric[item.key] = item.value
                self.numeric_real.add(item.key)
            else:
                self.add_real_fact(item, 0, None)
        for inst in self.instantiator.start():
            self._on_new_instance(inst)

    def set_domain(self, domain: Domain) -> None:
        """Install the (compiled, possibly constrained) domain and re-derive which predicates are fluent."""
        self.domain = domain
        self.fluent_preds = fluent_predicates(domain)
        self.uses_costs = any(isinstance(leaf, Increase) for a in domain.actions for leaf, _, _ in effect_leaves(a.effect))
        self.static_preds = {p.name for p in domain.predicates} - self.fluent_preds - domain.derived_names

    # ---- facts and joins ------------------------------------------------------------------------------------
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
        self.join(fact)

    def join(self, fact: Fact) -> None:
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
                self.join(fact)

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
                info = self.task.info.get(s.name, StreamInfo())
                self.numeric[key] = info.optimistic_value([self.table.value(n) for n in inst.inputs])
        else:
            c = max((self.complexity_of(f) for f in inst.domain_facts()), default=0)
            result = StreamResult(inst, (), not real, 0, c)
            if real:
                for f in result.certified():
                    self.add_real_fact(f, c, result)
            elif not inst.optimistic_results:
                inst.optimistic_results = [result]
                self.add_optimistic(result, c)

    def _evaluate_function(self, inst: StreamInstance, key: tuple) -> None:
        """A cost function on real inputs; one that fails or is negative makes its instance fail (no action
        may use it), reported as a stream error, not a dead run."""
        values = [self.table.value(n) for n in inst.inputs]
        t0 = timebase.perf_counter()
        error = None
        try:
            raw = call_user(self.task.fns[inst.stream.name], *values)
            value = math.inf if raw is None or raw is False else float(raw)
            if not value >= 0:
                error = f"returned {raw!r}; costs must be >= 0"
            elif FD_MAX_COST < value < math.inf:  # no task could hold it: a failed instance, not a failed run
                error = f"returned {raw!r}; costs must be at most {FD_MAX_COST} (Fast Downward's integer range)"
        except Overrun:
            raise Deadline() from None
        except RunEndingError:
            raise  # a provider failure or limit ends the run, wherever the LLM was called from
        except Exception as exc:  # a user function failing must not crash the run
            error = f"{type(exc).__name__}: {exc}"
        self.stats.sampling_time_s += timebase.perf_counter() - t0
        if error is not None:
            self.stream_error(inst.stream.name, inst.inputs, error, "function_error")
            value = math.inf
        self.numeric[key] = value
        self.numeric_real.add(key)

    def evaluate_plan_costs(self, plan: list[tuple[str, tuple[str, ...]]], domain: Domain) -> None:
        """Evaluate the cost functions a bound plan needs that instantiation has not reached (deferred samples)."""
        for name, args in plan:
            action = domain.action(name)
            if action is None or len(action.params) != len(args):
                continue  # validation reports it
            binding = dict(zip((p.name for p in action.params), args))
            for leaf, _, params in effect_leaves(action.effect):
                if not isinstance(leaf, Increase) or not isinstance(leaf.value, FuncTerm) or params:
                    continue
                stream = self.task.streams.get(leaf.value.name)
                inputs = tuple(binding.get(a, a) for a in leaf.value.args)
                key = (leaf.value.name,) + inputs
                if stream is None or stream.kind != "function" or key in self.numeric_real:
                    continue
                inst = self.instantiator.get(stream, inputs)
                if all(f in self.evaluations for f in inst.domain_facts()):
                    self._evaluate_function(inst, key)

    def stream_error(self, name: str, inputs: tuple, error: str, event: str = "stream_error") -> None:
        """Count and surface a failing user callable: a warning the first time per stream, an event each time."""
        self.stats.stream_errors += 1
        if name not in self.stats.first_errors:
            self.stats.first_errors[name] = error
            log.warning("stream %s(%s) failed: %s (counted as a failed call)", name, " ".join(inputs), error)
        self.events.emit(event, stream=name, inputs=list(inputs), error=error)

    # ---- instances ------------------------------------------------------------------------------------------
    def instance(self, stream: StreamDef, inputs: tuple[str, ...]) -> StreamInstance:
        return self.instantiator.get(stream, inputs)

    def instance_for(self, step: Step, mapping: dict[str, str]) -> StreamInstance:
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
        """A fluent test (or a fluent stream never successful) failed in a state: from now on it counts as failed in
        every state holding those facts.

        (As in PDDLStream: a state with more facts of its predicates is assumed to fail too.) Adds the record fact
        of the failure and, for the first failure of its shape (the facts over variables), the axiom
        `failed--S(inputs) <- record-k(inputs, others) and the facts`. Failures of one shape share the axiom: a
        binding that resamples a stream's inputs fails it in one state many times, and an axiom per failure
        grew the task past what the translator can take in time.
        """
        s = inst.stream
        others = sorted({a for f in inst.fluent_facts for a in f[1:]} - set(inst.inputs))
        var = {o: f"?o{j}" for j, o in enumerate(others)}
        for j, a in reversed(list(enumerate(inst.inputs))):
            var[a] = f"?i{j}"
        facts = tuple(Atom(f[0], tuple(var[a] for a in f[1:])) for f in inst.fluent_facts)
        shape = (s.name, len(inst.inputs), len(others), facts)
        record = self.block_records.get(shape)
        if record is None:
            record = self.block_records[shape] = f"{failed_predicate(s)}--{len(self.block_records)}"
            head = tuple(Param(f"?i{j}") for j in range(len(inst.inputs)))
            extra = tuple(Param(f"?o{j}") for j in range(len(others)))
            body: Formula = And((Atom(record, tuple(p.name for p in head + extra)),) + facts)
            if extra:
                body = Exists(extra, body)
            d = self.domain
            self.set_domain(dataclasses.replace(
                d, predicates=d.predicates + (PredicateDef(record, head + extra),),
                axioms=d.axioms + (Axiom(failed_predicate(s), head, body),)))
        self.constraint_facts.add((record,) + inst.inputs + tuple(others))
        self.events.emit("fluent_failure", stream=s.name, inputs=list(inst.inputs), facts=len(inst.fluent_facts))

    def is_negated(self, stream: StreamDef) -> bool:
        return stream.name in self.task.negated

    def result_effort(self, r: StreamResult) -> float:
        """The effort of an optimistic result: its stream's, plus a planning round if its objects are shared."""
        return self.task.effort[r.stream.name] + r.opt_level * self.replan_effort

    def is_real(self, name: str) -> bool:
        return not self.table.is_optimistic(name)

    def expand(self, limit: float) -> int:
        """Give every pending instance up to `limit` its optimistic result; returns how many were expanded.

        Instances of `eager` streams whose inputs are all real are evaluated for real instead.
        """
        n = 0
        if self.retract_stale:
            self.levels.reconcile_stale()
        self.release(limit)
        for inst in self.instantiator.pop_pending(limit):
            s = inst.stream
            if s.kind in ("function", "rule") or self.is_negated(s) or inst.disabled or inst.enumerated:
                continue
            if self.retracted and any(f in self.retracted for f in inst.domain_facts()):
                inst.queued = False  # rests on a stale fact: queued again if that fact is joined again
                continue
            info = self.task.info.get(s.name)
            effort = self.task.effort[s.name]
            real_inputs = all(self.is_real(a) for a in inst.inputs)
            eager = (info is not None and info.eager) or (self.eager_tests and s.is_test and not s.fluents)
            if (eager or effort == math.inf) and real_inputs:
                self.call(inst)
                continue
            if effort >= self.max_effort:
                continue  # never assumed optimistically (p_success=0: only a real evaluation certifies its facts)
            if not inst.optimistic_results:
                self.levels.offer(inst)
                n += 1
        return n

    def add_optimistic(self, r: StreamResult, c: int) -> None:
        """Add optimistic result `r` (its facts at complexity `c`) and join the facts that are new or live again."""
        self.opt_results.append(r)
        if self.retract_stale:
            for f in r.domain_facts():
                if f not in self.evaluations:
                    self.opt_dependents.setdefault(f, []).append(r)
            for f in r.certified():
                if f not in self.evaluations:
                    self.opt_achievers.setdefault(f, []).append(r)
        for f in r.certified():
            if f in self.evaluations:
                continue
            if f not in self.opt_complexity:
                self.opt_complexity[f] = c
                self.join(f)
            elif f in self.retracted:
                # a live achiever again: a shared object (`#o<k>`) offered by an instance made after the refined
                # ones it stood for had retired the fact; without this it joins nothing until the next expand
                self.retracted.pop(f)
                self.join(f)

    # ---- stream calls ---------------------------------------------------------------------------------------
    def call(self, inst: StreamInstance, disable: bool = False) -> list[StreamResult]:
        """One real call of a stream instance (inputs must be real); returns its new results."""
        s = inst.stream
        if disable:
            inst.disabled = True
        if inst.enumerated:
            return []
        self.clock.check()
        if s.kind == "rule":  # a rule is no callable: its facts hold once its domain does
            inst.enumerated = True
            inst.num_calls += 1
            r = StreamResult(inst, (), False, 0, max((self.evaluations.get(f, 0) for f in inst.domain_facts()), default=0))
            inst.results.append([r])
            inst.successes += 1
            for f in r.certified():
                self.add_real_fact(f, r.complexity, r)
            return [r]
        batch, wild, error, dt = self._draw(inst)
        call_index = inst.num_calls
        self.stats.sampling_time_s += dt
        self.stats.stream_evaluations += 1
        self.stats.evaluations_by_stream[s.name] += 1
        if self.progress is not None and (self.stats.stream_evaluations % 50 == 0 or dt > 0.5):
            self.progress(self.stats)  # and after every slow call (an LLM sampler), so a kill loses little
        inst.num_calls += 1
        info = self.task.info.get(s.name)
        if info is not None and info.max_calls is not None and inst.num_calls >= info.max_calls:
            inst.enumerated = True
        results: list[StreamResult] = []
        known, fresh = inst.output_tuples(), set()  # duplicates of earlier calls or within this batch are dropped
        domain_c = max((self.evaluations.get(f, 0) for f in inst.domain_facts()), default=0)
        complexity = domain_c + (0 if inst.stream.is_test else call_index + 1)
        for tup in batch:
            if not isinstance(tup, tuple) or len(tup) != len(s.outputs):
                error = f"returned {tup!r}; expected a tuple of {len(s.outputs)} values"
                self.stream_error(s.name, inst.inputs, error)
                continue
            names = tuple(self.table.name(v) for v in tup)
            if names in known or names in fresh:
                continue
            fresh.add(names)
            results.append(StreamResult(inst, names, False, call_index, complexity))
        inst.results.append(results)
        if results:
            inst.successes += 1
            self.stats.successes_by_stream[s.name] += 1
            if s.outputs:
                self.stats.samples_used += len(results)
                self.stats.outputs_by_stream[s.name] += len(results)
        if self.retract_stale and inst.optimistic_results and (inst.disabled or inst.enumerated):
            real = {f for r in results for f in r.certified()}
            for opt in inst.optimistic_results:
                self.levels.retract_from(opt, real)
        if s.fluents and s.outputs:  # true in the state it was called for only: kept apart (state_certified)
            for r in results:
                for f in r.certified():
                    self.state_certified.setdefault(f, r)
            if not inst.successes and inst.num_calls == 1:  # its first call gave nothing: blocked in that state
                self._block_in_state(inst)
        elif s.fluents:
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

    def _draw(self, inst: StreamInstance) -> tuple[list, list, str | None, float]:
        """Call the instance's callable once: (output tuples, wild facts, error, seconds). User code failing is
        a failed call, reported; a run-ending error (an LLM provider's) passes through."""
        s = inst.stream
        values = [self.table.value(n) for n in inst.inputs]
        # every stream but a rule has a callable (task._bind_callables); an optimizer cluster's is made with it
        fn: Any = self.cluster_fns.get(s.name) or self.task.fns[s.name]
        t0 = timebase.perf_counter()
        error = None
        batch: Any = []
        try:
            if s.kind == "predicate":
                batch = [()] if call_user(fn, *values) else []
                inst.enumerated = True
            else:
                if inst.generator is None:
                    fluents = [(f[0],) + tuple(self.table.value(a) for a in f[1:]) for f in inst.fluent_facts]
                    inst.generator = fn.make(*values, fluents=fluents) if s.fluents else fn.make(*values)
                batch = call_user(next, inst.generator)
                if fn.kind in ("fn", "list_fn", "test") or isinstance(batch, LastBatch):
                    inst.enumerated = True
        except StopIteration:
            inst.enumerated = True
        except Overrun:  # the call was still running at the deadline (streams/deadline.py)
            raise Deadline() from None
        except RunEndingError:
            raise  # a provider failure or limit inside an LLM sampler ends the run (runs.py classifies it)
        except Exception as exc:  # user stream code failing is a failed call, reported, not a crash
            error = f"{type(exc).__name__}: {exc}"
            inst.enumerated = True
            self.stream_error(s.name, inst.inputs, error)
        dt = timebase.perf_counter() - t0
        wild: list = []
        if isinstance(batch, WildOutput):
            batch, wild = list(batch.values or []), list(batch.facts or [])
        return batch, wild, error, dt

    def _add_wild_fact(self, stream: str, inputs: tuple, fact: Any, complexity: int) -> None:
        """A fact a wild stream reported beside its outputs: a real fact over a declared predicate."""
        decl = self.domain.predicate(str(fact[0]).lower()) if isinstance(fact, (tuple, list)) and fact else None
        if decl is None or len(decl.params) != len(fact) - 1 or decl.name in self.domain.derived_names:
            self.stream_error(stream, inputs, f"wild fact {fact!r} is not an atom over a declared, non-derived predicate")
            return
        self.add_real_fact((decl.name,) + tuple(self.table.name(v) for v in fact[1:]), complexity, None)


__all__ = ["FactStore"]
