"""The compiled task of one run: what the problem says, read and compiled once, never changed by the run.

Built in named stages, as Fast Downward's translator builds its task (parse, normalize, instantiate, ...):
`_parse` (the domain and the stream files, each read once), `_normalize` (unit costs, exogenous streams
compiled to axioms), `_stream_info` (stream_info checked, stream efforts), `_bind_callables` (the stream map),
`_goal` (the goal over object names), `_negated_tests` (tests compiled into the domain) and `_initial` (the
initial facts over object names). Each stage raises the ConfigError or ValidationError of its own input, so a
bad problem is refused before any stream is called. What changes during a run (facts, instances, the domain
as failure constraints grow it) lives in the fact store (facts.py).
"""

from __future__ import annotations

import dataclasses
import logging
import numbers
from dataclasses import dataclass
from typing import Any

from llmtamp.algorithms.compile import compile_fluent_blocks, compile_negated, find_negated_tests
from llmtamp.algorithms.effort import stream_effort
from llmtamp.algorithms.exogenous import compile_exogenous
from llmtamp.algorithms.instances import Fact
from llmtamp.algorithms.objects import ObjectTable
from llmtamp.errors import ConfigError, ValidationError, did_you_mean
from llmtamp.pddl.model import AddEffect, And, AndEffect, Atom, DelEffect, Domain, Exists, Forall, Formula, Imply, Not, Or, Param
from llmtamp.pddl.parser import parse_domain
from llmtamp.pddl.walk import effect_leaves, formula_nodes, map_effect
from llmtamp.streams.adapters import StreamFn, from_callable
from llmtamp.streams.definitions import OptimizerDef, StreamDef, StreamFile
from llmtamp.streams.info import PartialInputs, StreamInfo
from llmtamp.streams.parser import check_arities, parse_stream_files
from llmtamp.streams.procedures import bind_procedures, component_fn

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NumericInit:
    """An initial `(= (f args) value)` of the problem, over object names."""

    key: tuple[str, ...]  # (function, args...)
    value: float


@dataclass(frozen=True)
class Task:
    source_domain: Domain  # the program's domain after unit costs and exogenous compilation (plans are named by it)
    domain: Domain  # source_domain with the negated tests compiled in: the run's first domain
    streams: dict[str, StreamDef]  # by name, in declaration order (exogenous streams compiled)
    info: dict[str, StreamInfo]  # stream_info by lower-case stream name
    effort: dict[str, float]  # each stream's effort (effort.py)
    fns: dict[str, Any]  # stream name -> its callable (a StreamFn for streams, plain for functions/predicates)
    goal: Formula
    goal_objects: frozenset[str]  # objects the goal names (declared even when no fact mentions them)
    negated: frozenset[str]  # tests compiled as negated (compile.py): evaluated on demand, never instantiated
    fluent_tests: frozenset[str]  # tests with :fluents (decided per state)
    init: tuple[Fact | NumericInit, ...]  # the initial facts, in the problem's order
    # exogenous streams (exogenous.py) by name -> their fluent domain conditions (none: resting on another's facts)
    exogenous: dict[str, tuple[Atom, ...]] = dataclasses.field(default_factory=dict)
    optimizers: dict[str, OptimizerDef] = dataclasses.field(default_factory=dict)  # `(:optimizer NAME ...)` by NAME
    procedures: dict[str, Any] = dataclasses.field(default_factory=dict)  # optimizer NAME -> its procedure

    @property
    def init_facts(self) -> list[Fact]:
        return [f for f in self.init if not isinstance(f, NumericInit)]

    def instantiated_streams(self) -> list[StreamDef]:
        """The streams the instantiator joins (negated tests run on demand instead)."""
        return [s for s in self.streams.values() if s.name not in self.negated]


