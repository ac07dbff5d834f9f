"""Stream instances and results, and the semi-naive instantiator that creates instances from new facts."""

from __future__ import annotations

import heapq
import itertools
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

from llmtamp.pddl.model import Atom
from llmtamp.streams.definitions import StreamDef

Fact = tuple  # (pred, name, ...)


def substitute(atoms: tuple[Atom, ...], mapping: dict[str, str]) -> list[Fact]:
    return [(a.pred,) + tuple(mapping.get(t, t) for t in a.args) for a in atoms]


@dataclass(eq=False)
class StreamResult:
    instance: "StreamInstance"
    outputs: tuple[str, ...]
    optimistic: bool
    call_index: int = 0
    complexity: int = 0  # for real results, fixed at creation
    opt_level: int = 0  # an optimistic result: its instance's level when made (1: shared objects, facts.py)

    @property
    def stream(self) -> StreamDef:
        return self.instance.stream

    def mapping(self) -> dict[str, str]:
        m = dict(zip(self.stream.inputs, self.instance.inputs))
        m.update(zip(self.stream.outputs, self.outputs))
        return m

    def certified(self) -> list[Fact]:
        return substitute(self.stream.certified, self.mapping())

    def domain_facts(self) -> list[Fact]:
        return self.instance.domain_facts()

    def __repr__(self) -> str:
        ins = " ".join(self.instance.inputs)
        outs = " ".join(self.outputs)
        return f"{self.stream.name}({ins})->({outs})" if self.stream.outputs else f"{self.stream.name}({ins})"


@dataclass(eq=False)
class StreamInstance:
    stream: StreamDef
    inputs: tuple[str, ...]
    num_calls: int = 0
    enumerated: bool = False
    disabled: bool = False  # no longer offers optimistic outputs
    generator: Iterator | None = None
    results: list[list[StreamResult]] = field(default_factory=list)  # per call
    # what the instance offers the optimistic task before (and between) its calls: one result, or those of its
    # custom opt_gen_fn; replaced when the instance is refined from the shared level (optimistic.OptimisticLevels.refine)
    optimistic_results: list[StreamResult] = field(default_factory=list)
    opt_level: int | None = None  # PDDLStream's opt_index: 1 shared objects, 0 its own; None: not decided yet
    successes: int = 0
    creation_complexity: int = 0
    fluent_facts: tuple = ()  # a fluent test's instance is per state: the facts of its :fluents predicates
    queued: bool = False  # entered the instantiator's pending queue (instances made on demand have not)

    def domain_facts(self) -> list[Fact]:
        if self._domain is None:
            self._domain = substitute(self.stream.domain, dict(zip(self.stream.inputs, self.inputs)))
        return self._domain

    _domain: list[Fact] | None = field(default=None, repr=False)
    _flat: list[StreamResult] = field(default_factory=list, repr=False)  # all_results() cache
    _outputs: set[tuple[str, ...]] = field(default_factory=set, repr=False)
    _batches_seen: int = field(default=0, repr=False)

    def _sync(self) -> None:
        # extended lazily from `results`, so a sampler with thousands of calls is not re-flattened per visit
        for batch in self.results[self._batches_seen:]:
            self._flat.extend(batch)
            self._outputs.update(r.outputs for r in batch)
        self._batches_seen = len(self.results)

    def all_results(self) -> list[StreamResult]:
        """Every real result so far, in call order (a shared list: do not modify)."""
        self._sync()
        return self._flat

    def output_tuples(self) -> set[tuple[str, ...]]:
        """The output tuples of all results so far (a shared set: do not modify)."""
        self._sync()
        return self._outputs

    def __repr__(self) -> str:
        return f"{self.stream.name}({' '.join(self.inputs)})"


class Instantiator:
    """Creates each stream instance once, when the last of its domain facts arrives (semi-naive join).

    A new fact is joined only against the facts already seen for the other domain atoms of each stream, so
    adding a fact never re-joins everything. A fact may first join only the streams whose instances add no
    complexity (no outputs: tests, rules, functions), and the others later. A retracted fact stops joining (its
    instances so far stay).
    """

    TICK_EVERY = 512  # joined bindings between two deadline checks

    def __init__(self, streams: list[StreamDef], tick: Callable[[], None] | None = None) -> None:
        self.streams = streams
        self.tick = tick  # called now and then while joining (the run's deadline check); may raise
        self._joined = 0
        self.created = 0  # instances created from facts so far (ADAPTIVE counts them as sampling work)
        self.by_pred: dict[str, list[tuple[StreamDef, int]]] = defaultdict(list)
        for s in streams:
            for i, atom in enumerate(s.domain):
                self.by_pred[atom.pred].append((s, i))
        self.seen: dict[tuple[str, int], dict[Fact, dict[str, str]]] = defaultdict(dict)  # in arrival order
        self.facts: dict[Fact, bool] = {}  # joined fact -> with every stream (else only those without outputs)
        self.instances: dict[tuple[str, tuple[str, ...]], StreamInstance] = {}
        self.pending: list[tuple[int, int, StreamInstance]] = []  # heap by creation complexity
        self._tie = itertools.count()

    def start(self) -> list[StreamInstance]:
        """Instances of streams with an empty domain (they need no fact to exist)."""
        out = [self._instance(s, (), 0) for s in self.streams if not s.domain]
        return [i for i in out if i is not None]

    def add_fact(self, fact: Fact, complexity_of: Callable[[Fact], int], with_outputs: bool = True) -> list[StreamInstance]:
        """Register `fact` with the streams without outputs, and with the others too if `with_outputs`; returns
        the instances it completes (new ones only)."""
        joined = self.facts.get(fact)  # None: not yet; False: with the streams without outputs; True: all
        if joined or (joined is False and not with_outputs):
            return []
        self.facts[fact] = with_outputs
        new = []
        for stream, index in self.by_pred.get(fact[0], ()):
            if (joined is False and not stream.outputs) or (not with_outputs and stream.outputs):
                continue
            binding = _unify(stream.domain[index], fact)
            if binding is None:
                continue
            self.seen[(stream.name, index)][fact] = binding
            for full in self._join(stream, index, binding):
                self._count_join()
                inputs = tuple(full[v] for v in stream.inputs)
                old = self.instances.get((stream.name, inputs))
                if old is not None and old.queued:
                    continue
                c = max((complexity_of(f) for f in substitute(stream.domain, full)), default=0)
                inst = self._instance(stream, inputs, c)
                if inst is not None:
                    new.append(inst)
        return new

    def _count_join(self) -> None:
        """One more joined binding; every TICK_EVERY of them, the deadline check (which may raise)."""
        self._joined += 1
        if self.tick is not None and self._joined % self.TICK_EVERY == 0:
            self.tick()

    def retract(self, fact: Fact) -> None:
        """Stop joining `fact` with later facts; adding it again re-joins it as new."""
        if self.facts.pop(fact, None) is None:
            return
        for stream, index in self.by_pred.get(fact[0], ()):
            self.seen[(stream.name, index)].pop(fact, None)

    def would_complete(self, facts: list[Fact]) -> bool:
        """Whether joining `facts` (those so far joined only with the streams without outputs) with the streams
        with outputs would complete an instance that is not queued yet; joins and records nothing."""
        extra: dict[tuple[str, int], list[dict[str, str]]] = defaultdict(list)
        starts = []
        for fact in facts:
            if self.facts.get(fact) is not False:
                continue
            for stream, index in self.by_pred.get(fact[0], ()):
                binding = _unify(stream.domain[index], fact) if stream.outputs else None
                if binding is not None:
                    extra[(stream.name, index)].append(binding)  # the parts join each other too
                    starts.append((stream, index, binding))
        for stream, index, binding in starts:
            for full in self._join(stream, index, binding, extra):
                self._count_join()
                old = self.instances.get((stream.name, tuple(full[v] for v in stream.inputs)))
                if old is None or not old.queued:
                    return True
        return False

    def _join(self, stream: StreamDef, fixed: int, binding: dict[str, str],
              extra: dict[tuple[str, int], list[dict[str, str]]] | None = None) -> Iterator[dict[str, str]]:
        """The full bindings of `stream`'s domain with atom `fixed` bound, from the seen facts (and `extra`)."""
        def candidates(i: int) -> Iterable[dict[str, str]]:
            seen = self.seen[(stream.name, i)].values()
            more = extra.get((stream.name, i), ()) if extra else ()
            return itertools.chain(seen, more) if more else seen

        others = [i for i in range(len(stream.domain)) if i != fixed]
        # most constrained first: fewest seen facts
        others.sort(key=lambda i: len(self.seen[(stream.name, i)]) + (len(extra.get((stream.name, i), ())) if extra else 0))

        def rec(k: int, b: dict[str, str]) -> Iterator[dict[str, str]]:
            if k == len(others):
                yield b
                return
            for cand in candidates(others[k]):
                merged = _merge(b, cand)
                if merged is not None:
                    yield from rec(k + 1, merged)

        yield from rec(0, binding)

    def _instance(self, stream: StreamDef, inputs: tuple[str, ...], complexity: int) -> StreamInstance | None:
        key = (stream.name, inputs)
        old = self.instances.get(key)
        if old is not None:
            if old.queued:
                return None
            old.queued = True  # made on demand (get) before its facts arrived: it still gets its turn
            old.creation_complexity = complexity
            heapq.heappush(self.pending, (complexity, next(self._tie), old))
            return old
        inst = StreamInstance(stream, inputs, creation_complexity=complexity, queued=True)
        self.instances[key] = inst
        self.created += 1
        heapq.heappush(self.pending, (complexity, next(self._tie), inst))
        return inst

    def get(self, stream: StreamDef, inputs: tuple[str, ...]) -> StreamInstance:
        """The instance for these inputs, created on demand (e.g. for a remapped stream-plan step)."""
        key = (stream.name, inputs)
        inst = self.instances.get(key)
        if inst is None:
            inst = StreamInstance(stream, inputs)
            self.instances[key] = inst
        return inst

    def pop_pending(self, limit: float) -> Iterator[StreamInstance]:
        while self.pending and self.pending[0][0] <= limit:
            yield heapq.heappop(self.pending)[2]

    @property
    def min_pending(self) -> float:
        return self.pending[0][0] if self.pending else float("inf")


def _unify(atom: Atom, fact: Fact) -> dict[str, str] | None:
    if len(atom.args) != len(fact) - 1:
        return None
    b: dict[str, str] = {}
    for t, v in zip(atom.args, fact[1:]):
        if t.startswith("?"):
            if b.setdefault(t, v) != v:
                return None
        elif t != v:
            return None
    return b


def _merge(a: dict[str, str], b: dict[str, str]) -> dict[str, str] | None:
    out = dict(a)
    for k, v in b.items():
        if out.setdefault(k, v) != v:
            return None
    return out