def build_task(problem: Any, *, stream_info: dict[str, StreamInfo] | None = None,
               stream_overrides: dict[str, Any] | None = None, unit_costs: bool = False,
               unit_efforts: bool = False) -> tuple[Task, ObjectTable]:
    """The compiled task of `problem` (a PDDLStreamProblem), and the object table its values were named in
    (the fact store goes on naming new values there)."""
    domain, stream_file = _parse(problem)
    domain, streams, exogenous = _normalize(domain, stream_file.streams, unit_costs)
    by_name = {s.name: s for s in streams}
    info, effort = _stream_info(by_name, stream_info or {}, unit_efforts)
    fns, procedures = _bind_callables(by_name, stream_file, problem.stream_map, stream_overrides or {})
    table = ObjectTable(problem.constant_map, tuple(c.name for c in domain.constants))
    goal = _goal(problem.goal, domain, table)
    negated, fluent_tests = _negated_tests(domain, streams, goal, info)
    compiled = compile_negated(domain, [by_name[n] for n in sorted(negated)])
    compiled = compile_fluent_blocks(compiled, [s for s in streams if s.fluents and s.outputs])
    init = _initial(problem.init, domain, table)
    task = Task(domain, compiled, by_name, info, effort, fns, goal, _goal_objects(goal), negated, fluent_tests, init,
                exogenous, {o.name: o for o in stream_file.optimizers}, procedures)
    return task, table


def fluent_predicates(domain: Domain) -> set[str]:
    """Predicates some action adds or deletes."""
    return {leaf.atom.pred for a in domain.actions for leaf, _, _ in effect_leaves(a.effect)
            if isinstance(leaf, (AddEffect, DelEffect))}


# ---- stages ---------------------------------------------------------------------------------------------------
def _parse(problem: Any) -> tuple[Domain, StreamFile]:
    """The stream files, then the domain (as PDDLStream reads a program: predicates only the stream files use,
    and functions they define, need no declaration in the domain), each read once."""
    stream_file = parse_stream_files(problem.stream_pddl)
    domain = parse_domain(problem.domain_pddl, "domain.pddl", pddlstream=True,
                          extra_predicates=dict(stream_file.undeclared),
                          extra_functions={s.name: len(s.inputs) for s in stream_file.streams if s.kind == "function"})
    _refuse_types(domain)
    check_arities(stream_file, domain)
    return domain, stream_file


def _refuse_types(domain: Domain) -> None:
    """A PDDLStream problem's objects have no types, so a typed parameter could never be bound: say so."""
    typed = sorted({p.type for a in domain.actions for p in a.params if p.type != "object"}
                   | {p.type for ax in domain.axioms for p in ax.params if p.type != "object"})
    if typed:
        raise ValidationError(f"domain.pddl uses typed parameters ({', '.join(typed)}); the objects of a PDDLStream "
                              "problem are untyped: use unary predicates such as (Rover ?r) instead")


def _normalize(domain: Domain, streams: tuple[StreamDef, ...],
               unit_costs: bool) -> tuple[Domain, list[StreamDef], dict[str, tuple[Atom, ...]]]:
    """Unit costs (every action costs 1: cost effects and cost functions dropped), then exogenous streams."""
    out = list(streams)
    if unit_costs:
        domain = dataclasses.replace(domain, actions=tuple(
            dataclasses.replace(a, effect=map_effect(a.effect, increase=lambda e: AndEffect(())))
            for a in domain.actions))
        out = [s for s in out if s.kind != "function"]
    return compile_exogenous(domain, out, fluent_predicates(domain))


def _stream_info(streams: dict[str, StreamDef], stream_info: dict[str, StreamInfo],
                 unit_efforts: bool) -> tuple[dict[str, StreamInfo], dict[str, float]]:
    info = {k.lower(): v for k, v in stream_info.items()}
    unknown = set(info) - set(streams)
    if unknown:
        raise ConfigError(f"stream_info names unknown streams: {', '.join(sorted(unknown))}")
    for name, i in info.items():
        gen, s = i.opt_gen_fn, streams[name]
        if isinstance(gen, PartialInputs) and not set(gen.inputs) <= set(s.inputs):
            extra = sorted(set(gen.inputs) - set(s.inputs))
            raise ConfigError(f"stream_info[{name!r}]: PartialInputs names {', '.join(extra)}, which are not inputs "
                              f"of the stream (its inputs: {' '.join(s.inputs) or 'none'})")
        if gen is not None and s.kind in ("function", "predicate"):
            raise ConfigError(f"stream_info[{name!r}]: opt_gen_fn is for streams; {name!r} is a {s.kind}")
    for name, s in streams.items():  # an optimizer's variables: PDDLStream's VariableStream default
        if s.optimizer is not None and s.outputs and name not in info:
            info[name] = StreamInfo(opt_gen_fn=PartialInputs(unique=True))
    return info, {name: stream_effort(info.get(name), unit_efforts) for name in streams}


def _bind_callables(streams: dict[str, StreamDef], stream_file: StreamFile, stream_map: Any,
                    overrides: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """Each external's callable, and each optimizer's procedure (its components call it: streams/procedures.py)."""
    for label, m in (("stream_map", stream_map), ("stream_overrides", overrides)):
        if not isinstance(m, dict):
            raise ConfigError(f"{label} must be a dict of stream name -> callable, got {type(m).__name__}")
        names = [d.name for d in stream_file.streams if d.optimizer is None] + [o.name for o in stream_file.optimizers]
        unknown_fns = {str(k).lower() for k in m} - set(names)
        if unknown_fns and label == "stream_map":  # PDDLStream ignores them too (one map for several files)
            log.warning("stream_map keys that no stream file declares are ignored: %s",
                        ", ".join(k + did_you_mean(k, names) for k in sorted(unknown_fns)))
        elif unknown_fns:
            raise ConfigError(f"{label} names streams the stream file does not declare: {', '.join(sorted(unknown_fns))}")
    given = {**{k.lower(): v for k, v in stream_map.items()}, **{k.lower(): v for k, v in overrides.items()}}
    procedures = bind_procedures(stream_file.optimizers, given)
    out: dict[str, Any] = {}
    for name, s in streams.items():
        if s.kind == "rule":
            continue
        if s.optimizer is not None:
            out[name] = component_fn(procedures[s.optimizer], s)
            continue
        fn = given.get(name)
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
    return out, procedures


def _term(v: Any, table: ObjectTable) -> str:
    if isinstance(v, str) and v.startswith("?"):
        return v.lower()
    return table.name(v)


def _goal(g: Any, domain: Domain, table: ObjectTable) -> Formula:
    if not isinstance(g, (tuple, list)) or not g:
        raise ValidationError(f"goal must be a non-empty tuple formula, got {g!r}")
    head = str(g[0]).lower()
    arity = {"not": 1, "imply": 2, "exists": 2, "forall": 2}.get(head)
    if arity is not None and len(g) != arity + 1:
        raise ValidationError(f"goal '{head}' takes {arity} argument(s), got {g!r}")
    if head in ("exists", "forall") and (not isinstance(g[1], (list, tuple)) or not all(isinstance(v, str) for v in g[1])):
        raise ValidationError(f"{head} takes a list of '?variables', got {g[1]!r}")
    if head == "and":
        return And(tuple(_goal(p, domain, table) for p in g[1:]))
    if head == "or":
        return Or(tuple(_goal(p, domain, table) for p in g[1:]))
    if head == "not":
        return Not(_goal(g[1], domain, table))
    if head == "imply":
        return Imply(_goal(g[1], domain, table), _goal(g[2], domain, table))
    if head in ("exists", "forall"):
        params = tuple(Param(str(v).lower()) for v in g[1])
        if not all(p.name.startswith("?") for p in params):
            raise ValidationError(f"{head} variables must start with '?': {g[1]!r}")
        return (Exists if head == "exists" else Forall)(params, _goal(g[2], domain, table))
    args = tuple(_term(a, table) for a in g[1:])
    if head != "=":
        decl = domain.predicate(head)
        if decl is None:
            raise ValidationError(f"goal uses undeclared predicate {head!r}")
        if len(decl.params) != len(args):
            raise ValidationError(f"goal atom {head!r} takes {len(decl.params)} arguments")
    return Atom(head, args)


def _goal_objects(goal: Formula) -> frozenset[str]:
    return frozenset(a for node, _ in formula_nodes(goal) if isinstance(node, Atom)
                     for a in node.args if not a.startswith("?"))


def _negated_tests(domain: Domain, streams: list[StreamDef], goal: Formula,
                   info: dict[str, StreamInfo]) -> tuple[frozenset[str], frozenset[str]]:
    never = {n for n, i in info.items() if i.p_success == 0}  # never assumed to pass: evaluated for real
    negated = frozenset(s.name for s in find_negated_tests(domain, streams, goal) if s.name not in never or s.fluents)
    fluent_tests = frozenset(s.name for s in streams if s.fluents and not s.outputs)
    for name in sorted(fluent_tests - negated):
        raise ConfigError(f"stream {name!r} has :fluents, but its certified facts are also certified by another "
                          "stream or used in stream domains; llmtamp supports fluent tests whose facts only "
                          "actions, axioms and the goal use")
    _check_fluent_streams(domain, streams)
    return negated, fluent_tests


def _check_fluent_streams(domain: Domain, streams: list[StreamDef]) -> None:
    """Every :fluents name is a declared predicate. A stream with :fluents and :outputs is called per state where
    the plan uses its facts, so those facts must be static and used by actions only (as PDDLStream requires): not
    by another stream's domain, whose instance would not know the state."""
    fluent = fluent_predicates(domain)
    for s in streams:
        unknown = [p for p in s.fluents if domain.predicate(p) is None]
        if unknown:
            raise ConfigError(f"stream {s.name!r}: :fluents names {', '.join(unknown)}, which the domain does not "
                              f"declare{did_you_mean(unknown[0], [p.name for p in domain.predicates])}")
    in_domains = {a.pred: s.name for s in streams for a in s.domain}
    in_axioms = {node.pred for ax in domain.axioms for node, _ in formula_nodes(ax.body) if isinstance(node, Atom)}
    for s in streams:
        if not (s.fluents and s.outputs):
            continue
        for a in s.certified:
            if not set(s.inputs) <= set(a.args):
                raise ConfigError(f"stream {s.name!r} has :fluents and outputs; its certified fact {a.pred!r} must "
                                  "name every input (a failure in a state blocks those inputs there)")
            if a.pred in in_axioms:
                raise ConfigError(f"stream {s.name!r} has :fluents and outputs; axioms cannot use its fact "
                                  f"{a.pred!r} (only actions, where the state of each use is known)")
            if a.pred in fluent or a.pred in domain.derived_names:
                raise ConfigError(f"stream {s.name!r} has :fluents and certifies {a.pred!r}, which actions change "
                                  "or axioms derive; its certified facts must be static")
            if a.pred in in_domains:
                raise ConfigError(f"stream {s.name!r} has :fluents and outputs, and stream {in_domains[a.pred]!r} "
                                  f"takes its fact {a.pred!r} in :domain; a per-state result cannot feed another "
                                  "stream (as in PDDLStream)")


def _initial(init: Any, domain: Domain, table: ObjectTable) -> tuple[Fact | NumericInit, ...]:
    functions = {f.name: len(f.params) for f in domain.functions}
    if not isinstance(init, (list, tuple)):
        raise ValidationError(f"init must be a list of fact tuples, got {type(init).__name__}")
    out: list[Fact | NumericInit] = []
    ignored: set[str] = set()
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
            if name not in functions:  # no action, axiom or stream can read it (PDDLStream ignores it too)
                ignored.add(name)
                continue
            if len(term) - 1 != functions[name]:
                raise ValidationError(f"init fact {fact!r}: {name} takes {functions[name]} arguments")
            out.append(NumericInit((name,) + tuple(_term(a, table) for a in term[1:]), float(value)))
            continue
        decl = domain.predicate(head)
        if decl is None:
            raise ValidationError(f"init fact uses undeclared predicate {head!r}: {fact!r}")
        if len(decl.params) != len(fact) - 1:
            raise ValidationError(f"init fact {fact!r}: {head} takes {len(decl.params)} arguments")
        f = (head,) + tuple(table.name(a) for a in fact[1:])
        if f[0] in domain.derived_names:
            raise ValidationError(f"init fact {fact!r} sets a derived predicate")
        out.append(f)
    if ignored:
        log.warning("init values of functions no domain or stream file declares are ignored: %s",
                    ", ".join(sorted(ignored)))
    return tuple(out)


__all__ = ["Task", "NumericInit", "build_task", "fluent_predicates"]
